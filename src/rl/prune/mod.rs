//! Pruning: a trained Tsetlin-machine agent cut down to a clause budget, its kept clauses re-weighted
//! so that its greedy policy stays the full agent's. The result is an approximator of the same kind
//! (per-action machines become integer-weighted), so a pruned agent acts, explains, evaluates and
//! trains like any other.
//!
//! **Method.** States come from the full agent's greedy rollouts with a little ε noise, then (DAgger
//! style) from the pruned agent's own rollouts, always labelled with the full agent's values and
//! greedy action; states with the same literals are one state, weighted by visits. Clauses are chosen
//! by greedy forward selection and their weights refit by coordinate descent ([`fit`]); real weights
//! are rounded at the coarsest resolution that keeps the fit's agreement ([`view`]). Of every round's
//! pruned agent, the one that scores best on validation episodes is kept. A dueling agent's value
//! machine gets an eighth of the budget (it moves every action's Q alike, so it cannot change a
//! decision) and is fit to the full value alone.

mod fit;
mod view;

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::approximator::Approximator;
use super::config::{AgentConfig, ApproximatorConfig, ValidConfig};
use super::eval::{ByObservation, EvaluationReport, Greedy, run_episodes};
use super::margin::margin;
use crate::env::{EnvError, EnvSource};
use crate::tm::TmError;
use crate::tm::random::TmRng;
pub use view::clause_count;
use view::{Problems, States};

/// What a pruning did and how well its result follows the full agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PruneReport {
    /// The clause budget asked for.
    pub max_clauses: usize,
    /// Clauses the pruned agent keeps, in all its machines.
    pub clauses: usize,
    /// Clauses of the full agent.
    pub full_clauses: usize,
    /// Share of states (the full agent's and the pruned agent's fresh greedy rollouts) on which the
    /// pruned agent takes the full agent's greedy action.
    pub fidelity: f64,
    /// Both agents' greedy episodes on the same seeds.
    pub evaluation: PrunedEvaluation,
    /// How long the explanations of the pruned agent's decisions are.
    pub explanations: ExplanationLength,
    /// Distinct states the weights were fit on.
    pub states: usize,
    /// Seconds the pruning took.
    pub seconds: f64,
    /// Seed of the pruning's rollouts.
    pub seed: u64,
}

/// Greedy episodes of the pruned agent and of the full one on the same seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrunedEvaluation {
    /// The pruned agent.
    pub pruned: EvaluationReport,
    /// The full agent.
    pub full: EvaluationReport,
    /// First evaluation seed.
    pub seed: u64,
}

/// Over the pruned agent's evaluation steps: how many clauses carry [`EXPLAINED_SHARE`] of the
/// chosen action's margin over the runner-up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExplanationLength {
    /// The share of the margin the counted clauses carry.
    pub share: f64,
    /// Median number of clauses.
    pub median_clauses: f64,
    /// 90th percentile.
    pub p90_clauses: f64,
    /// Decisions counted.
    pub decisions: usize,
}

/// The share of a decision's margin an explanation's listed clauses must carry.
pub const EXPLAINED_SHARE: f64 = 0.8;

/// Why an approximator cannot be pruned.
#[derive(Debug, thiserror::Error)]
pub enum PruneError {
    /// It is not a Tsetlin machine.
    #[error("only Tsetlin-machine agents can be pruned; this one is an MLP")]
    NotATsetlinMachine,
    /// The budget is outside what the agent allows.
    #[error(
        "must be in {min}..={max} for this agent (one clause per machine up to all it has), got {got}"
    )]
    Budget {
        /// Least budget (one clause per machine).
        min: usize,
        /// Its clauses.
        max: usize,
        /// Asked for.
        got: usize,
    },
    /// An episode could not run.
    #[error("{0}")]
    Env(#[from] EnvError),
    /// The pruned machines could not be built.
    #[error("{0}")]
    Machine(#[from] TmError),
}

/// Checks that `full` can be pruned to `max_clauses`: a Tsetlin machine, and a budget of one clause
/// per machine up to all it has.
pub fn check_budget(full: &Approximator, max_clauses: usize) -> Result<(), PruneError> {
    let least = match full {
        Approximator::PerAction { machines, .. } => machines.len(),
        Approximator::Shared { .. } => 1,
        Approximator::Dueling { .. } => 2,
        Approximator::Mlp(_) => return Err(PruneError::NotATsetlinMachine),
    };
    let most = clause_count(full).max(least);
    if !(least..=most).contains(&max_clauses) {
        return Err(PruneError::Budget {
            min: least,
            max: most,
            got: max_clauses,
        });
    }
    Ok(())
}

/// Seeds of the pruning's rollouts, apart from evaluation and distillation seeds: a window of 10 000
/// per pruning seed (round k's rollouts at +1000·k, fidelity's at +9000, validation's at +9500).
const PRUNE_SEEDS: u64 = 8_000_000;
/// DAgger rounds after the first fit.
const ROUNDS: u64 = 3;
/// Episodes per rollout batch.
const EPISODES: u32 = 20;
/// Episodes that judge each round's pruned agent.
const VALIDATION_EPISODES: u32 = 50;
/// ε of the full agent's first rollouts.
const NOISE: f64 = 0.1;
/// Distinct states kept for the fit.
const MAX_STATES: usize = 30_000;

/// A pruned approximator with its report.
pub struct Pruned {
    /// The pruned approximator.
    pub approximator: Approximator,
    /// What the pruning did.
    pub report: PruneReport,
}

/// Prunes `full` to at most `max_clauses` clauses in all. `eval_episodes` greedy episodes from
/// `eval_seed` evaluate both; `cancelled` ends the work early (the result is then `None`). CPU work of
/// seconds: keep it off the async runtime.
pub fn prune(
    full: &Approximator,
    source: &EnvSource,
    max_clauses: usize,
    seed: u64,
    eval_episodes: u32,
    eval_seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<Pruned>, PruneError> {
    let started = std::time::Instant::now();
    check_budget(full, max_clauses)?;
    let encoder = full.encoder().expect("a Tsetlin machine has an encoder");
    let n_actions = full.n_actions();
    let base = PRUNE_SEEDS.wrapping_add(seed.wrapping_mul(10_000));
    let mut rng = TmRng::seed_from_u64(seed ^ 0x9a_0e);
    let mut states = States::default();
    let mut literals = full.scratch();
    let mut full_greedy = Greedy::new(full);
    let mut record = |states: &mut States, obs: &[f32]| {
        encoder
            .encode(obs, &mut literals)
            .expect("environment observations fit the encoder");
        states.visit(obs, &literals);
    };
    {
        let mut actor = ByObservation(|obs: &[f32]| {
            record(&mut states, obs);
            if rng.random::<f64>() < NOISE {
                rng.random_range(0..n_actions)
            } else {
                full_greedy.action(obs)
            }
        });
        run_episodes(source, EPISODES, base, &mut actor, cancelled)?;
    }
    let validation_seed = base.wrapping_add(9_500);
    let never = || false;
    let mut best: Option<(f64, Approximator, usize)> = None;
    for round in 0..=ROUNDS {
        if cancelled() {
            return Ok(None);
        }
        let kept = fit_states(&states, MAX_STATES, &mut rng);
        let problems = view::problems(full, &kept).ok_or(PruneError::NotATsetlinMachine)?;
        let pruned = fit_and_build(full, &problems, &kept, max_clauses, cancelled)?;
        let score = run_episodes(
            source,
            VALIDATION_EPISODES,
            validation_seed,
            &mut Greedy::new(&pruned),
            &never,
        )?
        .mean();
        if best.as_ref().is_none_or(|(s, _, _)| score > *s) {
            best = Some((score, pruned.clone(), kept.len()));
        }
        if round < ROUNDS {
            let mut pruned_greedy = Greedy::new(&pruned);
            let mut actor = ByObservation(|obs: &[f32]| {
                record(&mut states, obs);
                pruned_greedy.action(obs)
            });
            let from = base.wrapping_add(1000 * (round + 1));
            run_episodes(source, EPISODES, from, &mut actor, cancelled)?;
        }
    }
    let Some((_, approximator, fit_on)) = best else {
        return Ok(None);
    };
    if cancelled() {
        return Ok(None);
    }
    let fidelity = fidelity(full, &approximator, source, base.wrapping_add(9_000))?;
    let mut decisions: Vec<usize> = Vec::new();
    let pruned_eval = {
        let mut greedy = Greedy::new(&approximator);
        let mut actor = ByObservation(|obs: &[f32]| {
            if let Ok(Some(m)) = margin(&approximator, obs) {
                decisions.push(m.carrying(EXPLAINED_SHARE).len());
            }
            greedy.action(obs)
        });
        run_episodes(source, eval_episodes, eval_seed, &mut actor, &never)?
    };
    let full_eval = run_episodes(
        source,
        eval_episodes,
        eval_seed,
        &mut Greedy::new(full),
        &never,
    )?;
    decisions.sort_unstable();
    let quantile = |q: f64| {
        decisions
            .get(((decisions.len() as f64 - 1.0) * q).round() as usize)
            .map_or(0.0, |&n| n as f64)
    };
    let report = PruneReport {
        max_clauses,
        clauses: clause_count(&approximator),
        full_clauses: clause_count(full),
        fidelity,
        evaluation: PrunedEvaluation {
            pruned: pruned_eval.report(0, 0),
            full: full_eval.report(0, 0),
            seed: eval_seed,
        },
        explanations: ExplanationLength {
            share: EXPLAINED_SHARE,
            median_clauses: quantile(0.5),
            p90_clauses: quantile(0.9),
            decisions: decisions.len(),
        },
        states: fit_on,
        seconds: started.elapsed().as_secs_f64(),
        seed,
    };
    Ok(Some(Pruned {
        approximator,
        report,
    }))
}

/// At most `max` of the visited states, a random subset when there are more (every round stays
/// represented).
fn fit_states(states: &States, max: usize, rng: &mut TmRng) -> States {
    let mut order: Vec<usize> = (0..states.len()).collect();
    if order.len() > max {
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        order.truncate(max);
        order.sort_unstable();
    }
    let mut kept = States::default();
    for i in order {
        kept.visit(&states.observations[i], &states.literals[i]);
        *kept.counts.last_mut().expect("just visited") = states.counts[i];
    }
    kept
}

/// Fits the problems within the budget and builds the pruned approximator at the coarsest weight
/// resolution that keeps the fit's agreement with the full agent on the states.
fn fit_and_build(
    full: &Approximator,
    problems: &Problems,
    states: &States,
    max_clauses: usize,
    cancelled: &dyn Fn() -> bool,
) -> Result<Approximator, PruneError> {
    let value_budget = problems
        .value
        .as_ref()
        .map_or(0, |_| (max_clauses / 8).max(1));
    let policy_fit = problems.policy.fit(max_clauses - value_budget, cancelled);
    let value_fit = problems
        .value
        .as_ref()
        .map(|p| p.fit(value_budget, cancelled));
    let m_value = value_fit.as_ref().map_or(1, view::value_resolution);
    let goal = problems.policy.agreement(&policy_fit.z) - 0.002;
    let labels: Vec<usize> = problems.policy.rows.iter().map(|r| r.label).collect();
    let mut best: Option<(f64, Approximator)> = None;
    let mut m = 1;
    while m <= view::MAX_RESOLUTION {
        let fits = (&policy_fit, value_fit.as_ref());
        let pruned = match view::assemble(full, problems, fits, m, m_value) {
            Ok(pruned) => pruned,
            // Even resolution 1 passes the threshold's limit: say why.
            Err(e) if best.is_none() => return Err(e.into()),
            // A finer resolution would pass it: keep the best so far.
            Err(_) => break,
        };
        let agree = agreement(&pruned, states, &labels);
        let enough = agree >= goal;
        if best.as_ref().is_none_or(|(a, _)| agree > *a) {
            best = Some((agree, pruned));
        }
        if enough {
            break;
        }
        m *= 2;
    }
    Ok(best
        .expect("resolution 1 was built, or its error returned")
        .1)
}

/// The visit-weighted share of `states` on which `pruned` acts as `labels` say.
fn agreement(pruned: &Approximator, states: &States, labels: &[usize]) -> f64 {
    let mut greedy = Greedy::new(pruned);
    let total: f64 = states.counts.iter().sum();
    let agree: f64 = states
        .observations
        .iter()
        .zip(labels)
        .zip(&states.counts)
        .filter(|((obs, label), _)| greedy.action(obs) == **label)
        .map(|(_, &c)| c)
        .sum();
    agree / total.max(1.0)
}

/// The share of states on fresh rollouts of both agents where the pruned one acts as the full one.
fn fidelity(
    full: &Approximator,
    pruned: &Approximator,
    source: &EnvSource,
    first_seed: u64,
) -> Result<f64, EnvError> {
    let never = || false;
    let mut full_greedy = Greedy::new(full);
    let mut pruned_greedy = Greedy::new(pruned);
    let (mut agree, mut total) = (0usize, 0usize);
    for pruned_drives in [false, true] {
        let mut actor = ByObservation(|obs: &[f32]| {
            let (f, p) = (full_greedy.action(obs), pruned_greedy.action(obs));
            agree += usize::from(f == p);
            total += 1;
            if pruned_drives { p } else { f }
        });
        run_episodes(source, EPISODES, first_seed, &mut actor, &never)?;
    }
    Ok(agree as f64 / total.max(1) as f64)
}

/// The configuration of an agent pruned from one of `parent`'s: the same in everything but the
/// machines' sizes, thresholds and weight caps (and per-action machines become integer-weighted).
pub fn pruned_config(parent: &ValidConfig, pruned: &Approximator) -> AgentConfig {
    let mut config = AgentConfig::clone(parent);
    let set = |tm: &mut super::config::TmParams, c: &crate::tm::TmConfig, clauses: usize| {
        tm.clauses = clauses;
        tm.threshold = c.threshold;
        tm.weight_cap = c.weight_cap;
    };
    match (&mut config.approximator, pruned) {
        (
            ApproximatorConfig::Rtm { tm, .. } | ApproximatorConfig::IwRtm { tm, .. },
            Approximator::PerAction { machines, .. },
        ) => {
            let most = machines.iter().map(|m| m.bank().n_clauses()).max();
            set(tm, machines[0].config(), most.unwrap_or(1));
        }
        (ApproximatorConfig::MultiOutput { tm, .. }, Approximator::Shared { machine, .. }) => {
            set(tm, machine.config(), machine.bank().n_clauses());
        }
        (
            ApproximatorConfig::Dueling { tm, value, .. },
            Approximator::Dueling {
                value: v,
                advantage,
                ..
            },
        ) => {
            set(tm, advantage.config(), advantage.bank().n_clauses());
            set(value, v.config(), v.bank().n_clauses());
        }
        _ => {}
    }
    // Pruned per-action machines are integer-weighted.
    if let ApproximatorConfig::Rtm {
        encoder,
        tm,
        q_range,
    } = &config.approximator
    {
        config.approximator = ApproximatorConfig::IwRtm {
            encoder: encoder.clone(),
            tm: tm.clone(),
            q_range: *q_range,
        };
    }
    config
}
