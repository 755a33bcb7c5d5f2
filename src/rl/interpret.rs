//! Readable explanations of a Tsetlin-machine agent: clauses as rules written with the encoder's bit
//! meanings, the clauses behind one decision with their vote shares, and which features matter.
//!
//! A rule joins its literals with ` AND `; a negated literal is written as its complement where the
//! encoder has one (`pole_angle < 0.03` rather than `NOT pole_angle ≥ 0.03`).

use serde::Serialize;

use super::approximator::{Approximator, greedy};
use crate::encode::{EncodeError, Encoder, fmt};
use crate::env::EnvSpec;
use crate::tm::{ClauseBank, LiteralRef, Literals};

/// One clause written out.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rule {
    /// Clause index in its bank.
    pub clause: usize,
    /// The rule text.
    pub rule: String,
    /// Its literals: input bit and polarity.
    pub literals: Vec<LiteralRef>,
    /// Its weight for the action (signed in a shared machine).
    pub weight: i64,
}

/// A fired clause's part in one decision.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FiredRule {
    /// The clause.
    #[serde(flatten)]
    pub rule: Rule,
    /// weight / Σ |weight| over the clauses that fired for this action.
    pub share: f64,
}

/// Why one action got its Q-value.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionExplanation {
    /// Action index.
    pub action: usize,
    /// Action name.
    pub action_name: &'static str,
    /// Q-value.
    pub q_value: f64,
    /// The fewest fired clauses, largest |weight| first, that carry at least [`TOP_SHARE`] of the
    /// action's vote (at most the asked-for number).
    pub fired: Vec<FiredRule>,
    /// The other fired clauses.
    pub rest: RestOfVote,
    /// The fired clauses' votes lower Q instead of raising it (an optimistic machine, counting down
    /// from the top of its Q range): they are the case against the action.
    pub votes_lower_q: bool,
}

/// The fired clauses an explanation leaves out: how many, and their share of the vote.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RestOfVote {
    /// Clauses.
    pub clauses: usize,
    /// Σ |share| of those clauses.
    pub share: f64,
}

/// The share of an action's vote the listed clauses of an explanation carry at least.
pub const TOP_SHARE: f64 = 0.8;

/// Clauses an explanation lists per action unless asked for another number.
pub const DEFAULT_TOP: usize = 5;

/// The fewest of `fired` (largest |share| first) that carry [`TOP_SHARE`] of the vote, at most `top`,
/// and what is left.
fn top_of(fired: Vec<FiredRule>, top: usize) -> (Vec<FiredRule>, RestOfVote) {
    let mut kept = Vec::new();
    let mut carried = 0.0;
    let mut rest = RestOfVote {
        clauses: 0,
        share: 0.0,
    };
    for f in fired {
        if carried < TOP_SHARE && kept.len() < top {
            carried += f.share.abs();
            kept.push(f);
        } else {
            rest.clauses += 1;
            rest.share += f.share.abs();
        }
    }
    (kept, rest)
}

/// An agent's decision for one observation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    /// The greedy action.
    pub action: usize,
    /// Its name.
    pub action_name: &'static str,
    /// Q-value of every action.
    pub q_values: Vec<f64>,
    /// Per action, the clauses behind its Q-value (Tsetlin machines only, when asked for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explanation: Option<Vec<ActionExplanation>>,
    /// Why this action and not the runner-up: the clauses that carry the margin (Tsetlin machines
    /// with two actions or more, when asked for).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<MarginExplanation>,
}

/// The greedy action's lead over the runner-up and the fired clauses that carry it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarginExplanation {
    /// The action with the next-highest Q.
    pub runner_up: usize,
    /// Its name.
    pub runner_up_name: &'static str,
    /// Q(action) − Q(runner-up).
    pub margin: f64,
    /// The fewest fired clauses, largest part first, that carry [`TOP_SHARE`] of the margin (at most
    /// the asked-for number).
    pub clauses: Vec<MarginClause>,
    /// The share of the margin the listed clauses carry (1 would be all of it).
    pub shown_share: f64,
    /// Fired clauses with a part in the margin that are not listed.
    pub other_clauses: usize,
    /// The part of the margin no clause carries (the machines' Q at no vote told apart).
    pub base: f64,
}

/// A fired clause's part in a margin.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarginClause {
    /// The action whose machine holds the clause (per-action machines; absent for a shared bank).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub machine: Option<usize>,
    /// Clause index in its bank.
    pub clause: usize,
    /// The rule text.
    pub rule: String,
    /// Its part of the margin, in Q units (negative: it argues for the runner-up).
    pub part: f64,
    /// part / margin.
    pub share: f64,
}

/// The margin of a decision written out with the encoder's rules, at most `top` clauses listed.
fn margin_explanation(
    approximator: &Approximator,
    spec: &EnvSpec,
    encoder: &Encoder,
    obs: &[f32],
    top: usize,
) -> Result<Option<MarginExplanation>, EncodeError> {
    let Some(m) = super::margin::margin(approximator, obs)? else {
        return Ok(None);
    };
    let carrying = m.carrying(TOP_SHARE);
    let listed = &carrying[..carrying.len().min(top)];
    let bank = |machine: Option<usize>| -> Option<&ClauseBank> {
        match (approximator, machine) {
            (Approximator::PerAction { machines, .. }, Some(a)) => Some(machines[a].bank()),
            (Approximator::Shared { machine, .. }, None) => Some(machine.bank()),
            (Approximator::Dueling { advantage, .. }, None) => Some(advantage.bank()),
            _ => None,
        }
    };
    let share = |part: f64| if m.margin > 0.0 { part / m.margin } else { 0.0 };
    let clauses: Vec<MarginClause> = listed
        .iter()
        .map(|p| MarginClause {
            machine: p.machine,
            clause: p.clause,
            rule: bank(p.machine).map_or_else(String::new, |b| {
                rule_text(encoder, &crate::tm::explain::clause_literals(b, p.clause))
            }),
            part: p.value,
            share: share(p.value),
        })
        .collect();
    Ok(Some(MarginExplanation {
        runner_up: m.runner_up,
        runner_up_name: spec.actions[m.runner_up],
        margin: m.margin,
        shown_share: share(listed.iter().map(|p| p.value).sum()),
        other_clauses: m.parts.len() - listed.len(),
        base: m.base,
        clauses,
    }))
}

/// Writes literal `l` of a bank over the encoder's bits as text.
pub fn literal_text(encoder: &Encoder, literal: LiteralRef) -> String {
    let meaning = &encoder.meanings()[literal.feature];
    if literal.negated {
        meaning.when_clear.clone()
    } else {
        meaning.when_set.clone()
    }
}

/// A rule's text from its literals. Thermometer literals of one feature merge into the tightest
/// interval they imply (`x ≥ 0.1 AND x ≥ 0.3 AND x < 0.8` reads `0.3 ≤ x < 0.8`); a clause whose bounds
/// contradict each other can never fire and says so.
pub fn rule_text(encoder: &Encoder, literals: &[LiteralRef]) -> String {
    let meanings = encoder.meanings();
    let mut bounds: Vec<(usize, f64, f64)> = Vec::new();
    let mut parts: Vec<(usize, String)> = Vec::new();
    for &l in literals {
        let meaning = &meanings[l.feature];
        match meaning.at_least {
            Some(t) => {
                let entry = match bounds.iter_mut().find(|b| b.0 == meaning.feature) {
                    Some(entry) => entry,
                    None => {
                        bounds.push((meaning.feature, f64::NEG_INFINITY, f64::INFINITY));
                        bounds.last_mut().expect("just pushed")
                    }
                };
                if l.negated {
                    entry.2 = entry.2.min(t);
                } else {
                    entry.1 = entry.1.max(t);
                }
            }
            None => parts.push((meaning.feature, literal_text(encoder, l))),
        }
    }
    for (feature, lo, hi) in bounds {
        let name = &encoder.feature_names()[feature];
        let text = match (lo.is_finite(), hi.is_finite()) {
            (true, true) if lo >= hi => {
                format!("{name} ≥ {} AND {name} < {} (never true)", fmt(lo), fmt(hi))
            }
            (true, true) => format!("{} ≤ {name} < {}", fmt(lo), fmt(hi)),
            (true, false) => format!("{name} ≥ {}", fmt(lo)),
            _ => format!("{name} < {}", fmt(hi)),
        };
        parts.push((feature, text));
    }
    parts.sort_by_key(|(feature, _)| *feature);
    parts
        .into_iter()
        .map(|(_, t)| t)
        .collect::<Vec<_>>()
        .join(" AND ")
}

/// The greedy decision for `obs`, with (when `explain` gives a number of clauses) the clauses behind
/// each action's value: the fewest that carry 80 % of its vote, at most that many, and the rest summed.
pub fn decide(
    approximator: &Approximator,
    spec: &'static EnvSpec,
    obs: &[f32],
    explain: Option<usize>,
) -> Result<Decision, EncodeError> {
    let q_values = approximator.q_values(obs)?;
    let action = greedy(&q_values);
    let votes_lower_q = approximator.votes_lower_q();
    let explanation = match (explain, approximator.encoder()) {
        (Some(top), Some(encoder)) => approximator.explain(obs)?.map(|per_action| {
            per_action
                .into_iter()
                .enumerate()
                .map(|(a, e)| {
                    let fired = e
                        .fired
                        .into_iter()
                        .map(|c| FiredRule {
                            share: c.share,
                            rule: Rule {
                                clause: c.clause,
                                rule: rule_text(encoder, &c.literals),
                                literals: c.literals,
                                weight: c.weight,
                            },
                        })
                        .collect();
                    let (fired, rest) = top_of(fired, top);
                    ActionExplanation {
                        action: a,
                        action_name: spec.actions[a],
                        q_value: e.value,
                        fired,
                        rest,
                        votes_lower_q,
                    }
                })
                .collect()
        }),
        _ => None,
    };
    let margin = match (explain, approximator.encoder()) {
        (Some(top), Some(encoder)) => margin_explanation(approximator, spec, encoder, obs, top)?,
        _ => None,
    };
    Ok(Decision {
        action,
        action_name: spec.actions[action],
        q_values,
        explanation,
        margin,
    })
}

/// How clause summaries are ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClauseOrder {
    /// Largest |weight| first.
    #[default]
    Weight,
    /// Most often fired on recent observations first.
    Fired,
}

/// A clause with how often it fired on recent observations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClauseSummary {
    /// The clause.
    #[serde(flatten)]
    pub rule: Rule,
    /// Recent observations it fired on.
    pub fired: u32,
}

/// The top clauses of one action.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionClauses {
    /// Action index.
    pub action: usize,
    /// Action name.
    pub action_name: &'static str,
    /// Non-empty clauses with a non-zero weight.
    pub total_clauses: usize,
    /// The top clauses.
    pub clauses: Vec<ClauseSummary>,
}

/// How much each observation feature is used by the clauses (Σ |weight| over included literals).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeatureImportance {
    /// Feature name.
    pub feature: String,
    /// Importance summed over the feature's bits, both polarities, all actions.
    pub importance: f64,
    /// Per bit of the feature: (when-set text, importance of x, importance of ¬x).
    pub bits: Vec<BitImportance>,
}

/// Importance of one input bit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BitImportance {
    /// What the bit means when set.
    pub meaning: String,
    /// Importance of the positive literal.
    pub positive: f64,
    /// Importance of the negated literal.
    pub negative: f64,
}

/// Clause summaries of a Tsetlin-machine agent.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ClauseReport {
    /// Per action (or only the asked-for one).
    pub actions: Vec<ActionClauses>,
    /// Per observation feature.
    pub literal_importance: Vec<FeatureImportance>,
}

/// A clause bank with the weight of each of its clauses for one action.
type ActionBank<'a> = (&'a ClauseBank, Box<dyn Fn(usize) -> i64 + 'a>);

/// The banks and weight functions of an approximator, one per action.
fn banks(approximator: &Approximator) -> Vec<ActionBank<'_>> {
    match approximator {
        Approximator::PerAction { machines, .. } => machines
            .iter()
            .map(|m| {
                let weights = m.weights();
                (
                    m.bank(),
                    Box::new(move |j: usize| i64::from(weights[j])) as Box<dyn Fn(usize) -> i64>,
                )
            })
            .collect(),
        Approximator::Shared { machine, .. }
        | Approximator::Dueling {
            advantage: machine, ..
        } => (0..machine.outputs())
            .map(|a| {
                (
                    machine.bank(),
                    Box::new(move |j: usize| i64::from(machine.clause_weights(j)[a]))
                        as Box<dyn Fn(usize) -> i64>,
                )
            })
            .collect(),
        Approximator::Mlp(_) => Vec::new(),
    }
}

/// How a Tsetlin machine's clauses look: what people watch to see one learn or go wrong (clauses that
/// grow empty or never fire).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClauseStats {
    /// Mean number of literals a clause includes.
    pub literals_per_clause: f64,
    /// Share of (clause, observation) pairs in which the clause fires (as when predicting).
    pub firing_share: f64,
}

/// [`ClauseStats`] of every clause bank of a Tsetlin-machine approximator over `observations`; `None`
/// for an MLP or without observations.
pub fn clause_stats<'a>(
    approximator: &Approximator,
    observations: impl Iterator<Item = &'a [f32]>,
) -> Option<ClauseStats> {
    let encoder = approximator.encoder()?;
    let literals: Vec<Literals> = observations
        .filter_map(|o| encoder.literals(o).ok())
        .collect();
    if literals.is_empty() {
        return None;
    }
    let banks: Vec<&ClauseBank> = match approximator {
        Approximator::PerAction { machines, .. } => machines.iter().map(|m| m.bank()).collect(),
        Approximator::Shared { machine, .. } => vec![machine.bank()],
        Approximator::Dueling {
            value, advantage, ..
        } => vec![value.bank(), advantage.bank()],
        Approximator::Mlp(_) => return None,
    };
    let (mut clauses, mut included, mut fired) = (0usize, 0u64, 0usize);
    for bank in banks {
        for j in 0..bank.n_clauses() {
            clauses += 1;
            included += u64::from(bank.included_count(j));
            fired += literals
                .iter()
                .filter(|x| bank.fires_predicting(j, x.words()))
                .count();
        }
    }
    let clauses = clauses.max(1) as f64;
    Some(ClauseStats {
        literals_per_clause: included as f64 / clauses,
        firing_share: fired as f64 / (clauses * literals.len() as f64),
    })
}

/// Summarises the clauses of every action (or just `action`), the top `limit` per action in `order`,
/// with firing counts over `recent` observations. `None` for an MLP.
pub fn clause_report(
    approximator: &Approximator,
    spec: &'static EnvSpec,
    action: Option<usize>,
    limit: usize,
    order: ClauseOrder,
    recent: &[Vec<f32>],
) -> Option<ClauseReport> {
    let encoder = approximator.encoder()?;
    let recent_lits: Vec<Literals> = recent
        .iter()
        .filter_map(|o| encoder.literals(o).ok())
        .collect();
    let per_action = banks(approximator);
    let mut importance = vec![0.0; 2 * encoder.n_bits()];
    let mut actions = Vec::new();
    for (a, (bank, weight)) in per_action.iter().enumerate() {
        for (l, v) in crate::tm::explain::literal_importance(bank, weight)
            .into_iter()
            .enumerate()
        {
            importance[l] += v;
        }
        if action.is_some_and(|wanted| wanted != a) {
            continue;
        }
        let mut clauses: Vec<ClauseSummary> = (0..bank.n_clauses())
            .filter(|&j| weight(j) != 0 && bank.included_count(j) > 0)
            .map(|j| {
                let literals = crate::tm::explain::clause_literals(bank, j);
                ClauseSummary {
                    fired: recent_lits
                        .iter()
                        .filter(|x| bank.fires_predicting(j, x.words()))
                        .count() as u32,
                    rule: Rule {
                        clause: j,
                        rule: rule_text(encoder, &literals),
                        literals,
                        weight: weight(j),
                    },
                }
            })
            .collect();
        let total_clauses = clauses.len();
        match order {
            ClauseOrder::Weight => {
                clauses.sort_by_key(|c| (std::cmp::Reverse(c.rule.weight.abs()), c.rule.clause))
            }
            ClauseOrder::Fired => {
                clauses.sort_by_key(|c| (std::cmp::Reverse(c.fired), c.rule.clause))
            }
        }
        clauses.truncate(limit);
        actions.push(ActionClauses {
            action: a,
            action_name: spec.actions[a],
            total_clauses,
            clauses,
        });
    }
    let n_bits = encoder.n_bits();
    let literal_importance = encoder
        .feature_names()
        .iter()
        .enumerate()
        .map(|(f, name)| {
            let bits: Vec<BitImportance> = encoder
                .meanings()
                .iter()
                .enumerate()
                .filter(|(_, m)| m.feature == f)
                .map(|(i, m)| BitImportance {
                    meaning: m.when_set.clone(),
                    positive: importance[i],
                    negative: importance[n_bits + i],
                })
                .collect();
            FeatureImportance {
                feature: name.clone(),
                importance: bits.iter().map(|b| b.positive + b.negative).sum(),
                bits,
            }
        })
        .collect();
    Some(ClauseReport {
        actions,
        literal_importance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::presets;

    fn explained(preset: &str) -> Vec<bool> {
        let config = presets::resolve(Some(preset), None).unwrap();
        let approximator = Approximator::build(&config, &[]).unwrap();
        let obs = vec![0.01; config.spec().obs_dim()];
        decide(&approximator, config.spec(), &obs, Some(5))
            .unwrap()
            .explanation
            .unwrap()
            .iter()
            .map(|e| e.votes_lower_q)
            .collect()
    }

    #[test]
    fn explanations_say_when_fired_clauses_lower_q() {
        assert_eq!(explained("mountaincar-tm"), vec![true; 3]);
        assert_eq!(explained("cartpole-tm"), vec![false; 2]);
    }
}
