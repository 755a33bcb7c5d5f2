//! A Tsetlin-machine approximator seen as a fitting problem, and the pruned approximator built back
//! from a fit.
//!
//! Per-action machines give one output each, with weights ≥ 0 (an integer-weighted RTM); a shared
//! bank gives every output a signed weight per clause; a dueling agent's advantage bank is the policy
//! (the value adds the same V(s) to every action) and its value machine a separate one-output fit.
//! Weights are refit in the machine's own votes; integer weights come from rounding them at a
//! resolution `m`: the pruned machine's threshold is the full one's times `m`, so its Q range is the
//! same and one of its votes is 1/`m` of the full machine's.

use super::fit::{Candidate, Fit, Head, Problem, Row};
use crate::rl::approximator::{Approximator, greedy};
use crate::tm::{ClauseBank, Literals, MultiOutputRegressor, TmConfig, TmError};

/// The distinct states a pruning learns from: their literals, one observation each, visits.
#[derive(Debug, Default)]
pub struct States {
    /// Literal words of each state.
    pub literals: Vec<Literals>,
    /// An observation of each state (every observation with these literals acts alike).
    pub observations: Vec<Vec<f32>>,
    /// Visits of each state.
    pub counts: Vec<f64>,
    index: std::collections::HashMap<Vec<u64>, usize>,
}

impl States {
    /// Counts one visit of `obs` with literals `literals`.
    pub fn visit(&mut self, obs: &[f32], literals: &Literals) {
        // Looked up by slice: a state seen before costs no allocation.
        if let Some(&i) = self.index.get(literals.words()) {
            self.counts[i] += 1.0;
            return;
        }
        self.index
            .insert(literals.words().to_vec(), self.literals.len());
        self.literals.push(literals.clone());
        self.observations.push(obs.to_vec());
        self.counts.push(1.0);
    }

    /// Distinct states.
    pub(super) fn len(&self) -> usize {
        self.literals.len()
    }
}

/// The fitting problems of one approximator: the policy, and a dueling agent's value.
pub struct Problems {
    /// The outputs that decide the greedy action.
    pub policy: Problem,
    /// A dueling agent's value machine.
    pub value: Option<Problem>,
}

/// Q of no vote and Q per vote of a machine.
fn base_and_unit(config: &TmConfig) -> (f64, f64) {
    (
        config.y_min,
        (config.y_max - config.y_min) / f64::from(config.threshold),
    )
}

/// The non-empty clauses of `bank` with a non-zero weight that fire on some state, one per distinct
/// set of states (clauses that fire alike are one candidate to the fit).
fn candidates(
    bank: &ClauseBank,
    machine: usize,
    head: Head,
    weighted: impl Fn(usize) -> bool,
    states: &States,
) -> Vec<Candidate> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for j in (0..bank.n_clauses()).filter(|&j| weighted(j) && bank.included_count(j) > 0) {
        let fires: Vec<u32> = states
            .literals
            .iter()
            .enumerate()
            .filter(|(_, l)| bank.fires_predicting(j, l.words()))
            .map(|(s, _)| s as u32)
            .collect();
        if !fires.is_empty() && seen.insert(fires.clone()) {
            out.push(Candidate {
                machine,
                clause: j,
                head,
                fires,
            });
        }
    }
    out
}

/// Rows labelled with the full agent's greedy action (of `q`) and fit to `targets`.
fn rows(states: &States, mut values: impl FnMut(&Literals) -> (Vec<f64>, usize)) -> Vec<Row> {
    states
        .literals
        .iter()
        .zip(&states.counts)
        .map(|(l, &count)| {
            let (targets, label) = values(l);
            Row {
                count,
                label,
                targets,
            }
        })
        .collect()
}

/// How much the greedy action's margin counts against the fit of the values.
const MARGIN_WEIGHT: f64 = 4.0;

/// The fitting problems of a Tsetlin-machine approximator on `states` (`None` for the MLP).
pub fn problems(full: &Approximator, states: &States) -> Option<Problems> {
    Some(match full {
        Approximator::PerAction { machines, .. } => {
            let k = machines.len();
            let mut candidates_all = Vec::new();
            for (a, m) in machines.iter().enumerate() {
                let weights = m.weights();
                candidates_all.extend(candidates(
                    m.bank(),
                    a,
                    Head::One(a),
                    |j| weights[j] > 0,
                    states,
                ));
            }
            let (base, unit) = machines.iter().map(|m| base_and_unit(m.config())).unzip();
            Problems {
                policy: Problem {
                    outputs: k,
                    rows: rows(states, |l| {
                        let q: Vec<f64> = machines.iter().map(|m| m.predict(l)).collect();
                        let label = greedy(&q);
                        (q, label)
                    }),
                    base,
                    unit,
                    candidates: candidates_all,
                    margin_weight: MARGIN_WEIGHT,
                    one_per_output: true,
                },
                value: None,
            }
        }
        Approximator::Shared { machine, .. } => Problems {
            policy: shared_problem(machine, states, |_| 0.0),
            value: None,
        },
        Approximator::Dueling {
            value, advantage, ..
        } => {
            let (base, unit) = base_and_unit(value.config());
            let weights = value.weights();
            Problems {
                policy: shared_problem(advantage, states, |l| value.predict(l)),
                value: Some(Problem {
                    outputs: 1,
                    rows: rows(states, |l| (vec![value.predict(l)], 0)),
                    base: vec![base],
                    unit: vec![unit],
                    candidates: candidates(
                        value.bank(),
                        0,
                        Head::One(0),
                        |j| weights[j] > 0,
                        states,
                    ),
                    margin_weight: 0.0,
                    one_per_output: true,
                }),
            }
        }
        Approximator::Mlp(_) => return None,
    })
}

/// The problem of a shared bank; `offset` is what every output's Q adds (a dueling agent's value),
/// which the greedy action is taken over.
fn shared_problem(
    machine: &MultiOutputRegressor,
    states: &States,
    offset: impl Fn(&Literals) -> f64,
) -> Problem {
    let k = machine.outputs();
    let (base, unit) = base_and_unit(machine.config());
    let mut out = vec![0.0; k];
    Problem {
        outputs: k,
        rows: rows(states, |l| {
            machine.predict_all(l, &mut out);
            let v = offset(l);
            let q: Vec<f64> = out.iter().map(|x| x + v).collect();
            (out.clone(), greedy(&q))
        }),
        base: vec![base; k],
        unit: vec![unit; k],
        candidates: candidates(
            machine.bank(),
            0,
            Head::All,
            |j| machine.clause_weights(j).iter().any(|&w| w != 0),
            states,
        ),
        margin_weight: MARGIN_WEIGHT,
        one_per_output: false,
    }
}

/// Largest resolution tried: a pruned machine's threshold is at most the full one's times this.
pub const MAX_RESOLUTION: u32 = 1 << 12;

/// A fit's chosen clauses of machine `machine` with their weights rounded at resolution `m`.
fn rounded(problem: &Problem, fit: &Fit, m: u32) -> Vec<(usize, usize, Vec<i64>)> {
    fit.chosen
        .iter()
        .zip(&fit.weights)
        .map(|(&ci, w)| {
            let c = &problem.candidates[ci];
            let w = w
                .iter()
                .map(|x| (x * f64::from(m)).round() as i64)
                .collect();
            (c.machine, c.clause, w)
        })
        .filter(|(_, _, w): &(usize, usize, Vec<i64>)| w.iter().any(|&x| x != 0))
        .collect()
}

/// The weight cap a machine of these weights needs: at least the full machine's.
fn cap_for(weights: impl Iterator<Item = i64>, full_cap: u32) -> u32 {
    weights
        .map(|w| w.unsigned_abs().min(1 << 30) as u32)
        .fold(full_cap, u32::max)
}

/// One per-action machine's clauses (weights ≥ 1); a machine left with none keeps the fit's first
/// clause for it, or its own first clause, at weight 1, so that it stays a machine.
fn per_action_clauses(
    problem: &Problem,
    fit: &Fit,
    kept: &[(usize, usize, Vec<i64>)],
    a: usize,
) -> Vec<(usize, u32)> {
    let mut clauses: Vec<(usize, u32)> = kept
        .iter()
        .filter(|(machine, _, _)| *machine == a)
        .map(|(_, j, w)| (*j, w[0].clamp(1, 1 << 30) as u32))
        .collect();
    if clauses.is_empty() {
        let first = fit
            .chosen
            .iter()
            .map(|&ci| &problem.candidates[ci])
            .find(|c| c.machine == a)
            .map_or(0, |c| c.clause);
        clauses.push((first, 1));
    }
    clauses
}

/// A threshold times `m`, if it stays within a machine's limit.
fn scaled(threshold: u32, m: u32) -> Result<u32, TmError> {
    threshold
        .checked_mul(m)
        .filter(|&t| t <= 1 << 30)
        .ok_or_else(|| TmError::InvalidConfig {
            field: "T",
            message: format!("threshold {threshold} × resolution {m} passes 2^30"),
        })
}

/// The pruned policy machines at resolution `m` (and a dueling value at `m_value`).
pub fn assemble(
    full: &Approximator,
    problems: &Problems,
    fits: (&Fit, Option<&Fit>),
    m: u32,
    m_value: u32,
) -> Result<Approximator, TmError> {
    let (policy_fit, value_fit) = fits;
    let kept = rounded(&problems.policy, policy_fit, m);
    Ok(match full {
        Approximator::PerAction { encoder, machines } => {
            let cap = machines.first().map_or(1, |m| m.config().weight_cap);
            let cap = cap_for(kept.iter().map(|(_, _, w)| w[0]), cap);
            let machines = machines
                .iter()
                .enumerate()
                .map(|(a, machine)| {
                    let clauses = per_action_clauses(&problems.policy, policy_fit, &kept, a);
                    machine.pruned(&clauses, scaled(machine.config().threshold, m)?, cap)
                })
                .collect::<Result<Vec<_>, _>>()?;
            Approximator::PerAction {
                encoder: encoder.clone(),
                machines,
            }
        }
        Approximator::Shared { encoder, machine } => Approximator::Shared {
            encoder: encoder.clone(),
            machine: Box::new(shared_pruned(machine, &kept, m)?),
        },
        Approximator::Dueling {
            encoder,
            value,
            advantage,
        } => {
            let value_problem = problems
                .value
                .as_ref()
                .expect("a dueling agent's value problem");
            let value_fit = value_fit.expect("a dueling agent's value fit");
            let value_kept = rounded(value_problem, value_fit, m_value);
            let cap = cap_for(
                value_kept.iter().map(|(_, _, w)| w[0]),
                value.config().weight_cap,
            );
            let clauses = per_action_clauses(value_problem, value_fit, &value_kept, 0);
            Approximator::Dueling {
                encoder: encoder.clone(),
                value: Box::new(value.pruned(
                    &clauses,
                    scaled(value.config().threshold, m_value)?,
                    cap,
                )?),
                advantage: Box::new(shared_pruned(advantage, &kept, m)?),
            }
        }
        Approximator::Mlp(_) => unreachable!("an MLP has no problems to fit"),
    })
}

/// A shared bank of the kept clauses (at least one: a fit that kept none keeps clause 0 at weight 0).
fn shared_pruned(
    machine: &MultiOutputRegressor,
    kept: &[(usize, usize, Vec<i64>)],
    m: u32,
) -> Result<MultiOutputRegressor, TmError> {
    let k = machine.outputs();
    let mut clauses: Vec<usize> = kept.iter().map(|(_, j, _)| *j).collect();
    let mut weights: Vec<i32> = kept
        .iter()
        .flat_map(|(_, _, w)| w.iter().map(|&x| x.clamp(-(1 << 30), 1 << 30) as i32))
        .collect();
    if clauses.is_empty() {
        clauses.push(0);
        weights.extend(std::iter::repeat_n(0, k));
    }
    let cap = cap_for(
        weights.iter().map(|&w| i64::from(w)),
        machine.config().weight_cap,
    );
    machine.pruned(
        &clauses,
        &weights,
        scaled(machine.config().threshold, m)?,
        cap,
    )
}

/// The smallest resolution at which a one-output fit's weights round within 5 % each (at most
/// [`MAX_RESOLUTION`]).
pub fn value_resolution(fit: &Fit) -> u32 {
    let smallest = fit
        .weights
        .iter()
        .flatten()
        .map(|w| w.abs())
        .filter(|&w| w > 0.0)
        .fold(f64::INFINITY, f64::min);
    let mut m = 1;
    while m < MAX_RESOLUTION && smallest * f64::from(m) < 10.0 {
        m *= 2;
    }
    m
}

/// Clauses in all of an approximator's machines (non-empty or not).
pub fn clause_count(approximator: &Approximator) -> usize {
    match approximator {
        Approximator::PerAction { machines, .. } => {
            machines.iter().map(|m| m.bank().n_clauses()).sum()
        }
        Approximator::Shared { machine, .. } => machine.bank().n_clauses(),
        Approximator::Dueling {
            value, advantage, ..
        } => value.bank().n_clauses() + advantage.bank().n_clauses(),
        Approximator::Mlp(_) => 0,
    }
}
