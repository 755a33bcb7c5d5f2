//! Q-function approximators behind one interface: one RTM per action (plain or integer-weighted), a
//! multi-output machine shared by all actions, or an MLP.
//!
//! Tsetlin machines are trained sample by sample toward the target y: a sample's importance weight
//! (prioritized replay) scales the probability that each clause receives feedback, which is how a
//! gradient-free learner can make rare, surprising transitions count for less when they are
//! over-sampled. The MLP takes the batch at once and multiplies its loss by the weight.

use serde::{Deserialize, Serialize};

use super::config::{ApproximatorConfig, ConfigError, InputScaling, TmParams, ValidConfig};
use super::mlp::Mlp;
use crate::encode::{EncodeError, Encoder, default_ranges};
use crate::env::EnvSpec;
use crate::tm::{Explanation, Literals, MultiOutputRegressor, Regressor};

/// A Q-function: Q-values for an observation, trainable toward targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Approximator {
    /// One regressor per action.
    PerAction {
        /// Observation binarizer.
        encoder: Encoder,
        /// Machine `a` estimates Q(·, a).
        machines: Vec<Regressor>,
    },
    /// One bank, one output per action.
    Shared {
        /// Observation binarizer.
        encoder: Encoder,
        /// Output `a` estimates Q(·, a).
        machine: Box<MultiOutputRegressor>,
    },
    /// Q(s, a) = V(s) + A(s, a): a value machine and a bank of bounded advantages.
    Dueling {
        /// Observation binarizer.
        encoder: Encoder,
        /// V(s).
        value: Box<Regressor>,
        /// Output `a` estimates A(s, a).
        advantage: Box<MultiOutputRegressor>,
    },
    /// The DQN baseline.
    Mlp(Box<Mlp>),
}

/// Why a deserialized approximator does not fit its environment or itself.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntegrityError {
    /// It has a different number of actions than the environment.
    #[error("approximator has {got} actions, {env} has {expected}")]
    Actions {
        /// The environment.
        env: &'static str,
        /// Actions the environment has.
        expected: usize,
        /// Actions the approximator has.
        got: usize,
    },
    /// A machine is inconsistent.
    #[error("machine: {0}")]
    Machine(#[from] crate::tm::TmError),
    /// The encoder is inconsistent.
    #[error("encoder: {0}")]
    Encoder(#[from] EncodeError),
    /// The encoder and a machine disagree on the number of input bits.
    #[error("encoder and machine disagree on the number of bits")]
    Bits,
    /// The MLP is inconsistent.
    #[error("network: {0}")]
    Network(&'static str),
}

/// One training sample: observation, action, target value and importance weight.
pub type TrainSample<'a> = (&'a [f32], usize, f64, f64);

impl Approximator {
    /// Builds the approximator an agent configuration describes. `warmup` is a rollout's observations,
    /// used by encoders that fit thresholds.
    pub fn build(config: &ValidConfig, warmup: &[Vec<f32>]) -> Result<Self, ConfigError> {
        let spec = config.spec();
        let n_actions = spec.n_actions();
        let err = |field: &str, e: &dyn std::fmt::Display| ConfigError {
            field: field.to_string(),
            message: e.to_string(),
        };
        if let ApproximatorConfig::Mlp {
            hidden,
            learning_rate,
            max_grad_norm,
            input_scaling,
        } = &config.approximator
        {
            let scale = match input_scaling {
                InputScaling::None => vec![1.0; spec.obs_dim()],
                InputScaling::Ranges => default_ranges(spec)
                    .map_err(|e| err("approximator.input_scaling", &e))?
                    .iter()
                    .map(|[_, hi]| hi.abs() as f32)
                    .collect(),
            };
            return Ok(Approximator::Mlp(Box::new(Mlp::new(
                spec.obs_dim(),
                hidden,
                n_actions,
                scale,
                *learning_rate,
                *max_grad_norm,
                config.seed,
            ))));
        }
        let (encoder_config, tm, _) = config.approximator.tm_parts().expect("a Tsetlin machine");
        let encoder = Encoder::build(encoder_config, spec, warmup)
            .map_err(|e| err("approximator.encoder", &e))?;
        let q_range = config.q_range();
        let bits = encoder.n_bits();
        let tm_err = |e: crate::tm::TmError| err("approximator.tm", &e);
        Ok(match &config.approximator {
            ApproximatorConfig::Dueling {
                value,
                advantage_range: r,
                ..
            } => Approximator::Dueling {
                value: Box::new(
                    Regressor::new(value.machine(q_range, true, config.seed), bits)
                        .map_err(|e| err("approximator.value", &e))?,
                ),
                advantage: Box::new(
                    MultiOutputRegressor::new(
                        tm.machine([-r, *r], true, config.seed.wrapping_add(0xad)),
                        bits,
                        n_actions,
                    )
                    .map_err(tm_err)?,
                ),
                encoder,
            },
            ApproximatorConfig::MultiOutput { .. } => Approximator::Shared {
                machine: Box::new(
                    MultiOutputRegressor::new(
                        tm.machine(q_range, true, config.seed),
                        bits,
                        n_actions,
                    )
                    .map_err(tm_err)?,
                ),
                encoder,
            },
            other => {
                let weighted = matches!(other, ApproximatorConfig::IwRtm { .. });
                let machines = (0..n_actions)
                    .map(|a| {
                        let seed = config.seed.wrapping_mul(1000).wrapping_add(a as u64);
                        Regressor::new(tm.machine(q_range, weighted, seed), bits)
                    })
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(tm_err)?;
                Approximator::PerAction { encoder, machines }
            }
        })
    }

    /// Checks that a deserialized approximator fits an environment and is internally consistent.
    pub fn check_integrity(&self, spec: &EnvSpec) -> Result<(), IntegrityError> {
        if self.n_actions() != spec.n_actions() {
            return Err(IntegrityError::Actions {
                env: spec.name,
                expected: spec.n_actions(),
                got: self.n_actions(),
            });
        }
        let fits = |encoder: &Encoder, n_features: usize| -> Result<(), IntegrityError> {
            encoder.check_integrity(spec)?;
            if encoder.n_bits() != n_features {
                return Err(IntegrityError::Bits);
            }
            Ok(())
        };
        match self {
            Approximator::PerAction { encoder, machines } => machines.iter().try_for_each(|m| {
                m.check_integrity()?;
                fits(encoder, m.bank().n_features())
            }),
            Approximator::Shared { encoder, machine } => {
                machine.check_integrity()?;
                fits(encoder, machine.bank().n_features())
            }
            Approximator::Dueling {
                encoder,
                value,
                advantage,
            } => {
                value.check_integrity()?;
                advantage.check_integrity()?;
                fits(encoder, value.bank().n_features())?;
                fits(encoder, advantage.bank().n_features())
            }
            Approximator::Mlp(net) => net
                .check_integrity(spec.obs_dim(), spec.n_actions())
                .map_err(IntegrityError::Network),
        }
    }

    /// One approximator whose machines vote with the clauses of all of `members` (snapshots of one
    /// Tsetlin-machine approximator): each action's value is that of the members' mean vote sum (see
    /// [`Regressor::pooled`]). `None` for the MLP, for no members, or for members of other shapes.
    pub fn pooled(members: &[&Approximator]) -> Option<Approximator> {
        let first = members.first()?;
        if members.iter().any(|m| m.encoder() != first.encoder()) {
            return None;
        }
        let encoder = first.encoder()?.clone();
        Some(match first {
            Approximator::PerAction { machines, .. } => Approximator::PerAction {
                encoder,
                machines: (0..machines.len())
                    .map(|a| {
                        pool_regressors(members, |m| match m {
                            Approximator::PerAction { machines, .. } => machines.get(a),
                            _ => None,
                        })
                    })
                    .collect::<Option<_>>()?,
            },
            Approximator::Shared { .. } => Approximator::Shared {
                encoder,
                machine: Box::new(pool_multi(members, |m| match m {
                    Approximator::Shared { machine, .. } => Some(machine),
                    _ => None,
                })?),
            },
            Approximator::Dueling { .. } => Approximator::Dueling {
                encoder,
                value: Box::new(pool_regressors(members, |m| match m {
                    Approximator::Dueling { value, .. } => Some(value),
                    _ => None,
                })?),
                advantage: Box::new(pool_multi(members, |m| match m {
                    Approximator::Dueling { advantage, .. } => Some(advantage),
                    _ => None,
                })?),
            },
            Approximator::Mlp(_) => return None,
        })
    }

    /// Whether every Tsetlin machine has the hyperparameters `config` gives it (always true for the
    /// MLP).
    pub fn machines_match(&self, config: &ApproximatorConfig) -> bool {
        let Some((_, params, _)) = config.tm_parts() else {
            return true;
        };
        let same_but_clauses = |c: &crate::tm::TmConfig, params: &TmParams| {
            c.threshold == params.threshold
                && c.s == params.s
                && c.states == params.states
                && c.boost_true_positive == params.boost_true_positive
                && c.max_included_literals == params.max_included_literals
                && c.feedback == params.feedback
                && c.feedback_cap == params.feedback_cap
                && c.weight_cap == params.weight_cap
                && c.predicted_error == params.predicted_error
                && c.counts_down() == params.optimistic
        };
        let same_as = |c: &crate::tm::TmConfig, params: &TmParams| {
            same_but_clauses(c, params) && c.clauses == params.clauses
        };
        let same = |c: &crate::tm::TmConfig| same_as(c, params);
        match self {
            // A pruned agent's per-action machines may differ in size: the configuration gives the
            // largest.
            Approximator::PerAction { machines, .. } => {
                machines
                    .iter()
                    .all(|m| same_but_clauses(m.config(), params))
                    && machines.iter().map(|m| m.config().clauses).max() == Some(params.clauses)
            }
            Approximator::Shared { machine, .. } => same(machine.config()),
            Approximator::Dueling {
                value, advantage, ..
            } => {
                same(advantage.config())
                    && config.dueling_parts().is_some_and(|(v, range)| {
                        same_as(value.config(), v)
                            && advantage.config().y_max.max(advantage.config().y_min) == range
                    })
            }
            Approximator::Mlp(_) => true,
        }
    }

    /// The configuration kind this approximator implements (`rtm`, `iw_rtm`, `multi_output`, `mlp`).
    pub fn kind(&self) -> &'static str {
        match self {
            Approximator::PerAction { machines, .. } => {
                if machines.first().is_some_and(|m| m.config().weighted) {
                    "iw_rtm"
                } else {
                    "rtm"
                }
            }
            Approximator::Shared { .. } => "multi_output",
            Approximator::Dueling { .. } => "dueling",
            Approximator::Mlp(_) => "mlp",
        }
    }

    /// How much work one prediction is: clauses × outputs for Tsetlin machines, weights for the MLP.
    pub fn inference_cost(&self) -> usize {
        match self {
            Approximator::PerAction { machines, .. } => {
                machines.iter().map(|m| m.bank().n_clauses()).sum()
            }
            Approximator::Shared { machine, .. } => machine.bank().n_clauses() * machine.outputs(),
            Approximator::Dueling {
                value, advantage, ..
            } => value.bank().n_clauses() + advantage.bank().n_clauses() * advantage.outputs(),
            Approximator::Mlp(net) => net.parameters(),
        }
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        match self {
            Approximator::PerAction { machines, .. } => machines.len(),
            Approximator::Shared { machine, .. } => machine.outputs(),
            Approximator::Dueling { advantage, .. } => advantage.outputs(),
            Approximator::Mlp(net) => net.outputs(),
        }
    }

    /// Whether the clauses that explain an action's value lower it when they fire (machines counting
    /// down from an optimistic Q); false for the MLP.
    pub fn votes_lower_q(&self) -> bool {
        match self {
            Approximator::PerAction { machines, .. } => {
                machines.first().is_some_and(|m| m.config().counts_down())
            }
            Approximator::Shared { machine, .. } => machine.config().counts_down(),
            Approximator::Dueling { advantage, .. } => advantage.config().counts_down(),
            Approximator::Mlp(_) => false,
        }
    }

    /// The encoder of a Tsetlin-machine approximator.
    pub fn encoder(&self) -> Option<&Encoder> {
        match self {
            Approximator::PerAction { encoder, .. }
            | Approximator::Shared { encoder, .. }
            | Approximator::Dueling { encoder, .. } => Some(encoder),
            Approximator::Mlp(_) => None,
        }
    }

    /// A reusable literal buffer for [`Self::q_values_with`] (empty for the MLP).
    pub fn scratch(&self) -> Literals {
        Literals::new(self.encoder().map_or(0, Encoder::n_bits))
    }

    /// Q-values of every action for an observation, using `scratch` to avoid allocating.
    pub fn q_values_with(
        &self,
        obs: &[f32],
        scratch: &mut Literals,
        out: &mut [f64],
    ) -> Result<(), EncodeError> {
        match self {
            Approximator::PerAction { encoder, machines } => {
                encoder.encode(obs, scratch)?;
                for (q, m) in out.iter_mut().zip(machines) {
                    *q = m.predict(scratch);
                }
            }
            Approximator::Shared { encoder, machine } => {
                encoder.encode(obs, scratch)?;
                machine.predict_all(scratch, out);
            }
            Approximator::Dueling {
                encoder,
                value,
                advantage,
            } => {
                encoder.encode(obs, scratch)?;
                advantage.predict_all(scratch, out);
                let v = value.predict(scratch);
                out.iter_mut().for_each(|q| *q += v);
            }
            Approximator::Mlp(net) => {
                if obs.iter().any(|x| x.is_nan()) {
                    return Err(EncodeError::NotANumber {
                        index: obs.iter().position(|x| x.is_nan()).unwrap_or(0),
                        feature: "observation".into(),
                    });
                }
                net.q_values(obs, out)
            }
        }
        Ok(())
    }

    /// Q-values of every action for many observations: `out` gets `n_actions()` values per
    /// observation, in order (one GEMM per layer for the MLP).
    pub fn q_values_batch<'a>(
        &self,
        observations: impl ExactSizeIterator<Item = &'a [f32]>,
        scratch: &mut Literals,
        out: &mut Vec<f64>,
    ) -> Result<(), EncodeError> {
        if let Approximator::Mlp(net) = self {
            net.q_values_batch(observations, out);
            return Ok(());
        }
        let n = self.n_actions();
        out.clear();
        for obs in observations {
            let start = out.len();
            out.resize(start + n, 0.0);
            self.q_values_with(obs, scratch, &mut out[start..])?;
        }
        Ok(())
    }

    /// Q-values of every action for an observation.
    pub fn q_values(&self, obs: &[f32]) -> Result<Vec<f64>, EncodeError> {
        let mut out = vec![0.0; self.n_actions()];
        self.q_values_with(obs, &mut self.scratch(), &mut out)?;
        Ok(out)
    }

    /// Trains on a batch; `td` receives each sample's TD error (target − Q before the update).
    pub fn train<'a>(
        &mut self,
        batch: impl ExactSizeIterator<Item = TrainSample<'a>>,
        scratch: &mut Literals,
        td: &mut Vec<f64>,
    ) {
        td.clear();
        match self {
            Approximator::PerAction { encoder, machines } => {
                for (obs, action, target, weight) in batch {
                    encoder
                        .encode(obs, scratch)
                        .expect("replayed observations are valid");
                    let machine = &mut machines[action];
                    td.push(target - machine.predict(scratch));
                    machine.fit_weighted(scratch, target, weight);
                }
            }
            Approximator::Shared { encoder, machine } => {
                for (obs, action, target, weight) in batch {
                    encoder
                        .encode(obs, scratch)
                        .expect("replayed observations are valid");
                    td.push(target - machine.predict(scratch, action));
                    machine.fit_weighted(scratch, action, target, weight);
                }
            }
            Approximator::Dueling {
                encoder,
                value,
                advantage,
            } => {
                for (obs, action, target, weight) in batch {
                    encoder
                        .encode(obs, scratch)
                        .expect("replayed observations are valid");
                    let v = value.predict(scratch);
                    td.push(target - v - advantage.predict(scratch, action));
                    // The value learns the target; the advantage what the value leaves of it.
                    value.fit_weighted(scratch, target, weight);
                    advantage.fit_weighted(scratch, action, target - v, weight);
                }
            }
            Approximator::Mlp(net) => net.train(batch, td),
        }
    }

    /// For Tsetlin machines: per action, the clauses that fired for `obs` and their vote shares.
    pub fn explain(&self, obs: &[f32]) -> Result<Option<Vec<Explanation>>, EncodeError> {
        Ok(match self {
            Approximator::PerAction { encoder, machines } => {
                let lits = encoder.literals(obs)?;
                Some(machines.iter().map(|m| m.explain(&lits)).collect())
            }
            Approximator::Shared { encoder, machine } => {
                let lits = encoder.literals(obs)?;
                Some(
                    (0..machine.outputs())
                        .map(|a| machine.explain(&lits, a))
                        .collect(),
                )
            }
            Approximator::Dueling {
                encoder,
                value,
                advantage,
            } => {
                // The advantage clauses decide between actions; each Q adds the value V(s).
                let lits = encoder.literals(obs)?;
                let v = value.predict(&lits);
                Some(
                    (0..advantage.outputs())
                        .map(|a| {
                            let mut e = advantage.explain(&lits, a);
                            e.value += v;
                            e
                        })
                        .collect(),
                )
            }
            Approximator::Mlp(_) => None,
        })
    }
}

/// The pool of one machine of every member (`part` picks it), `None` when a member lacks it.
fn pool_regressors<'a>(
    members: &[&'a Approximator],
    part: impl Fn(&'a Approximator) -> Option<&'a Regressor>,
) -> Option<Regressor> {
    let machines: Vec<&Regressor> = members.iter().map(|m| part(m)).collect::<Option<_>>()?;
    Regressor::pooled(&machines).ok()
}

/// [`pool_regressors`] for multi-output machines.
fn pool_multi<'a>(
    members: &[&'a Approximator],
    part: impl Fn(&'a Approximator) -> Option<&'a MultiOutputRegressor>,
) -> Option<MultiOutputRegressor> {
    let machines: Vec<&MultiOutputRegressor> =
        members.iter().map(|m| part(m)).collect::<Option<_>>()?;
    MultiOutputRegressor::pooled(&machines).ok()
}

/// The greedy action: the largest Q-value, lowest index on ties.
pub fn greedy(q: &[f64]) -> usize {
    let mut best = 0;
    for (a, &v) in q.iter().enumerate() {
        if v > q[best] {
            best = a;
        }
    }
    best
}
