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

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::approximator::Approximator;
use super::eval::{Actor, ByObservation, EvaluationReport, Greedy, run_episode, run_episodes};
use crate::encode::fmt;
use crate::env::{EnvError, EnvSource, EnvSpec, Environment, Slot};
use crate::tm::random::TmRng;

/// Largest limit a caller may ask for.
pub const MAX_LIMIT: usize = 1000;

/// The size limits of a compact policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limits {
    /// Rules listed for each action.
    pub max_rules_per_action: usize,
    /// Interval conditions in each rule (distinct features).
    pub max_conditions: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_rules_per_action: 10,
            max_conditions: 4,
        }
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

    fn text(&self) -> String {
        match (self.low, self.high) {
            (Some(lo), Some(hi)) => format!("{} ≤ {} < {}", fmt(lo), self.feature, fmt(hi)),
            (Some(lo), None) => format!("{} ≥ {}", self.feature, fmt(lo)),
            (None, Some(hi)) => format!("{} < {}", self.feature, fmt(hi)),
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
        let n = self
            .actions
            .iter()
            .map(|a| a.action + 1)
            .max()
            .unwrap_or(0)
            .max(self.default_action + 1);
        let mut scores = vec![0.0; n];
        let mut fired = Vec::new();
        for rules in &self.actions {
            for (index, rule) in rules.rules.iter().enumerate() {
                if rule.fires(obs) {
                    scores[rules.action] += rule.weight;
                    fired.push(FiredRule {
                        action: rules.action,
                        index,
                        rule: rule.rule.clone(),
                        weight: rule.weight,
                    });
                }
            }
        }
        // The largest summed weight among actions with a fired rule; ties to the lowest index.
        let max = fired
            .iter()
            .map(|f| scores[f.action])
            .fold(f64::NEG_INFINITY, f64::max);
        let action = (0..n)
            .find(|&a| fired.iter().any(|f| f.action == a) && scores[a] == max)
            .unwrap_or(self.default_action);
        let action_name = self.action_name(action);
        CompactDecision {
            action,
            action_name,
            scores,
            default: fired.is_empty(),
            fired,
        }
    }

    /// The action for `obs`.
    pub fn act(&self, obs: &[f32]) -> usize {
        self.decide(obs).action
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
    pub fn check(&self, spec: &EnvSpec) -> Result<(), String> {
        if self.env != spec.name {
            return Err(format!("the policy is for {}, not {}", self.env, spec.name));
        }
        if self.default_action >= spec.n_actions() {
            return Err("default action out of range".into());
        }
        for a in &self.actions {
            if a.action >= spec.n_actions() {
                return Err("rule action out of range".into());
            }
            for rule in &a.rules {
                if !rule.weight.is_finite()
                    || rule.conditions.iter().any(|c| c.index >= spec.obs_dim())
                {
                    return Err("a rule does not fit the environment".into());
                }
            }
        }
        Ok(())
    }
}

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

/// A state the tree learns from: an observation and the full agent's action there.
struct Labelled {
    obs: Vec<f32>,
    label: usize,
}

/// A node's region: per feature the (low, high) bounds its path implies.
type Bounds = Vec<(Option<f64>, Option<f64>)>;

/// A leaf of the growing tree: its region, the features its path splits on, and its states.
struct Leaf {
    bounds: Bounds,
    features: Vec<usize>,
    samples: Vec<usize>,
    label: usize,
}

/// How a tree ranks splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Criterion {
    /// How many more labels the split gets right.
    Errors,
    /// How much it lowers the Gini impurity (in samples): it also takes splits that fix no label yet
    /// but separate the actions for a later split, which counting errors never takes.
    Gini,
}

/// Gini impurity of a set of `n` labels with these counts, times `n`.
fn gini_mass(counts: &[usize]) -> f64 {
    let n: usize = counts.iter().sum();
    if n == 0 {
        return 0.0;
    }
    let squares: f64 = counts.iter().map(|&c| (c * c) as f64).sum();
    n as f64 - squares / n as f64
}

/// The best split of a leaf: feature, threshold, how much better it is by the tree's criterion, and
/// its two sides with their labels.
struct Split {
    feature: usize,
    threshold: f64,
    gain: f64,
    left: (Vec<usize>, usize),
    right: (Vec<usize>, usize),
}

/// Candidate thresholds per feature and leaf.
const CANDIDATES: usize = 48;
/// A split must fix at least this share of a leaf's labels (and at least two), against noise.
const MIN_GAIN_SHARE: f64 = 0.002;

fn label_counts(samples: &[usize], data: &[Labelled], n_actions: usize) -> Vec<usize> {
    let mut counts = vec![0usize; n_actions];
    for &i in samples {
        counts[data[i].label] += 1;
    }
    counts
}

/// The most frequent label of these counts (ties to the lowest action) and its count.
fn majority_of(counts: &[usize]) -> (usize, usize) {
    let label = (0..counts.len())
        .max_by_key(|&a| (counts[a], std::cmp::Reverse(a)))
        .unwrap_or(0);
    (label, counts.get(label).copied().unwrap_or(0))
}

fn majority(samples: &[usize], data: &[Labelled], n_actions: usize) -> (usize, usize) {
    majority_of(&label_counts(samples, data, n_actions))
}

/// The best split of `leaf` by `criterion`, if it gains enough. Each feature's candidate thresholds
/// (midpoints between at most [`CANDIDATES`] evenly spaced distinct values) are scored in one sweep
/// over the leaf's states sorted by that feature; only the winner's two sides are built.
fn best_split(
    leaf: &Leaf,
    data: &[Labelled],
    n_actions: usize,
    limits: Limits,
    criterion: Criterion,
) -> Option<Split> {
    let total = label_counts(&leaf.samples, data, n_actions);
    let correct = majority_of(&total).1;
    let impurity = gini_mass(&total);
    let dim = data.first()?.obs.len();
    // (gain, feature, threshold) of the best candidate so far.
    let mut best: Option<(f64, usize, f64)> = None;
    let mut sorted: Vec<(f32, usize)> = Vec::with_capacity(leaf.samples.len());
    let mut values: Vec<f32> = Vec::with_capacity(leaf.samples.len());
    let mut left = vec![0usize; n_actions];
    let mut right = vec![0usize; n_actions];
    for feature in 0..dim {
        if !leaf.features.contains(&feature) && leaf.features.len() >= limits.max_conditions {
            continue;
        }
        sorted.clear();
        sorted.extend(
            leaf.samples
                .iter()
                .map(|&i| (data[i].obs[feature], data[i].label)),
        );
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        values.clear();
        values.extend(sorted.iter().map(|s| s.0));
        values.dedup();
        if values.len() < 2 {
            continue;
        }
        let step = (values.len() - 1).div_ceil(CANDIDATES).max(1);
        left.fill(0);
        let mut next = 0;
        for k in (0..values.len() - 1).step_by(step) {
            let threshold = (f64::from(values[k]) + f64::from(values[k + 1])) / 2.0;
            while next < sorted.len() && f64::from(sorted[next].0) < threshold {
                left[sorted[next].1] += 1;
                next += 1;
            }
            for (r, (t, l)) in right.iter_mut().zip(total.iter().zip(&left)) {
                *r = t - l;
            }
            let gain = match criterion {
                Criterion::Errors => {
                    (majority_of(&left).1 + majority_of(&right).1).saturating_sub(correct) as f64
                }
                Criterion::Gini => impurity - gini_mass(&left) - gini_mass(&right),
            };
            if best.is_none_or(|(g, _, _)| gain > g) {
                best = Some((gain, feature, threshold));
            }
        }
    }
    let floor = (leaf.samples.len() as f64 * MIN_GAIN_SHARE).ceil().max(2.0);
    let (gain, feature, threshold) = best.filter(|&(gain, _, _)| gain >= floor)?;
    let (left, right): (Vec<usize>, Vec<usize>) = leaf
        .samples
        .iter()
        .partition(|&&i| f64::from(data[i].obs[feature]) < threshold);
    let left_label = majority(&left, data, n_actions).0;
    let right_label = majority(&right, data, n_actions).0;
    Some(Split {
        feature,
        threshold,
        gain,
        left: (left, left_label),
        right: (right, right_label),
    })
}

/// Grows a tree on `data` within `limits` and returns its leaves; `default` is the action whose
/// leaves need no rule.
fn grow(
    data: &[Labelled],
    n_actions: usize,
    limits: Limits,
    default: usize,
    criterion: Criterion,
) -> Vec<Leaf> {
    let dim = data.first().map_or(0, |d| d.obs.len());
    let all: Vec<usize> = (0..data.len()).collect();
    let (label, _) = majority(&all, data, n_actions);
    let root = Leaf {
        bounds: vec![(None, None); dim],
        features: Vec::new(),
        samples: all,
        label,
    };
    // Each leaf with its best split, found once when the leaf is made.
    let split_of = |leaf: &Leaf| best_split(leaf, data, n_actions, limits, criterion);
    let mut leaves = vec![(split_of(&root), root)];
    loop {
        // The split that gains most by the criterion without pushing an action past its rule limit.
        let leaves_per_action: Vec<usize> = (0..n_actions)
            .map(|a| leaves.iter().filter(|(_, l)| l.label == a).count())
            .collect();
        let mut chosen: Option<(usize, f64)> = None;
        for (i, (split, leaf)) in leaves.iter().enumerate() {
            let Some(split) = split else {
                continue;
            };
            let mut counts = leaves_per_action.clone();
            counts[leaf.label] -= 1;
            counts[split.left.1] += 1;
            counts[split.right.1] += 1;
            let fits =
                (0..n_actions).all(|a| a == default || counts[a] <= limits.max_rules_per_action);
            if fits && chosen.is_none_or(|(_, gain)| split.gain > gain) {
                chosen = Some((i, split.gain));
            }
        }
        let Some((i, _)) = chosen else {
            return leaves.into_iter().map(|(_, leaf)| leaf).collect();
        };
        let (split, leaf) = leaves.swap_remove(i);
        let split = split.expect("the chosen leaf has a split");
        let mut features = leaf.features.clone();
        if !features.contains(&split.feature) {
            features.push(split.feature);
        }
        let mut left_bounds = leaf.bounds.clone();
        left_bounds[split.feature].1 = Some(
            left_bounds[split.feature]
                .1
                .map_or(split.threshold, |h| h.min(split.threshold)),
        );
        let mut right_bounds = leaf.bounds;
        right_bounds[split.feature].0 = Some(
            right_bounds[split.feature]
                .0
                .map_or(split.threshold, |l| l.max(split.threshold)),
        );
        for child in [
            Leaf {
                bounds: left_bounds,
                features: features.clone(),
                samples: split.left.0,
                label: split.left.1,
            },
            Leaf {
                bounds: right_bounds,
                features,
                samples: split.right.0,
                label: split.right.1,
            },
        ] {
            leaves.push((split_of(&child), child));
        }
    }
}

/// The policy of a grown tree: a rule per leaf of every action but the default one.
fn to_policy(
    leaves: &[Leaf],
    data: &[Labelled],
    spec: &EnvSpec,
    default: usize,
    limits: Limits,
) -> CompactPolicy {
    let names: Vec<&str> = spec.observations.iter().map(|f| f.name).collect();
    let mut actions: Vec<ActionRules> = (0..spec.n_actions())
        .filter(|&a| a != default)
        .map(|a| ActionRules {
            action: a,
            action_name: spec.actions[a].to_string(),
            rules: Vec::new(),
        })
        .collect();
    for leaf in leaves.iter().filter(|l| l.label != default) {
        let conditions: Vec<Condition> = leaf
            .bounds
            .iter()
            .enumerate()
            .filter(|(_, (lo, hi))| lo.is_some() || hi.is_some())
            .map(|(index, &(low, high))| Condition {
                feature: names[index].to_string(),
                index,
                low,
                high,
            })
            .collect();
        let agree = leaf
            .samples
            .iter()
            .filter(|&&i| data[i].label == leaf.label)
            .count();
        let weight = agree as f64 / leaf.samples.len().max(1) as f64;
        let rule = conditions
            .iter()
            .map(Condition::text)
            .collect::<Vec<_>>()
            .join(" AND ");
        let entry = actions
            .iter_mut()
            .find(|a| a.action == leaf.label)
            .expect("every non-default action has an entry");
        entry.rules.push(Rule {
            rule,
            conditions,
            weight: (weight * 1000.0).round() / 1000.0,
        });
    }
    for a in &mut actions {
        a.rules
            .sort_by(|x, y| y.weight.total_cmp(&x.weight).then(x.rule.cmp(&y.rule)));
    }
    CompactPolicy {
        env: spec.name.to_string(),
        actions,
        default_action: default,
        default_action_name: spec.actions[default].to_string(),
        fidelity: 0.0,
        evaluation: PolicyEvaluation {
            compact: EvaluationReport::empty(),
            full: EvaluationReport::empty(),
            seed: 0,
        },
        limits,
        built_at_episode: 0,
        seed: 0,
    }
}

/// Rollouts for distillation and fidelity: states visited by `act` from seeded resets, each with the
/// full agent's greedy action.
fn visit(
    source: &EnvSource,
    full: &Approximator,
    episodes: u32,
    first_seed: u64,
    act: impl FnMut(&[f32], usize) -> usize,
    out: &mut Vec<Labelled>,
) -> Result<(), EnvError> {
    /// Labels every state with the full agent's greedy action, then lets `act` choose.
    struct Labeller<'a, F> {
        full: Greedy<'a>,
        act: F,
        out: &'a mut Vec<Labelled>,
    }
    impl<F: FnMut(&[f32], usize) -> usize> Actor for Labeller<'_, F> {
        fn act(&mut self, env: &dyn Environment) -> usize {
            let obs = env.observation().to_vec();
            let label = self.full.action(&obs);
            let action = (self.act)(&obs, label);
            self.out.push(Labelled { obs, label });
            action
        }
    }
    let mut environment = source.make(Slot::Greedy)?;
    let mut labeller = Labeller {
        full: Greedy::new(full),
        act,
        out,
    };
    for i in 0..episodes {
        let seed = first_seed.wrapping_add(u64::from(i));
        run_episode(environment.as_mut(), Some(seed), &mut labeller, &|| false)?;
    }
    Ok(())
}

/// Seeds of the distillation's rollouts, apart from evaluation seeds: each build seed has a window of
/// 10 000 from here (round k's rollouts at +1000·k, fidelity's at +9000, validation's at +9500).
const DISTILL_SEEDS: u64 = 7_000_000;
/// DAgger rounds after the first tree.
const ROUNDS: u64 = 8;
/// Episodes per rollout batch.
const EPISODES: u32 = 20;
/// Episodes that judge each round's tree (the compact policy alone: cheap to run).
const VALIDATION_EPISODES: u32 = 100;
/// ε of the full agent's first rollouts.
const NOISE: f64 = 0.1;
/// States kept for the tree (a random subset of the rest).
const MAX_STATES: usize = 60_000;

/// Distils the greedy policy of `full` into a compact policy within `limits`. `eval_episodes` greedy
/// episodes from `eval_seed` on evaluate both policies; `cancelled` ends the work early (the result is
/// then `None`).
pub fn distill(
    full: &Approximator,
    source: &EnvSource,
    limits: Limits,
    seed: u64,
    eval_episodes: u32,
    eval_seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<CompactPolicy>, EnvError> {
    let spec = source.spec();
    let never = || false;
    let mut rng = TmRng::seed_from_u64(seed ^ 0xd15_711);
    let base = DISTILL_SEEDS.wrapping_add(seed.wrapping_mul(10_000));
    let n_actions = spec.n_actions();
    let mut data = Vec::new();
    visit(
        source,
        full,
        EPISODES,
        base,
        |_, label| {
            if rng.random::<f64>() < NOISE {
                rng.random_range(0..n_actions)
            } else {
                label
            }
        },
        &mut data,
    )?;
    let all: Vec<usize> = (0..data.len()).collect();
    let default = majority(&all, &data, n_actions).0;
    let validation_seed = base.wrapping_add(9_500);
    let mut best: Option<(f64, CompactPolicy)> = None;
    for round in 0..=ROUNDS {
        if cancelled() {
            return Ok(None);
        }
        if data.len() > MAX_STATES {
            // Keep a random subset: every round's states stay represented.
            for i in (1..data.len()).rev() {
                data.swap(i, rng.random_range(0..=i));
            }
            data.truncate(MAX_STATES);
        }
        // A tree by each criterion; the better on validation episodes goes on.
        let mut round_best: Option<(f64, CompactPolicy)> = None;
        for criterion in [Criterion::Errors, Criterion::Gini] {
            let leaves = grow(&data, n_actions, limits, default, criterion);
            let policy = to_policy(&leaves, &data, spec, default, limits);
            let score = compact_episodes(
                source,
                &policy,
                VALIDATION_EPISODES,
                validation_seed,
                &never,
            )?
            .mean();
            if round_best.as_ref().is_none_or(|(s, _)| score > *s) {
                round_best = Some((score, policy));
            }
        }
        let (score, policy) = round_best.expect("two trees");
        if best.as_ref().is_none_or(|(s, _)| score > *s) {
            best = Some((score, policy.clone()));
        }
        if round < ROUNDS {
            let from = base.wrapping_add(1000 * (round + 1));
            visit(
                source,
                full,
                EPISODES,
                from,
                |obs, _| policy.act(obs),
                &mut data,
            )?;
        }
    }
    let Some((_, mut policy)) = best else {
        return Ok(None);
    };
    if cancelled() {
        return Ok(None);
    }
    // Fidelity on fresh rollouts of both policies.
    let mut states = Vec::new();
    let fidelity_seed = base.wrapping_add(9_000);
    visit(
        source,
        full,
        EPISODES,
        fidelity_seed,
        |_, label| label,
        &mut states,
    )?;
    visit(
        source,
        full,
        EPISODES,
        fidelity_seed,
        |obs, _| policy.act(obs),
        &mut states,
    )?;
    let agree = states
        .iter()
        .filter(|s| policy.act(&s.obs) == s.label)
        .count();
    policy.fidelity = agree as f64 / states.len().max(1) as f64;
    policy.evaluation = PolicyEvaluation {
        compact: compact_episodes(source, &policy, eval_episodes, eval_seed, &never)?.report(0, 0),
        full: run_episodes(
            source,
            eval_episodes,
            eval_seed,
            &mut Greedy::new(full),
            &never,
        )?
        .report(0, 0),
        seed: eval_seed,
    };
    policy.seed = seed;
    Ok(Some(policy))
}

/// Runs `episodes` episodes of a compact policy, episode i reset with `first_seed + i`.
/// Stops early (with the episodes so far) once `cancelled` turns true.
pub fn compact_episodes(
    source: &EnvSource,
    policy: &CompactPolicy,
    episodes: u32,
    first_seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Result<super::eval::Evaluation, EnvError> {
    let mut actor = ByObservation(|obs: &[f32]| policy.act(obs));
    run_episodes(source, episodes, first_seed, &mut actor, cancelled)
}

#[cfg(test)]
mod tests {
    use super::*;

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
