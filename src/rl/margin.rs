//! A Tsetlin-machine decision's margin over the runner-up action, split exactly into the parts of the
//! clauses that fired: what a short explanation can honestly say it shows.
//!
//! Output a's Q is `y_min + unit · clip(Σⱼ wⱼ·Cⱼ, 0, T)`. A fired clause's part of it is
//! `unit · wⱼ · clip(S)/S` (S the unclipped sum; a clipped machine's parts shrink in proportion, and a
//! sum at or below 0 gives every clause no part), so the parts add up to Q − y_min. The margin
//! Q(chosen) − Q(runner-up) is then the machines' `y_min` difference plus, per clause, its part for the
//! chosen action minus its part for the runner-up (a clause of a shared bank has both; a per-action
//! clause one). A dueling agent's value adds the same V(s) to both and drops out.

use super::approximator::{Approximator, greedy};
use crate::encode::EncodeError;
use crate::tm::{ClauseBank, Literals, TmConfig};

/// One fired clause's part of a margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Part {
    /// The action whose machine holds the clause (per-action machines), or `None` for a shared bank.
    pub machine: Option<usize>,
    /// The clause's index in its bank.
    pub clause: usize,
    /// Its part of the margin, in Q units.
    pub value: f64,
}

/// The greedy action's margin over the runner-up and its parts.
#[derive(Debug, Clone, PartialEq)]
pub struct Margin {
    /// The greedy action.
    pub action: usize,
    /// The action with the next-highest Q.
    pub runner_up: usize,
    /// Q(action) − Q(runner-up) ≥ 0.
    pub margin: f64,
    /// What no clause carries: the two machines' Q at no vote, told apart.
    pub base: f64,
    /// Every fired clause's part, largest first.
    pub parts: Vec<Part>,
}

impl Margin {
    /// The fewest parts, largest first, that carry `share` of the margin (none for a tie or a margin
    /// the base alone carries; all positive parts when even they fall short).
    pub fn carrying(&self, share: f64) -> &[Part] {
        let goal = share * self.margin;
        if self.margin <= 0.0 || goal <= 0.0 {
            return &[];
        }
        let mut sum = 0.0;
        for (i, p) in self.parts.iter().enumerate() {
            if p.value <= 0.0 {
                return &self.parts[..i];
            }
            sum += p.value;
            if sum >= goal - 1e-9 * self.margin.abs() {
                return &self.parts[..=i];
            }
        }
        &self.parts
    }
}

/// Each fired clause's part of one output's Q: `(clause, part)`.
fn output_parts(
    bank: &ClauseBank,
    literals: &Literals,
    config: &TmConfig,
    weight: impl Fn(usize) -> i64,
) -> Vec<(usize, f64)> {
    let fired: Vec<(usize, i64)> = (0..bank.n_clauses())
        .filter(|&j| bank.fires_predicting(j, literals.words()))
        .map(|j| (j, weight(j)))
        .filter(|&(_, w)| w != 0)
        .collect();
    let sum: i64 = fired.iter().map(|&(_, w)| w).sum();
    let clipped = sum.clamp(0, i64::from(config.threshold));
    if sum <= 0 {
        return Vec::new();
    }
    let unit = (config.y_max - config.y_min) / f64::from(config.threshold);
    let scale = clipped as f64 / sum as f64;
    fired
        .into_iter()
        .map(|(j, w)| (j, unit * w as f64 * scale))
        .collect()
}

/// The margin of the greedy action for `obs` (`None` for the MLP, or for one action alone).
pub fn margin(approximator: &Approximator, obs: &[f32]) -> Result<Option<Margin>, EncodeError> {
    let q = approximator.q_values(obs)?;
    let Some(encoder) = approximator.encoder() else {
        return Ok(None);
    };
    if q.len() < 2 {
        return Ok(None);
    }
    let action = greedy(&q);
    let runner_up = (0..q.len())
        .filter(|&a| a != action)
        .max_by(|&a, &b| q[a].total_cmp(&q[b]).then(b.cmp(&a)))
        .expect("two actions");
    let literals = encoder.literals(obs)?;
    let (base, mut parts) = match approximator {
        Approximator::PerAction { machines, .. } => {
            let side = |a: usize, sign: f64| {
                let m = &machines[a];
                output_parts(m.bank(), &literals, m.config(), |j| {
                    i64::from(m.weights()[j])
                })
                .into_iter()
                .map(move |(clause, v)| Part {
                    machine: Some(a),
                    clause,
                    value: sign * v,
                })
            };
            let parts: Vec<Part> = side(action, 1.0).chain(side(runner_up, -1.0)).collect();
            let base = machines[action].config().y_min - machines[runner_up].config().y_min;
            (base, parts)
        }
        Approximator::Shared { machine, .. }
        | Approximator::Dueling {
            advantage: machine, ..
        } => {
            let side = |a: usize| {
                output_parts(machine.bank(), &literals, machine.config(), |j| {
                    i64::from(machine.clause_weights(j)[a])
                })
            };
            let mut by_clause: Vec<(usize, f64)> = side(action);
            for (j, v) in side(runner_up) {
                match by_clause.iter_mut().find(|(c, _)| *c == j) {
                    Some(entry) => entry.1 -= v,
                    None => by_clause.push((j, -v)),
                }
            }
            let parts = by_clause
                .into_iter()
                .map(|(clause, value)| Part {
                    machine: None,
                    clause,
                    value,
                })
                .collect();
            (0.0, parts)
        }
        Approximator::Mlp(_) => return Ok(None),
    };
    parts.retain(|p| p.value != 0.0);
    parts.sort_by(|a, b| b.value.total_cmp(&a.value).then(a.clause.cmp(&b.clause)));
    Ok(Some(Margin {
        action,
        runner_up,
        margin: q[action] - q[runner_up],
        base,
        parts,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::{Trainer, presets};

    #[test]
    fn the_parts_and_the_base_add_up_to_the_margin_for_every_kind_of_machine() {
        use crate::rl::config::ApproximatorConfig;
        let config_of = |preset: &str| presets::get(preset).unwrap().config;
        // auto-tm's settings as one shared bank.
        let mut shared = config_of("auto-tm");
        if let ApproximatorConfig::IwRtm {
            encoder,
            tm,
            q_range,
        } = shared.approximator
        {
            shared.approximator = ApproximatorConfig::MultiOutput {
                encoder,
                tm,
                q_range,
            };
        }
        assert!(matches!(
            shared.approximator,
            ApproximatorConfig::MultiOutput { .. }
        ));
        // A dueling pair, per-action machines (mountaincar-tm counts down; auto-tm), and a shared bank.
        for (preset, mut config) in [
            ("cartpole-tm", config_of("cartpole-tm")),
            ("mountaincar-tm", config_of("mountaincar-tm")),
            ("auto-tm", config_of("auto-tm")),
            ("auto-tm as multi_output", shared),
        ] {
            config.approximator.tm_params_mut().unwrap().clauses = 40;
            config.training.learning_starts = 100;
            let mut trainer = Trainer::new(config).unwrap();
            while trainer.steps() < 1500 {
                trainer.step().unwrap();
            }
            let online = trainer.online();
            let mut fired = 0;
            let mut greedy = crate::rl::eval::Greedy::new(online);
            let mut actor = crate::rl::eval::ByObservation(|obs: &[f32]| {
                let m = margin(online, obs).unwrap().unwrap();
                let total: f64 = m.base + m.parts.iter().map(|p| p.value).sum::<f64>();
                assert!(
                    (total - m.margin).abs() < 1e-6,
                    "{preset}: {total} vs {}",
                    m.margin
                );
                let shown: f64 = m.carrying(0.8).iter().map(|p| p.value).sum();
                let positive: f64 = m.parts.iter().map(|p| p.value.max(0.0)).sum();
                assert!(shown >= (0.8 * m.margin).min(positive) - 1e-6, "{preset}");
                fired += m.parts.len();
                greedy.action(obs)
            });
            crate::rl::eval::run_episodes(trainer.source(), 2, 7, &mut actor, &|| false).unwrap();
            assert!(fired > 0, "{preset}: no clause fired on any observation");
        }
    }
}
