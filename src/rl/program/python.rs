//! A program as one typed Python module with `act(observation) -> int` and, for machines,
//! `q_values(observation) -> list[float]`; the standard library only (`struct`, to read the
//! observation as float32 as the server does).

use super::{About, Body, ClauseCode, Program, Syntax, VoteSum};

/// A float32 as a Python float literal (exact: every float32 is a double).
fn float(x: f32) -> String {
    format!("{:?}", f64::from(x))
}

/// How Python writes tests and lists.
const PYTHON: Syntax = Syntax {
    yes: "True",
    no: "False",
    and: "and",
    or: "or",
    open: "[",
    close: "]",
    float,
};

/// The program as a Python module.
pub fn source(program: &Program, about: &About) -> String {
    let mut out = String::from("\"\"\"");
    for line in about.lines(program) {
        out.push_str(&line.replace('\\', "\\\\").replace("\"\"\"", "'''"));
        out.push('\n');
    }
    out.push_str("Observations are the environment's, in order, rounded to float32; finite values only.\n\"\"\"\n\n");
    out.push_str("import bisect\nimport struct\nfrom typing import Sequence\n\n");
    out.push_str(&format!(
        "FEATURES = {}\nACTIONS = {}\n\n\n",
        PYTHON.list(&program.features, |f| format!("{f:?}")),
        PYTHON.list(&program.actions, |a| format!("{a:?}"))
    ));
    out.push_str("def _float32(observation: Sequence[float]) -> list[float]:\n");
    out.push_str("    if len(observation) != len(FEATURES):\n");
    out.push_str(
        "        raise ValueError(f\"expected {len(FEATURES)} values, got {len(observation)}\")\n",
    );
    out.push_str("    return [struct.unpack(\"f\", struct.pack(\"f\", float(v)))[0] for v in observation]\n\n\n");
    match &program.body {
        Body::Rules {
            rules,
            default_action,
        } => {
            out.push_str("def _tests(x: list[float]) -> list[bool]:\n    \"\"\"test[t] is True when the observation passes test t.\"\"\"\n    return [\n");
            for (t, test) in program.tests.iter().enumerate() {
                out.push_str(&format!(
                    "        {},  # {t}: {}\n",
                    PYTHON.test(program, t),
                    test.text
                ));
            }
            out.push_str("    ]\n\n\n");
            out.push_str("# (action, weight, tests that must pass), in the server's order.\nRULES: list[tuple[int, float, list[int]]] = [\n");
            for rule in rules {
                out.push_str(&format!(
                    "    ({}, {:?}, {}),  # {} when {}\n",
                    rule.action,
                    rule.weight,
                    PYTHON.list(&rule.tests, |t| t.to_string()),
                    program.actions[rule.action],
                    rule.text
                ));
            }
            out.push_str(&format!("]\nDEFAULT_ACTION = {default_action}\n\n\n"));
            out.push_str(
                r#"def act(observation: Sequence[float]) -> int:
    """The action index for an observation, exactly as the server decides."""
    test = _tests(_float32(observation))
    score = [0.0] * len(ACTIONS)
    fired = [False] * len(ACTIONS)
    for action, weight, tests in RULES:
        if all(test[t] for t in tests):
            score[action] += weight
            fired[action] = True
    best = -1
    for a in range(len(ACTIONS)):
        if fired[a] and (best < 0 or score[a] > score[best]):
            best = a
    return DEFAULT_ACTION if best < 0 else best
"#,
            );
        }
        Body::Machine {
            cuts,
            clauses,
            sums,
            q_terms,
        } => machine(&mut out, program, cuts, clauses, sums, q_terms),
    }
    out
}

fn machine(
    out: &mut String,
    program: &Program,
    cuts: &[Vec<f32>],
    clauses: &[ClauseCode],
    sums: &[VoteSum],
    q_terms: &[Vec<usize>],
) {
    out.push_str("# Each feature's thresholds, ascending. A value's piece is how many of them it is at or above.\nCUTS: list[list[float]] = [\n");
    for (f, c) in cuts.iter().enumerate() {
        out.push_str(&format!(
            "    {},  # {}\n",
            PYTHON.list(c, |&x| float(x)),
            program.features[f]
        ));
    }
    out.push_str("]\n# Per clause: (terms, weight in each vote sum). It fires when every feature among its terms\n# (feature, low, high) has its piece in one of that feature's terms, low to high inclusive.\nCLAUSES: list[tuple[list[tuple[int, int, int]], list[int]]] = [\n");
    for (j, clause) in clauses.iter().enumerate() {
        out.push_str(&format!(
            "    ({}, {}),  # {j}: {}\n",
            PYTHON.list(&clause.terms, |t| format!(
                "({}, {}, {})",
                t.feature, t.low, t.high
            )),
            PYTHON.list(&clause.weights, |w| w.to_string()),
            clause.text
        ));
    }
    out.push_str("]\n# Per vote sum: (T, y_min, y_max - y_min, low, high).\nSUMS: list[tuple[int, float, float, float, float]] = [\n");
    for s in sums {
        out.push_str(&format!(
            "    ({}, {:?}, {:?}, {:?}, {:?}),\n",
            s.threshold, s.y_min, s.y_span, s.low, s.high
        ));
    }
    out.push_str(&format!(
        "]\n# Per action, the vote sums its Q-value adds up.\nQ_TERMS: list[list[int]] = {}\n\n\n",
        PYTHON.list(q_terms, |t| PYTHON.list(t, |s| s.to_string()))
    ));
    out.push_str(
        r#"def _fires(terms: list[tuple[int, int, int]], piece: list[int]) -> bool:
    inside: dict[int, bool] = {}
    for feature, low, high in terms:
        inside[feature] = inside.get(feature, False) or low <= piece[feature] <= high
    return all(inside.values())


def q_values(observation: Sequence[float]) -> list[float]:
    """The Q-value of every action, exactly as the server computes them."""
    x = _float32(observation)
    piece = [bisect.bisect_right(cuts, v) for cuts, v in zip(CUTS, x)]
    votes = [0] * len(SUMS)
    for terms, weights in CLAUSES:
        if _fires(terms, piece):
            for s, w in enumerate(weights):
                votes[s] += w
    out = []
    for (threshold, y_min, y_span, low, high), v in zip(SUMS, votes):
        y = y_min + float(min(max(v, 0), threshold)) * y_span / threshold
        out.append(low if y < low else (high if y > high else y))
    q = []
    for terms in Q_TERMS:
        value = out[terms[0]]
        for s in terms[1:]:
            value += out[s]
        q.append(value)
    return q


def act(observation: Sequence[float]) -> int:
    """The action index: the largest Q-value, the lowest action on ties."""
    q = q_values(observation)
    best = 0
    for a in range(1, len(q)):
        if q[a] > q[best]:
            best = a
    return best
"#,
    );
}
