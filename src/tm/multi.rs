//! The multi-output regression machine: one clause bank shared by k outputs, each output with its own
//! signed integer weight per clause (the Coalesced Tsetlin Machine idea applied to regression).
//!
//! Output i predicts vᵢ = Σⱼ wⱼᵢ·Cⱼ(X) clipped to [0, T], mapped onto [y_min, y_max]. Weights start at
//! +1 or −1 at random.
//!
//! **Feedback rule.** Learning (X, y) for output i computes e = vᵢ − target in learning mode (as
//! predicted with `predicted_error`) and picks clauses with probability (e/T)² as the single-output
//! machine does. Let d = +1 when vᵢ must grow (e < 0) and −1 when it must shrink. A picked clause
//! whose weight sign agrees with d (a weight of 0 counts as positive) is a clause that pushes vᵢ
//! the right way, so it gets Type I feedback, and on Type Ia its weight moves by d (growing its
//! magnitude). A picked clause whose weight sign disagrees is pushing the wrong way: if it fired it
//! gets Type II feedback (to stop firing on X) and its weight moves by d (shrinking its magnitude,
//! possibly changing sign). Magnitudes stay within the weight cap. Only output i's weights change;
//! the shared clauses learn from every output's samples.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::bank::{ClauseBank, LANES, blocks_for};
use super::config::{TmConfig, TmError};
use super::explain::Explanation;
use super::feedback::{TypeI, type_i, type_ii};
use super::literals::Literals;
use super::random::{Streams, select_clauses};
use super::regressor::{check_bank, check_input, corrupt, pool_parts, type_i_params};

/// A regression Tsetlin machine with `outputs` outputs over one shared clause bank.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MultiOutputRegressor {
    config: TmConfig,
    outputs: usize,
    bank: ClauseBank,
    /// Signed weights, laid out `[clause][output]`, padded with zeros to whole evaluation blocks.
    weights: Vec<i32>,
    rng: Streams,
}

impl MultiOutputRegressor {
    /// A fresh machine with `outputs` outputs (1..=64) for inputs of `n_features` bits.
    pub fn new(config: TmConfig, n_features: usize, outputs: usize) -> Result<Self, TmError> {
        config.validate()?;
        if !(1..=64).contains(&outputs) {
            return Err(TmError::InvalidConfig {
                field: "outputs",
                message: format!("must be in 1..=64, got {outputs}"),
            });
        }
        let mut rng = Streams::new(config.seed);
        let mut weights = vec![0; blocks_for(config.clauses) * LANES * outputs];
        for w in &mut weights[..config.clauses * outputs] {
            *w = if rng.clauses.random::<bool>() { 1 } else { -1 };
        }
        Ok(Self {
            bank: ClauseBank::new(config.clauses, n_features, config.state_bits()),
            outputs,
            weights,
            rng,
            config,
        })
    }

    /// A machine of some of this one's clauses with new signed weights (the pruning of a trained
    /// machine): `clauses` in order, `weights` laid out `[clause][output]`, with threshold `threshold`
    /// and weight cap `weight_cap`; the clauses keep their automata. Magnitudes must not pass the cap.
    pub fn pruned(
        &self,
        clauses: &[usize],
        weights: &[i32],
        threshold: u32,
        weight_cap: u32,
    ) -> Result<Self, TmError> {
        let config = self.config.pruned(clauses.len(), threshold, weight_cap);
        config.validate()?;
        if weights.len() != clauses.len() * self.outputs
            || clauses.iter().any(|&j| j >= self.config.clauses)
            || weights.iter().any(|w| w.unsigned_abs() > weight_cap)
        {
            return Err(corrupt(
                "pruned clauses must be the machine's, with one weight per output within the cap",
            ));
        }
        let mut padded = vec![0; blocks_for(clauses.len()) * LANES * self.outputs];
        padded[..weights.len()].copy_from_slice(weights);
        Ok(Self {
            bank: self.bank.select(clauses),
            outputs: self.outputs,
            weights: padded,
            rng: Streams::new(config.seed),
            config,
        })
    }

    /// One machine voting with all the clauses of `members` (snapshots of one machine, equal in
    /// configuration and outputs), as [`Regressor::pooled`](super::Regressor::pooled) does.
    pub fn pooled(members: &[&MultiOutputRegressor]) -> Result<Self, TmError> {
        let first = members.first().ok_or_else(|| corrupt("nothing to pool"))?;
        if members
            .iter()
            .any(|m| m.config != first.config || m.outputs != first.outputs)
        {
            return Err(corrupt("pooled machines must share one configuration"));
        }
        let banks: Vec<&ClauseBank> = members.iter().map(|m| &m.bank).collect();
        let (config, bank) = pool_parts(&first.config, &banks)?;
        let mut weights = vec![0; blocks_for(config.clauses) * LANES * first.outputs];
        let per_member = first.config.clauses * first.outputs;
        for (chunk, m) in weights.chunks_mut(per_member).zip(members) {
            chunk.copy_from_slice(&m.weights[..per_member]);
        }
        Ok(Self {
            bank,
            outputs: first.outputs,
            weights,
            rng: Streams::new(config.seed),
            config,
        })
    }

    /// The hyperparameters (`weighted` is ignored: weights are always signed integers here).
    pub fn config(&self) -> &TmConfig {
        &self.config
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs
    }

    /// The shared clause bank.
    pub fn bank(&self) -> &ClauseBank {
        &self.bank
    }

    /// Clause `j`'s weights, one per output.
    pub fn clause_weights(&self, j: usize) -> &[i32] {
        &self.weights[j * self.outputs..(j + 1) * self.outputs]
    }

    /// Checks that a deserialized machine is consistent, so a corrupt checkpoint is an error rather
    /// than a panic later.
    pub fn check_integrity(&self) -> Result<(), TmError> {
        self.config.validate()?;
        check_bank(&self.bank, &self.config)?;
        if !(1..=64).contains(&self.outputs)
            || self.weights.len() != blocks_for(self.config.clauses) * LANES * self.outputs
        {
            return Err(corrupt("weights do not match the clauses and outputs"));
        }
        Ok(())
    }

    /// Checks an input's bit count and an output index.
    pub fn check(&self, input: &Literals, output: usize) -> Result<(), TmError> {
        check_input(&self.bank, input)?;
        if output >= self.outputs {
            return Err(TmError::OutputOutOfRange {
                output,
                outputs: self.outputs,
            });
        }
        Ok(())
    }

    fn weight(&self, j: usize, output: usize) -> i32 {
        self.weights[j * self.outputs + output]
    }

    fn raw_votes(&self, lits: &[u64], output: usize, learning: bool) -> i64 {
        let mut lanes = [0i64; LANES];
        self.bank.for_each_block(lits, learning, |b, masks| {
            for i in 0..LANES {
                let w = self.weights[(LANES * b + i) * self.outputs + output];
                lanes[i] += i64::from(w) & masks[i] as i64;
            }
        });
        lanes.iter().sum()
    }

    /// The clipped vote sum of one output when predicting.
    pub fn votes(&self, input: &Literals, output: usize) -> i64 {
        self.raw_votes(input.words(), output, false)
            .clamp(0, i64::from(self.config.threshold))
    }

    /// Every output's prediction for one input, in one pass over the clauses.
    pub fn predict_all(&self, input: &Literals, out: &mut [f64]) {
        let lits = input.words();
        let mut sums = [0i64; 64];
        let sums = &mut sums[..self.outputs];
        self.bank.for_each_block(lits, false, |b, masks| {
            for (i, &mask) in masks.iter().enumerate() {
                let j = LANES * b + i;
                let weights = &self.weights[j * self.outputs..(j + 1) * self.outputs];
                for (sum, &w) in sums.iter_mut().zip(weights) {
                    *sum += i64::from(w) & mask as i64;
                }
            }
        });
        for (o, &sum) in out.iter_mut().zip(sums.iter()) {
            *o = self.config.output(sum);
        }
    }

    /// One output's prediction.
    pub fn predict(&self, input: &Literals, output: usize) -> f64 {
        self.config.output(self.votes(input, output))
    }

    /// Every output's predictions for many inputs, `outputs` values per input, appended to `out`.
    pub fn predict_batch(&self, inputs: &[Literals], out: &mut Vec<f64>) {
        let mut row = vec![0.0; self.outputs];
        for input in inputs {
            self.predict_all(input, &mut row);
            out.extend_from_slice(&row);
        }
    }

    /// One learning step of output `output` toward `y`.
    pub fn fit(&mut self, input: &Literals, output: usize, y: f64) {
        self.fit_weighted(input, output, y, 1.0);
    }

    /// One learning step with the feedback probability scaled by `importance`.
    pub fn fit_weighted(&mut self, input: &Literals, output: usize, y: f64, importance: f64) {
        let lits = input.words();
        let votes = self
            .raw_votes(lits, output, !self.config.predicted_error)
            .clamp(0, i64::from(self.config.threshold));
        let error = votes as f64 - self.config.target_votes(y);
        if error == 0.0 {
            return;
        }
        let p = self.config.feedback_probability(error, importance);
        let params = type_i_params(&self.config);
        let direction: i32 = if error < 0.0 { 1 } else { -1 };
        let cap = self.config.weight_cap as i32;
        let outputs = self.outputs;
        let Self {
            bank, weights, rng, ..
        } = self;
        let Streams { clauses, literals } = rng;
        select_clauses(clauses, bank.n_clauses(), p, |j| {
            let w = &mut weights[j * outputs + output];
            let fired = bank.fires_learning(j, lits);
            let agrees = (*w >= 0) == (direction > 0);
            if agrees {
                if type_i(bank, j, lits, fired, &params, literals) == TypeI::Ia {
                    *w = (*w + direction).clamp(-cap, cap);
                }
            } else if fired {
                type_ii(bank, j, lits);
                *w = (*w + direction).clamp(-cap, cap);
            }
        });
    }

    /// Importance of every literal: Σ over outputs and clauses of |weight| where the clause includes it.
    pub fn literal_importance(&self) -> Vec<f64> {
        super::explain::literal_importance(&self.bank, |j| {
            self.clause_weights(j)
                .iter()
                .map(|&w| i64::from(w.abs()))
                .sum()
        })
    }

    /// The clauses that fire for `input`, with their weights for `output` and vote shares.
    pub fn explain(&self, input: &Literals, output: usize) -> Explanation {
        let votes = self.votes(input, output);
        Explanation::from_bank(
            &self.bank,
            input,
            |j| i64::from(self.weight(j, output)),
            output,
            self.config.output(votes),
            votes,
        )
    }
}
