//! A compact policy as text for people.

use super::CompactPolicy;

/// The policy as text for people: its rules per action, the default, fidelity and both evaluations.
pub fn text(policy: &CompactPolicy) -> String {
    let mut out = String::new();
    for a in &policy.actions {
        for rule in &a.rules {
            out.push_str(&format!(
                "{} when {} (weight {:.3})\n",
                a.action_name, rule.rule, rule.weight
            ));
        }
    }
    out.push_str(&format!(
        "{} otherwise\n{} rules; fidelity {:.1} %; greedy return {:.1} ± {:.1} (the full agent: {:.1} ± {:.1}) over {} episodes",
        policy.default_action_name,
        policy.rule_count(),
        100.0 * policy.fidelity,
        policy.evaluation.compact.mean_return,
        policy.evaluation.compact.std_return,
        policy.evaluation.full.mean_return,
        policy.evaluation.full.std_return,
        policy.evaluation.compact.episodes,
    ));
    out
}
