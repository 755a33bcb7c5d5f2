//! Readable thresholds: each bound of a compact policy's rules rounded to the fewest significant
//! digits (at most [`MAX_DIGITS`], enough to tell any two float32 observations apart) that leave
//! the policy's action unchanged on every given state (the states of its validation episodes): a
//! bound no state lies near prints with one or two digits, one the states crowd around keeps more. A
//! bound shared by two rules (the two sides of one split) is rounded in both.

use super::CompactPolicy;

/// The most significant digits a bound is rounded to; a bound that needs more keeps its value.
pub const MAX_DIGITS: usize = 9;

/// `x` rounded to `digits` significant digits (the nearest double to that short decimal).
pub fn round_significant(x: f64, digits: usize) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    format!("{:.*e}", digits.saturating_sub(1), x)
        .parse()
        .unwrap_or(x)
}

/// Rounds every bound of `policy` as far as its actions on `states` allow, and rewrites its rules'
/// text.
pub fn round_thresholds(policy: &mut CompactPolicy, states: &[Vec<f32>]) {
    let reference: Vec<usize> = states.iter().map(|s| policy.act(s)).collect();
    let mut bounds: Vec<f64> = policy
        .actions
        .iter()
        .flat_map(|a| &a.rules)
        .flat_map(|r| &r.conditions)
        .flat_map(|c| [c.low, c.high])
        .flatten()
        .collect();
    bounds.sort_by(f64::total_cmp);
    bounds.dedup();
    for bound in bounds {
        let features = features_bounded_by(policy, bound);
        for digits in 1..=MAX_DIGITS {
            let rounded = round_significant(bound, digits);
            if rounded == bound {
                break;
            }
            let candidate = replaced(policy, bound, rounded);
            // Only a state with one of those features between the two values can change action.
            let (lo, hi) = (bound.min(rounded), bound.max(rounded));
            let moved = |s: &[f32]| {
                features
                    .iter()
                    .any(|&f| (lo..=hi).contains(&f64::from(s[f])))
            };
            if well_formed(&candidate)
                && states
                    .iter()
                    .zip(&reference)
                    .filter(|(s, _)| moved(s))
                    .all(|(s, &a)| candidate.act(s) == a)
            {
                *policy = candidate;
                break;
            }
        }
    }
    for rule in policy.actions.iter_mut().flat_map(|a| &mut a.rules) {
        rule.rule = rule
            .conditions
            .iter()
            .map(super::Condition::text)
            .collect::<Vec<_>>()
            .join(" AND ");
    }
}

/// The features of the conditions that have `bound` as a bound.
fn features_bounded_by(policy: &CompactPolicy, bound: f64) -> Vec<usize> {
    let mut features: Vec<usize> = policy
        .actions
        .iter()
        .flat_map(|a| &a.rules)
        .flat_map(|r| &r.conditions)
        .filter(|c| c.low == Some(bound) || c.high == Some(bound))
        .map(|c| c.index)
        .collect();
    features.sort_unstable();
    features.dedup();
    features
}

/// The policy with every bound equal to `from` set to `to`.
fn replaced(policy: &CompactPolicy, from: f64, to: f64) -> CompactPolicy {
    let mut out = policy.clone();
    for c in out
        .actions
        .iter_mut()
        .flat_map(|a| &mut a.rules)
        .flat_map(|r| &mut r.conditions)
    {
        for bound in [&mut c.low, &mut c.high].into_iter().flatten() {
            if *bound == from {
                *bound = to;
            }
        }
    }
    out
}

/// Whether every interval still has its low bound below its high one.
fn well_formed(policy: &CompactPolicy) -> bool {
    policy
        .actions
        .iter()
        .flat_map(|a| &a.rules)
        .flat_map(|r| &r.conditions)
        .all(|c| match (c.low, c.high) {
            (Some(lo), Some(hi)) => lo < hi,
            _ => true,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_round_to_the_nearest_short_decimal() {
        assert_eq!(round_significant(0.005_972_3, 1), 0.006);
        assert_eq!(round_significant(0.005_972_3, 3), 0.005_97);
        assert_eq!(round_significant(-123.456, 2), -120.0);
        assert_eq!(round_significant(0.0, 3), 0.0);
    }
}
