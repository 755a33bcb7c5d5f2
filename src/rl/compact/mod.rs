//! Compact policies: a handful of interval rules per action that a person can read, distilled from a
//! trained agent's greedy behaviour.
//!
//! **Semantics.** A rule is a conjunction of at most `max_conditions` interval conditions
//! `low ≤ feature < high` (either end open) on the observation, rounded to float32 as the server reads
//! it, with a weight. The action is the argmax of the summed weights of the rules that fire; ties go to
//! the lowest action index; when no rule fires the action is `default_action`.
//!
//! **Method**: DAgger-style
//! distillation into a decision tree over the observation features. States come from the full agent's
//! greedy rollouts (with a little ε noise, to see around its path) and then from the compact policy's
//! own rollouts, always labelled with the full agent's greedy action, so the small policy is taught
//! where it actually goes. The tree grows best split first (most labels fixed), a leaf may split only
//! on features its path already uses once it has `max_conditions` of them, and growth stops at
//! `max_rules_per_action` leaves for every action but the default one. Each leaf is a rule: its
//! path's bounds merge into one interval per feature. The default action's leaves need no rule (no
//! rule fires there), and since the leaves partition the observation space at most one rule fires.
//! Of every DAgger round's tree, the one that scores best on validation episodes is kept.

//!
//! The module's parts: the policy itself and its decisions (here), [`text`] for people, the tree
//! learner (`tree`), and the DAgger distillation that feeds it rollouts ([`distill`]).

mod distill;
mod round;
mod text;
mod tree;

pub use distill::{compact_episodes, distill};
pub use text::text;

use serde::{Deserialize, Serialize};

use super::config::{ConfigError, Distill};
use super::eval::EvaluationReport;
use crate::count::{Count, MAX_COUNT};
use crate::env::EnvSpec;

/// The size limits of a compact policy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    /// Rules listed for each action.
    pub max_rules_per_action: usize,
    /// Interval conditions in each rule (distinct features).
    pub max_conditions: usize,
    /// The narrowest interval a rule may give a feature, as a share of the feature's range over the
    /// full agent's rollouts (0 for policies stored before there was one).
    #[serde(default)]
    pub min_interval_share: f64,
}

/// The default [`Limits::min_interval_share`]: no interval narrower than 2 % of the range seen.
pub const DEFAULT_MIN_INTERVAL_SHARE: f64 = 0.02;

impl Limits {
    /// Checks every limit: the rule and condition limits are counts in 1..=[`MAX_COUNT`], the
    /// interval share a number in [0, 0.5) (half the range would leave a feature no split at all).
    /// The error names the first limit that is wrong (its field name) and what is allowed.
    pub fn check(&self) -> Result<(), (&'static str, String)> {
        for (field, n) in [
            ("max_rules_per_action", self.max_rules_per_action),
            ("max_conditions", self.max_conditions),
        ] {
            if Count::parse(field, n as u64).is_err() {
                return Err((field, format!("must be in 1..={MAX_COUNT}, got {n}")));
            }
        }
        let share = self.min_interval_share;
        if !(0.0..0.5).contains(&share) {
            let message = format!("must be at least 0 and below 0.5, got {share}");
            return Err(("min_interval_share", message));
        }
        Ok(())
    }
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_rules_per_action: 10,
            max_conditions: 4,
            min_interval_share: DEFAULT_MIN_INTERVAL_SHARE,
        }
    }
}

impl Default for Distill {
    fn default() -> Self {
        let limits = Limits::default();
        Self {
            max_rules_per_action: limits.max_rules_per_action,
            max_conditions: limits.max_conditions,
            min_interval_share: limits.min_interval_share,
        }
    }
}

impl Distill {
    /// The compact policy's limits.
    pub fn limits(&self) -> Limits {
        Limits {
            max_rules_per_action: self.max_rules_per_action,
            max_conditions: self.max_conditions,
            min_interval_share: self.min_interval_share,
        }
    }

    /// Checks every limit ([`Limits::check`]), naming the first one that is wrong.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.limits()
            .check()
            .map_err(|(field, message)| ConfigError {
                field: format!("selection.distill.{field}"),
                message,
            })
    }
}

/// One interval condition: `low ≤ feature < high`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Condition {
    /// The feature's name.
    pub feature: String,
    /// Its index in the observation.
    pub index: usize,
    /// Lower bound (inclusive), or none.
    pub low: Option<f64>,
    /// Upper bound (exclusive), or none.
    pub high: Option<f64>,
}

impl Condition {
    fn holds(&self, obs: &[f32]) -> bool {
        let x = f64::from(obs[self.index]);
        self.low.is_none_or(|low| x >= low) && self.high.is_none_or(|high| x < high)
    }

    /// The condition as text, its bounds printed exactly (shortest form that reads back the same).
    pub fn text(&self) -> String {
        match (self.low, self.high) {
            (Some(lo), Some(hi)) => format!("{lo} ≤ {} < {hi}", self.feature),
            (Some(lo), None) => format!("{} ≥ {lo}", self.feature),
            (None, Some(hi)) => format!("{} < {hi}", self.feature),
            (None, None) => format!("any {}", self.feature),
        }
    }
}

/// One rule of an action.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rule {
    /// The rule as text.
    pub rule: String,
    /// Its conditions (all must hold).
    pub conditions: Vec<Condition>,
    /// Its vote: the share of the distillation states in its region where the full agent chose the
    /// rule's action.
    pub weight: f64,
}

impl Rule {
    /// Whether every condition holds for `obs`.
    pub fn fires(&self, obs: &[f32]) -> bool {
        self.conditions.iter().all(|c| c.holds(obs))
    }
}

/// The rules of one action.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ActionRules {
    /// Action index.
    pub action: usize,
    /// Action name.
    pub action_name: String,
    /// Its rules.
    pub rules: Vec<Rule>,
}

/// The greedy evaluations of the compact policy and of the full agent it was distilled from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PolicyEvaluation {
    /// The compact policy.
    pub compact: EvaluationReport,
    /// The full agent, on the same seeds.
    pub full: EvaluationReport,
    /// First evaluation seed.
    pub seed: u64,
}

/// A compact rule policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompactPolicy {
    /// The environment.
    pub env: String,
    /// The rules of every action (an action may have none).
    pub actions: Vec<ActionRules>,
    /// The action when no rule fires.
    pub default_action: usize,
    /// Its name.
    pub default_action_name: String,
    /// Share of the states visited by the full agent's and the compact policy's own greedy rollouts
    /// where both choose the same action.
    pub fidelity: f64,
    /// Both policies' greedy evaluations.
    pub evaluation: PolicyEvaluation,
    /// The limits it was built under.
    pub limits: Limits,
    /// The training episodes of the agent snapshot it was distilled from.
    pub built_at_episode: u64,
    /// The seed of the distillation.
    pub seed: u64,
}

/// The rules that fired for one observation, and the action.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompactDecision {
    /// The chosen action.
    pub action: usize,
    /// Its name.
    pub action_name: String,
    /// Summed weights of the fired rules, per action.
    pub scores: Vec<f64>,
    /// Whether no rule fired (the default action was taken).
    pub default: bool,
    /// The rules that fired: (action, rule index, rule).
    pub fired: Vec<FiredRule>,
}

/// A rule that fired.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FiredRule {
    /// Its action.
    pub action: usize,
    /// Its index among the action's rules.
    pub index: usize,
    /// Its text.
    pub rule: String,
    /// Its weight.
    pub weight: f64,
}

impl CompactPolicy {
    /// The action for `obs` and the rules behind it.
    pub fn decide(&self, obs: &[f32]) -> CompactDecision {
        let mut fired = Vec::new();
        let (scores, action) = self.score(obs, |action, index, rule| {
            fired.push(FiredRule {
                action,
                index,
                rule: rule.rule.clone(),
                weight: rule.weight,
            })
        });
        CompactDecision {
            action,
            action_name: self.action_name(action),
            scores,
            default: fired.is_empty(),
            fired,
        }
    }

    /// The action for `obs` (what [`Self::decide`] chooses, without collecting the fired rules).
    pub fn act(&self, obs: &[f32]) -> usize {
        self.score(obs, |_, _, _| {}).1
    }

    /// Every action's summed weight for `obs` and the action chosen, calling `fired(action, index,
    /// rule)` for each rule that fires, in order: the largest summed weight among actions with a
    /// fired rule, ties to the lowest index, the default action when none fired.
    fn score(&self, obs: &[f32], mut fired: impl FnMut(usize, usize, &Rule)) -> (Vec<f64>, usize) {
        let n = self
            .actions
            .iter()
            .map(|a| a.action + 1)
            .max()
            .unwrap_or(0)
            .max(self.default_action + 1);
        let mut scores = vec![0.0; n];
        let mut any = vec![false; n];
        for rules in &self.actions {
            for (index, rule) in rules.rules.iter().enumerate() {
                if rule.fires(obs) {
                    scores[rules.action] += rule.weight;
                    any[rules.action] = true;
                    fired(rules.action, index, rule);
                }
            }
        }
        let max = (0..n)
            .filter(|&a| any[a])
            .map(|a| scores[a])
            .fold(f64::NEG_INFINITY, f64::max);
        let action = (0..n)
            .find(|&a| any[a] && scores[a] == max)
            .unwrap_or(self.default_action);
        (scores, action)
    }

    fn action_name(&self, action: usize) -> String {
        if action == self.default_action {
            return self.default_action_name.clone();
        }
        self.actions
            .iter()
            .find(|a| a.action == action)
            .map(|a| a.action_name.clone())
            .unwrap_or_default()
    }

    /// Rules listed, over all actions.
    pub fn rule_count(&self) -> usize {
        self.actions.iter().map(|a| a.rules.len()).sum()
    }

    /// Checks a deserialized policy against an environment.
    pub fn check(&self, spec: &EnvSpec) -> Result<(), PolicyMismatch> {
        if self.env != spec.name {
            return Err(PolicyMismatch::Environment {
                policy: self.env.clone(),
                agent: spec.name,
            });
        }
        if self.default_action >= spec.n_actions() {
            return Err(PolicyMismatch::DefaultAction);
        }
        for a in &self.actions {
            if a.action >= spec.n_actions() {
                return Err(PolicyMismatch::RuleAction);
            }
            for rule in &a.rules {
                if !rule.weight.is_finite()
                    || rule.conditions.iter().any(|c| c.index >= spec.obs_dim())
                {
                    return Err(PolicyMismatch::Rule);
                }
            }
        }
        Ok(())
    }
}

/// Why a (stored or imported) compact policy does not fit an agent's environment.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PolicyMismatch {
    /// It was built for another environment.
    #[error("the policy is for {policy}, not {agent}")]
    Environment {
        /// The policy's environment.
        policy: String,
        /// The agent's.
        agent: &'static str,
    },
    /// Its default action is not one of the environment's.
    #[error("default action out of range")]
    DefaultAction,
    /// A rule's action is not one of the environment's.
    #[error("rule action out of range")]
    RuleAction,
    /// A rule's weight is not finite or a condition names a feature the environment lacks.
    #[error("a rule does not fit the environment")]
    Rule,
}

#[cfg(test)]
mod tests {
    use super::tree::{Criterion, Labelled, Leaf, grow};
    use super::*;
    use crate::tm::random::TmRng;
    use rand::{Rng, SeedableRng};

    /// How many states the leaves' labels get right.
    fn labels_right(leaves: &[Leaf], data: &[Labelled]) -> usize {
        leaves
            .iter()
            .map(|l| {
                l.samples
                    .iter()
                    .filter(|&&i| data[i].label == l.label)
                    .count()
            })
            .sum()
    }

    #[test]
    fn no_interval_is_narrower_than_its_share_of_the_range() {
        // Action 1 only on a sliver (1 % of the range) that holds half the states: without a floor
        // the tree cuts it out exactly.
        let data: Vec<Labelled> = (0..1000)
            .map(|i| i as f32 / 500.0 - 1.0)
            .chain((0..1000).map(|i| 0.3 + i as f32 / 50_000.0))
            .map(|x| Labelled {
                obs: vec![x],
                label: usize::from((0.3..0.32).contains(&x)),
            })
            .collect();
        let width = |leaves: &[Leaf]| {
            leaves
                .iter()
                .map(|l| l.bounds[0].1.unwrap_or(1.0) - l.bounds[0].0.unwrap_or(-1.0))
                .fold(f64::INFINITY, f64::min)
        };
        let mut limits = Limits {
            min_interval_share: 0.0,
            ..Limits::default()
        };
        let free = grow(&data, 2, limits, 0, Criterion::Gini);
        assert!(width(&free) < 0.03, "{}", width(&free));
        limits.min_interval_share = 0.05;
        let floored = grow(&data, 2, limits, 0, Criterion::Gini);
        assert!(width(&floored) >= 0.1 - 1e-9, "{}", width(&floored));
    }

    #[test]
    fn gini_takes_a_split_that_fixes_no_label_yet_and_counting_errors_does_not() {
        // Action 1 only where both features are positive (a quarter of the states): splitting on either
        // feature alone leaves action 0 the majority on both sides, so it fixes no label.
        let data: Vec<Labelled> = (0..400)
            .map(|i| {
                let obs = vec![(i % 20) as f32 - 9.5, (i / 20) as f32 - 9.5];
                let label = usize::from(obs[0] > 0.0 && obs[1] > 0.0);
                Labelled { obs, label }
            })
            .collect();
        let limits = Limits {
            max_rules_per_action: 10,
            max_conditions: 4,
            min_interval_share: 0.0,
        };
        let errors = grow(&data, 2, limits, 0, Criterion::Errors);
        assert_eq!(errors.len(), 1);
        assert_eq!(labels_right(&errors, &data), 300);
        let gini = grow(&data, 2, limits, 0, Criterion::Gini);
        assert_eq!(labels_right(&gini, &data), 400);
        assert_eq!(gini.iter().filter(|l| l.label == 1).count(), 1);
    }

    fn condition(index: usize, low: Option<f64>, high: Option<f64>) -> Condition {
        Condition {
            feature: format!("x{index}"),
            index,
            low,
            high,
        }
    }

    fn policy(rules: Vec<(usize, Vec<Condition>, f64)>, default: usize) -> CompactPolicy {
        let mut actions: Vec<ActionRules> = (0..3)
            .map(|a| ActionRules {
                action: a,
                action_name: format!("a{a}"),
                rules: Vec::new(),
            })
            .collect();
        for (a, conditions, weight) in rules {
            actions[a].rules.push(Rule {
                rule: String::new(),
                conditions,
                weight,
            });
        }
        CompactPolicy {
            env: "MountainCar-v0".into(),
            actions,
            default_action: default,
            default_action_name: format!("a{default}"),
            fidelity: 1.0,
            evaluation: PolicyEvaluation {
                compact: EvaluationReport::empty(),
                full: EvaluationReport::empty(),
                seed: 0,
            },
            limits: Limits::default(),
            built_at_episode: 0,
            seed: 0,
        }
    }

    #[test]
    fn intervals_are_closed_below_and_open_above() {
        let c = condition(0, Some(-0.5), Some(0.25));
        assert!(c.holds(&[-0.5]));
        assert!(c.holds(&[0.0]));
        assert!(!c.holds(&[0.25]));
        assert!(!c.holds(&[-0.51]));
        assert!(condition(0, None, Some(0.0)).holds(&[-1e9]));
        assert!(condition(0, Some(0.0), None).holds(&[1e9]));
    }

    #[test]
    fn summed_weights_decide_ties_go_low_and_no_rule_means_default() {
        let p = policy(
            vec![
                (0, vec![condition(0, Some(0.0), None)], 0.5),
                (2, vec![condition(0, Some(0.0), None)], 0.3),
                (2, vec![condition(1, Some(0.0), None)], 0.3),
                (1, vec![condition(0, Some(10.0), None)], 0.6),
            ],
            1,
        );
        // x0 ≥ 0 only: a0 (0.5) beats a2 (0.3).
        assert_eq!(p.act(&[1.0, -1.0]), 0);
        // Both of a2's rules fire: 0.6 beats 0.5.
        assert_eq!(p.act(&[1.0, 1.0]), 2);
        // a1 0.6 ties a2 0.6 with a0 0.5: the lower index, a1, wins.
        assert_eq!(p.act(&[11.0, 1.0]), 1);
        // Nothing fires: the default action.
        let d = p.decide(&[-1.0, -1.0]);
        assert!(d.default && d.fired.is_empty());
        assert_eq!(d.action, 1);
        assert_eq!(p.decide(&[1.0, 1.0]).fired.len(), 3);
    }

    #[test]
    fn a_tree_respects_both_limits_and_separates_a_linear_boundary() {
        // Label 1 when x0 + x1 > 0: a diagonal needs a staircase of boxes.
        let mut rng = TmRng::seed_from_u64(5);
        let data: Vec<Labelled> = (0..4000)
            .map(|_| {
                let obs = vec![
                    rng.random_range(-1.0f32..1.0),
                    rng.random_range(-1.0f32..1.0),
                    rng.random_range(-1.0f32..1.0),
                ];
                let label = usize::from(obs[0] + obs[1] > 0.0);
                Labelled { obs, label }
            })
            .collect();
        for (rules, conditions) in [(3, 1), (6, 2), (10, 4)] {
            let limits = Limits {
                max_rules_per_action: rules,
                max_conditions: conditions,
                min_interval_share: 0.0,
            };
            let leaves = grow(&data, 2, limits, 0, Criterion::Errors);
            assert!(leaves.iter().filter(|l| l.label == 1).count() <= rules);
            assert!(leaves.iter().all(|l| l.features.len() <= conditions));
            let right = labels_right(&leaves, &data);
            let accuracy = right as f64 / data.len() as f64;
            if conditions >= 2 {
                assert!(
                    accuracy > 0.85,
                    "{rules} rules × {conditions} conditions: {accuracy}"
                );
            }
        }
    }
}
