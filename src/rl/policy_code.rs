//! A compact policy as dependency-free source code, `act(observation) -> action`, in Python or Rust,
//! deciding exactly as the server does: observations rounded to float32, rules in the server's order,
//! summed weights, ties to the lowest action index, the default action when no rule fires. Numbers
//! are written in their shortest round-trip form, so every threshold is the server's exact value.

use super::policy::CompactPolicy;

/// A condition as code writes it: feature index, low bound, high bound.
type Bound = (usize, Option<f64>, Option<f64>);

/// The rules in the order the server scans them: (action, weight, conditions).
fn rules(policy: &CompactPolicy) -> Vec<(usize, f64, Vec<Bound>)> {
    policy
        .actions
        .iter()
        .flat_map(|a| {
            a.rules.iter().map(move |r| {
                let conditions = r
                    .conditions
                    .iter()
                    .map(|c| (c.index, c.low, c.high))
                    .collect();
                (a.action, r.weight, conditions)
            })
        })
        .collect()
}

fn header(policy: &CompactPolicy, agent: &str, comment: &str) -> String {
    let mut text = String::new();
    for line in [
        format!(
            "Compact policy of Clausal agent {agent} for {} (built at episode {}): {} rules.",
            policy.env,
            policy.built_at_episode,
            policy.rule_count()
        ),
        format!(
            "Fidelity {:.1} %; greedy return {:.1} over {} episodes (the full agent: {:.1}).",
            100.0 * policy.fidelity,
            policy.evaluation.compact.mean_return,
            policy.evaluation.compact.episodes,
            policy.evaluation.full.mean_return
        ),
        "act(observation) returns the action index, exactly as the server decides.".to_string(),
    ] {
        text.push_str(comment);
        text.push_str(&line);
        text.push('\n');
    }
    for a in &policy.actions {
        for r in &a.rules {
            text.push_str(&format!(
                "{comment}  {} when {} (weight {})\n",
                a.action_name, r.rule, r.weight
            ));
        }
    }
    text.push_str(&format!(
        "{comment}  {} otherwise\n",
        policy.default_action_name
    ));
    text
}

fn python_number(x: Option<f64>) -> String {
    x.map_or("None".to_string(), |v| format!("{v:?}"))
}

/// The policy as a Python module with `act(observation)`.
pub fn python(policy: &CompactPolicy, agent: &str) -> String {
    let mut out = header(policy, agent, "# ");
    out.push_str("import struct\n\n");
    let names: Vec<String> = policy
        .actions
        .iter()
        .map(|a| (a.action, a.action_name.clone()))
        .chain(std::iter::once((
            policy.default_action,
            policy.default_action_name.clone(),
        )))
        .map(|(i, n)| format!("{i}: {n:?}"))
        .collect();
    out.push_str(&format!("ACTION_NAMES = {{{}}}\n", names.join(", ")));
    out.push_str(&format!("DEFAULT_ACTION = {}\n", policy.default_action));
    out.push_str(
        "# (action, weight, [(feature index, low or None, high or None), ...]): low <= x < high\n",
    );
    out.push_str("RULES = [\n");
    for (action, weight, conditions) in rules(policy) {
        let conditions: Vec<String> = conditions
            .iter()
            .map(|(i, lo, hi)| format!("({i}, {}, {})", python_number(*lo), python_number(*hi)))
            .collect();
        out.push_str(&format!(
            "    ({action}, {weight:?}, [{}]),\n",
            conditions.join(", ")
        ));
    }
    out.push_str("]\n\n\n");
    out.push_str(
        r#"def _float32(x):
    return struct.unpack("f", struct.pack("f", float(x)))[0]


def act(observation):
    """The action index for an observation (a sequence of numbers)."""
    x = [_float32(v) for v in observation]
    scores = {}
    for action, weight, conditions in RULES:
        if all((lo is None or x[i] >= lo) and (hi is None or x[i] < hi) for i, lo, hi in conditions):
            scores[action] = scores.get(action, 0.0) + weight
    if not scores:
        return DEFAULT_ACTION
    best = max(scores.values())
    return min(a for a, s in scores.items() if s == best)
"#,
    );
    out
}

fn rust_number(x: Option<f64>) -> String {
    x.map_or("None".to_string(), |v| format!("Some({v:?})"))
}

/// The policy as a Rust module with `pub fn act(observation: &[f64]) -> usize`.
pub fn rust(policy: &CompactPolicy, agent: &str) -> String {
    let mut out = header(policy, agent, "// ");
    out.push_str(&format!(
        "\n/// The action when no rule fires.\npub const DEFAULT_ACTION: usize = {};\n\n",
        policy.default_action
    ));
    out.push_str("/// (action, weight, [(feature index, low, high)]): low <= x < high.\n");
    out.push_str("#[allow(clippy::type_complexity)]\n");
    out.push_str("pub const RULES: &[(usize, f64, &[(usize, Option<f64>, Option<f64>)])] = &[\n");
    for (action, weight, conditions) in rules(policy) {
        let conditions: Vec<String> = conditions
            .iter()
            .map(|(i, lo, hi)| format!("({i}, {}, {})", rust_number(*lo), rust_number(*hi)))
            .collect();
        out.push_str(&format!(
            "    ({action}, {weight:?}, &[{}]),\n",
            conditions.join(", ")
        ));
    }
    out.push_str("];\n\n");
    out.push_str(
        r#"/// The action index for an observation.
pub fn act(observation: &[f64]) -> usize {
    let x: Vec<f64> = observation.iter().map(|&v| f64::from(v as f32)).collect();
    let mut scores: Vec<(usize, f64)> = Vec::new();
    for &(action, weight, conditions) in RULES {
        let fires = conditions
            .iter()
            .all(|&(i, lo, hi)| lo.is_none_or(|l| x[i] >= l) && hi.is_none_or(|h| x[i] < h));
        if fires {
            match scores.iter_mut().find(|(a, _)| *a == action) {
                Some(entry) => entry.1 += weight,
                None => scores.push((action, weight)),
            }
        }
    }
    let best = scores.iter().map(|&(_, s)| s).fold(f64::NEG_INFINITY, f64::max);
    scores
        .iter()
        .filter(|&&(_, s)| s == best)
        .map(|&(a, _)| a)
        .min()
        .unwrap_or(DEFAULT_ACTION)
}
"#,
    );
    out
}
