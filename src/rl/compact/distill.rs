//! DAgger distillation: rollouts of the full agent (then of the compact policy, labelled by the full
//! agent) grow trees, the best on validation episodes is kept, and its fidelity and evaluations are
//! measured.

use rand::{Rng, SeedableRng};

use super::round::round_thresholds;
use super::tree::{Criterion, Labelled, Leaf, grow, majority};
use super::{ActionRules, CompactPolicy, Condition, Limits, PolicyEvaluation, Rule};
use crate::env::{EnvError, EnvSource, EnvSpec, Environment, Slot};
use crate::rl::approximator::Approximator;
use crate::rl::eval::{Actor, ByObservation, EvaluationReport, Greedy, run_episode, run_episodes};
use crate::tm::random::TmRng;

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
    // Readable bounds: as few digits as keep the policy's actions on its validation episodes' states.
    let mut states: Vec<Vec<f32>> = Vec::new();
    let mut recorder = ByObservation(|obs: &[f32]| {
        states.push(obs.to_vec());
        policy.act(obs)
    });
    run_episodes(
        source,
        VALIDATION_EPISODES,
        validation_seed,
        &mut recorder,
        &never,
    )?;
    round_thresholds(&mut policy, &states);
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
) -> Result<crate::rl::eval::Evaluation, EnvError> {
    let mut actor = ByObservation(|obs: &[f32]| policy.act(obs));
    run_episodes(source, episodes, first_seed, &mut actor, cancelled)
}
