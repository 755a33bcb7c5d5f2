//! The Regression Tsetlin Machine, plain or integer-weighted.
//!
//! Prediction: v = Σⱼ wⱼ·Cⱼ(X) clipped to [0, T], ŷ = y_min + v·(y_max − y_min)/T, where empty clauses
//! output 0. Unweighted machines have every wⱼ = 1.
//!
//! y_max may lie below y_min (votes count down). Learning one sample (X, y): the target is scaled into
//! [0, T], e = v − target with v computed in learning mode (empty clauses output 1), or as predicted
//! with `predicted_error`; for feedback, empty clauses count as firing either way. Every clause
//! independently gets feedback with probability (e/T)² (or |e|/T), times an optional importance
//! factor. e > 0 gives the firing clauses Type II feedback (and, weighted, wⱼ −= 1 but never below 1);
//! e < 0 gives Type I feedback (and, weighted, wⱼ += 1 on Type Ia, up to the weight cap).

use serde::{Deserialize, Serialize};

use super::bank::{ClauseBank, LANES, blocks_for};
use super::config::{TmConfig, TmError};
use super::explain::Explanation;
use super::feedback::{TypeI, TypeIParams, type_i, type_ii};
use super::literals::Literals;
use super::random::{BernoulliWords, Streams, select_clauses};

/// A Regression Tsetlin Machine over a fixed number of input bits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Regressor {
    config: TmConfig,
    bank: ClauseBank,
    /// One weight per clause, padded with zeros to whole evaluation blocks; all 1 and never changed
    /// when the machine is unweighted.
    weights: Vec<u32>,
    rng: Streams,
}

impl Regressor {
    /// A fresh machine for inputs of `n_features` bits.
    pub fn new(config: TmConfig, n_features: usize) -> Result<Self, TmError> {
        config.validate()?;
        Ok(Self {
            bank: ClauseBank::new(config.clauses, n_features, config.state_bits()),
            weights: padded_weights(config.clauses, 1),
            rng: Streams::new(config.seed),
            config,
        })
    }

    /// A machine of some of this one's clauses, `(clause, weight)` in order, with threshold `threshold`
    /// and weight cap `weight_cap` (the pruning of a trained machine): the clauses keep their automata,
    /// the machine becomes integer-weighted, everything else stays. Weights must be in
    /// `1..=weight_cap`.
    pub fn pruned(
        &self,
        clauses: &[(usize, u32)],
        threshold: u32,
        weight_cap: u32,
    ) -> Result<Self, TmError> {
        let config = TmConfig {
            weighted: true,
            ..self.config.pruned(clauses.len(), threshold, weight_cap)
        };
        config.validate()?;
        if let Some(&(j, w)) = clauses
            .iter()
            .find(|&&(j, w)| j >= self.config.clauses || !(1..=weight_cap).contains(&w))
        {
            return Err(corrupt(&format!(
                "pruned clause {j} with weight {w} is not one of the machine's clauses with a weight in 1..={weight_cap}"
            )));
        }
        let indices: Vec<usize> = clauses.iter().map(|&(j, _)| j).collect();
        let mut weights = padded_weights(clauses.len(), 0);
        for (slot, &(_, w)) in weights.iter_mut().zip(clauses) {
            *slot = w;
        }
        Ok(Self {
            bank: self.bank.select(&indices),
            weights,
            rng: Streams::new(config.seed),
            config,
        })
    }

    /// One machine voting with all the clauses of `members` (snapshots of one machine, equal in
    /// configuration): its threshold is the sum of theirs, so its output is that of their mean vote
    /// sum (the mean of their outputs wherever no member's sum passes its own threshold). Fails when
    /// there are no members, they differ, or the pooled machine would be too large.
    pub fn pooled(members: &[&Regressor]) -> Result<Self, TmError> {
        let first = members.first().ok_or_else(|| corrupt("nothing to pool"))?;
        if members.iter().any(|m| m.config != first.config) {
            return Err(corrupt("pooled machines must share one configuration"));
        }
        let banks: Vec<&ClauseBank> = members.iter().map(|m| &m.bank).collect();
        let (config, bank) = pool_parts(&first.config, &banks)?;
        let mut weights = padded_weights(config.clauses, 0);
        for (slot, w) in weights
            .iter_mut()
            .zip(members.iter().flat_map(|m| m.weights()))
        {
            *slot = *w;
        }
        Ok(Self {
            bank,
            weights,
            rng: Streams::new(config.seed),
            config,
        })
    }

    /// The hyperparameters.
    pub fn config(&self) -> &TmConfig {
        &self.config
    }

    /// The clause bank (automaton states and include masks).
    pub fn bank(&self) -> &ClauseBank {
        &self.bank
    }

    /// The clause weights.
    pub fn weights(&self) -> &[u32] {
        &self.weights[..self.config.clauses]
    }

    /// Checks that a deserialized machine is consistent (its configuration valid, its parts sized to
    /// it), so a corrupt checkpoint is an error rather than a panic later.
    pub fn check_integrity(&self) -> Result<(), TmError> {
        self.config.validate()?;
        check_bank(&self.bank, &self.config)?;
        if self.weights.len() != blocks_for(self.config.clauses) * LANES {
            return Err(corrupt("weights do not match the number of clauses"));
        }
        Ok(())
    }

    /// Checks that an input has the number of bits this machine was built for.
    pub fn check_input(&self, input: &Literals) -> Result<(), TmError> {
        check_input(&self.bank, input)
    }

    /// The clipped vote sum when predicting (empty clauses vote 0).
    pub fn votes(&self, input: &Literals) -> i64 {
        self.clipped_votes(input.words(), false)
    }

    fn clipped_votes(&self, lits: &[u64], learning: bool) -> i64 {
        // Per-lane partial sums, added up once at the end, keep the loop free of horizontal adds.
        let mut lanes = [0u64; LANES];
        self.bank.for_each_block(lits, learning, |b, masks| {
            let weights = &self.weights[LANES * b..LANES * (b + 1)];
            for i in 0..LANES {
                lanes[i] += u64::from(weights[i]) & masks[i];
            }
        });
        let sum: u64 = lanes.iter().sum();
        sum.min(u64::from(self.config.threshold)) as i64
    }

    /// The prediction ŷ for one input.
    pub fn predict(&self, input: &Literals) -> f64 {
        self.config.output(self.votes(input))
    }

    /// Predictions for many inputs, appended to `out`.
    pub fn predict_batch(&self, inputs: &[Literals], out: &mut Vec<f64>) {
        out.extend(inputs.iter().map(|x| self.predict(x)));
    }

    /// One learning step toward target `y`.
    pub fn fit(&mut self, input: &Literals, y: f64) {
        self.fit_weighted(input, y, 1.0);
    }

    /// One learning step toward target `y` with the feedback probability scaled by `importance`
    /// (prioritized replay's importance-sampling weight; 1 is a plain update).
    pub fn fit_weighted(&mut self, input: &Literals, y: f64, importance: f64) {
        let lits = input.words();
        let learning = !self.config.predicted_error;
        let error = self.clipped_votes(lits, learning) as f64 - self.config.target_votes(y);
        if error == 0.0 {
            return;
        }
        let p = self.config.feedback_probability(error, importance);
        let params = type_i_params(&self.config);
        let Self {
            bank,
            weights,
            rng,
            config,
        } = self;
        let Streams { clauses, literals } = rng;
        select_clauses(clauses, bank.n_clauses(), p, |j| {
            let fired = bank.fires_learning(j, lits);
            if error > 0.0 {
                if fired {
                    if config.weighted && weights[j] > 1 {
                        weights[j] -= 1;
                    }
                    type_ii(bank, j, lits);
                }
            } else if type_i(bank, j, lits, fired, &params, literals) == TypeI::Ia
                && config.weighted
            {
                weights[j] = (weights[j] + 1).min(config.weight_cap);
            }
        });
    }

    /// Importance of every literal: Σ weight over the clauses that include it.
    pub fn literal_importance(&self) -> Vec<f64> {
        super::explain::literal_importance(&self.bank, |j| i64::from(self.weights[j]))
    }

    /// The clauses that fire for `input` with their weights and vote shares.
    pub fn explain(&self, input: &Literals) -> Explanation {
        let votes = self.votes(input);
        Explanation::from_bank(
            &self.bank,
            input,
            |j| i64::from(self.weights[j]),
            0,
            self.config.output(votes),
            votes,
        )
    }
}

/// `n` weights of value `w`, padded with zeros to whole evaluation blocks.
fn padded_weights(n: usize, w: u32) -> Vec<u32> {
    let mut weights = vec![0; blocks_for(n) * LANES];
    weights[..n].fill(w);
    weights
}

/// The Type I constants derived from a configuration.
pub(super) fn type_i_params(config: &TmConfig) -> TypeIParams {
    TypeIParams {
        forget: BernoulliWords::new(1.0 / config.s),
        boost_true_positive: config.boost_true_positive,
        literal_budget: config.literal_budget(),
    }
}

/// The configuration and clause bank of a machine pooling `banks`, snapshots of one machine configured
/// as `config`: all their clauses, and the sum of their thresholds.
pub(super) fn pool_parts(
    config: &TmConfig,
    banks: &[&ClauseBank],
) -> Result<(TmConfig, ClauseBank), TmError> {
    let k = banks.len();
    let threshold = u32::try_from(k)
        .ok()
        .and_then(|k| config.threshold.checked_mul(k))
        .ok_or_else(|| corrupt("the pooled threshold is too large"))?;
    let pooled = TmConfig {
        clauses: config.clauses * k,
        threshold,
        ..config.clone()
    };
    pooled.validate()?;
    let bank = ClauseBank::concat(banks).ok_or_else(|| corrupt("banks differ in shape"))?;
    Ok((pooled, bank))
}

/// An integrity error.
pub(super) fn corrupt(message: &str) -> TmError {
    TmError::InvalidConfig {
        field: "machine",
        message: message.to_string(),
    }
}

/// Checks a bank's dimensions against a configuration.
pub(super) fn check_bank(bank: &ClauseBank, config: &TmConfig) -> Result<(), TmError> {
    if bank.n_clauses() != config.clauses || bank.n_states() != config.states {
        return Err(corrupt("clause bank does not match the configuration"));
    }
    Ok(())
}

/// Checks an input's bit count against a bank.
pub(super) fn check_input(bank: &ClauseBank, input: &Literals) -> Result<(), TmError> {
    if input.n_features() != bank.n_features() {
        return Err(TmError::InputSize {
            expected: bank.n_features(),
            got: input.n_features(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_clause(weighted: bool) -> Regressor {
        let config = TmConfig {
            clauses: 1,
            threshold: 4,
            s: 1.0,
            weighted,
            weight_cap: 3,
            y_min: 0.0,
            y_max: 4.0,
            ..TmConfig::default()
        };
        Regressor::new(config, 2).unwrap()
    }

    #[test]
    fn weights_grow_on_type_ia_up_to_the_cap_and_shrink_on_type_ii_never_below_one() {
        let mut m = one_clause(true);
        let x = Literals::from_bits(&[true, false]);
        // Votes 1 (empty clause, learning), target 4: e = -3, p = 9/16; repeat until capped.
        for _ in 0..200 {
            m.fit(&x, 4.0);
        }
        assert_eq!(m.weights(), &[3]);
        // Target 0: Type II on the firing clause: the weight drops to 1, never 0, and the excluded
        // false literals climb until one is included and the clause stops firing on x.
        let mut steps = 0;
        while m.predict(&x) > 0.0 && steps < 100_000 {
            m.fit(&x, 0.0);
            steps += 1;
            assert!(m.weights()[0] >= 1);
        }
        assert_eq!(m.weights(), &[1]);
        assert_eq!(m.predict(&x), 0.0);
    }

    #[test]
    fn a_pooled_machine_predicts_the_mean_of_its_members_below_their_thresholds() {
        let config = TmConfig {
            clauses: 8,
            threshold: 1000,
            weighted: true,
            y_min: 0.0,
            y_max: 10.0,
            ..TmConfig::default()
        };
        let inputs = [
            [true, false, true],
            [false, true, true],
            [false, false, false],
        ];
        let members: Vec<Regressor> = (0..3u64)
            .map(|seed| {
                let mut m = Regressor::new(
                    TmConfig {
                        seed,
                        ..config.clone()
                    },
                    3,
                )
                .unwrap();
                for (i, x) in inputs.iter().cycle().take(300).enumerate() {
                    m.fit(&Literals::from_bits(x), (i % 7) as f64);
                }
                m
            })
            .collect();
        // Seeds are part of the configuration: members must share one, as snapshots do.
        assert!(Regressor::pooled(&members.iter().collect::<Vec<_>>()).is_err());
        let members: Vec<Regressor> = members
            .into_iter()
            .map(|mut m| {
                m.config.seed = 0;
                m
            })
            .collect();
        let refs: Vec<&Regressor> = members.iter().collect();
        let pooled = Regressor::pooled(&refs).unwrap();
        assert_eq!(pooled.config().clauses, 24);
        assert_eq!(pooled.config().threshold, 3000);
        for x in &inputs {
            let x = Literals::from_bits(x);
            let votes: Vec<i64> = members.iter().map(|m| m.votes(&x)).collect();
            assert!(votes.iter().all(|&v| v < 1000));
            assert_eq!(pooled.votes(&x), votes.iter().sum::<i64>());
            let mean = members.iter().map(|m| m.predict(&x)).sum::<f64>() / 3.0;
            assert!((pooled.predict(&x) - mean).abs() < 1e-9);
        }
        assert!(Regressor::pooled(&[]).is_err());
    }

    #[test]
    fn unweighted_machines_keep_unit_weights() {
        let mut m = one_clause(false);
        let x = Literals::from_bits(&[true, false]);
        for _ in 0..100 {
            m.fit(&x, 4.0);
        }
        assert_eq!(m.weights(), &[1]);
    }

    #[test]
    fn type_ia_with_s_1_includes_exactly_the_true_literals() {
        let mut m = one_clause(false);
        let x = Literals::from_bits(&[true, false]);
        // Votes 1 vs target 4 → Type I; s = 1 → true literals +1 (boost), false literals −1.
        while m.bank().included_count(0) == 0 {
            m.fit(&x, 4.0);
        }
        let included: Vec<usize> = m.bank().included_literals(0).collect();
        assert_eq!(included, vec![0, 3], "x0 and ¬x1, the true literals");
        assert_eq!(m.predict(&x), 1.0);
        assert_eq!(m.predict(&Literals::from_bits(&[false, false])), 0.0);
    }

    #[test]
    fn a_predicted_error_does_not_count_the_votes_of_empty_clauses() {
        let x = Literals::from_bits(&[true, false]);
        let mut cair = one_clause(true);
        let mut predicted = Regressor::new(
            TmConfig {
                predicted_error: true,
                ..cair.config().clone()
            },
            2,
        )
        .unwrap();
        // Target 1 vote: the empty clause votes 1 when learning, so CAIR's error is 0 and nothing is
        // learned, while its prediction stays 0; the predicted error (1) makes it include x's literals.
        for _ in 0..200 {
            cair.fit(&x, 1.0);
            predicted.fit(&x, 1.0);
        }
        assert_eq!(cair.bank().included_count(0), 0);
        assert_eq!(cair.predict(&x), 0.0);
        assert_eq!(predicted.predict(&x), 1.0);
    }

    #[test]
    fn a_machine_counting_down_starts_at_the_top_of_its_range() {
        let config = TmConfig {
            threshold: 4,
            y_min: 0.0,
            y_max: -4.0,
            ..TmConfig::default()
        };
        config.validate().unwrap();
        assert_eq!(config.output(0), 0.0);
        assert_eq!(config.output(1), -1.0);
        assert_eq!(config.output(9), -4.0);
        assert_eq!(config.target_votes(-3.0), 3.0);
        assert_eq!(config.target_votes(2.0), 0.0);
        let untrained = Regressor::new(config, 2).unwrap();
        assert_eq!(untrained.predict(&Literals::from_bits(&[true, false])), 0.0);
    }

    #[test]
    fn output_never_rounds_past_the_range() {
        // Found by the property test: 15 · 60.81242741249167 / 15 rounds above 60.81242741249167.
        let config = TmConfig {
            threshold: 15,
            y_min: 0.0,
            y_max: 60.81242741249167,
            ..TmConfig::default()
        };
        assert_eq!(config.output(15), 60.81242741249167);
        assert_eq!(config.output(-3), 0.0);
    }

    #[test]
    fn invalid_configurations_are_typed_errors() {
        let bad = [
            TmConfig {
                clauses: 0,
                ..TmConfig::default()
            },
            TmConfig {
                s: 0.5,
                ..TmConfig::default()
            },
            TmConfig {
                s: f64::NAN,
                ..TmConfig::default()
            },
            TmConfig {
                states: 100,
                ..TmConfig::default()
            },
            TmConfig {
                threshold: 0,
                ..TmConfig::default()
            },
            TmConfig {
                y_min: 1.0,
                y_max: 1.0,
                ..TmConfig::default()
            },
            TmConfig {
                feedback_cap: 0.0,
                ..TmConfig::default()
            },
            TmConfig {
                max_included_literals: Some(0),
                ..TmConfig::default()
            },
        ];
        for config in bad {
            assert!(matches!(
                Regressor::new(config, 4),
                Err(TmError::InvalidConfig { .. })
            ));
        }
    }
}
