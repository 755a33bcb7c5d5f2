//! Tsetlin-machine hyperparameters, their defaults and their validation.

use serde::{Deserialize, Serialize};

/// Why a configuration or an input was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TmError {
    /// A hyperparameter is out of its valid range.
    #[error("invalid {field}: {message}")]
    InvalidConfig {
        /// The offending field.
        field: &'static str,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// An input does not have the number of bits the machine was built for.
    #[error("input has {got} bits, the machine expects {expected}")]
    InputSize {
        /// Bits the machine was built for.
        expected: usize,
        /// Bits given.
        got: usize,
    },
    /// An output index is not in `0..outputs`.
    #[error("output {output} is out of range: the machine has {outputs} outputs")]
    OutputOutOfRange {
        /// The rejected index.
        output: usize,
        /// Outputs the machine has.
        outputs: usize,
    },
}

/// How the probability that a clause gets feedback grows with the error e (in vote units).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeedbackRule {
    /// (e/T)², as CAIR's pyTsetlinMachine and TMU.
    #[default]
    Squared,
    /// |e|/T, as the RTM paper's text describes.
    Linear,
}

/// Upper bound on the number of clauses (the server's limit too).
pub const MAX_CLAUSES: usize = 100_000;
/// Largest vote threshold T (and weight cap) of a machine.
pub const MAX_THRESHOLD: u32 = 1 << 30;

/// Hyperparameters of a regression Tsetlin machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TmConfig {
    /// Number of clauses.
    pub clauses: usize,
    /// Vote threshold T: the vote sum is clipped to [0, T] and mapped onto [y_min, y_max].
    #[serde(rename = "T", alias = "threshold")]
    pub threshold: u32,
    /// Specificity s ≥ 1: forgetting happens with probability 1/s per literal.
    pub s: f64,
    /// Number of states per automaton, 2N: a power of two in 2..=65536.
    pub states: u32,
    /// Reward true literals of firing clauses with probability 1 instead of (s−1)/s.
    pub boost_true_positive: bool,
    /// A clause that already includes this many literals gets no more (Type Ib instead of Ia).
    pub max_included_literals: Option<u32>,
    /// How the clause feedback probability depends on the error.
    pub feedback: FeedbackRule,
    /// Cap on the clause feedback probability, in (0, 1].
    pub feedback_cap: f64,
    /// Integer clause weights (the weighted RTM) instead of unit votes.
    pub weighted: bool,
    /// Largest clause weight magnitude.
    pub weight_cap: u32,
    /// Compute the feedback error from the prediction (empty clauses vote 0) instead of from the
    /// learning-mode vote sum, in which empty clauses vote too (CAIR). Empty clauses still get feedback
    /// as if they fired, so they can pick up literals; the error is the one of the value the machine
    /// reports.
    pub predicted_error: bool,
    /// Output for a vote sum of 0.
    pub y_min: f64,
    /// Output for a vote sum of T; below `y_min` for a machine whose votes count down.
    pub y_max: f64,
    /// Seed of the machine's random stream.
    pub seed: u64,
}

impl Default for TmConfig {
    fn default() -> Self {
        Self {
            clauses: 1000,
            threshold: 5000,
            s: 5.0,
            states: 256,
            boost_true_positive: true,
            max_included_literals: None,
            feedback: FeedbackRule::Squared,
            feedback_cap: 1.0,
            weighted: true,
            weight_cap: 1_000_000,
            predicted_error: false,
            y_min: 0.0,
            y_max: 1.0,
            seed: 1,
        }
    }
}

fn invalid(field: &'static str, message: impl Into<String>) -> TmError {
    TmError::InvalidConfig {
        field,
        message: message.into(),
    }
}

impl TmConfig {
    /// Checks every field; the machine constructors call this.
    pub fn validate(&self) -> Result<(), TmError> {
        if !(1..=MAX_CLAUSES).contains(&self.clauses) {
            return Err(invalid(
                "clauses",
                format!("must be in 1..={MAX_CLAUSES}, got {}", self.clauses),
            ));
        }
        if !(1..=MAX_THRESHOLD).contains(&self.threshold) {
            return Err(invalid(
                "T",
                format!("must be in 1..=2^30, got {}", self.threshold),
            ));
        }
        if !(self.s.is_finite() && self.s >= 1.0) {
            return Err(invalid(
                "s",
                format!("must be a finite number ≥ 1, got {}", self.s),
            ));
        }
        if !(self.states.is_power_of_two() && (2..=65536).contains(&self.states)) {
            return Err(invalid(
                "states",
                format!("must be a power of two in 2..=65536, got {}", self.states),
            ));
        }
        if self.max_included_literals == Some(0) {
            return Err(invalid("max_included_literals", "must be at least 1"));
        }
        if !(self.feedback_cap > 0.0 && self.feedback_cap <= 1.0) {
            return Err(invalid(
                "feedback_cap",
                format!("must be in (0, 1], got {}", self.feedback_cap),
            ));
        }
        if !(1..=1 << 30).contains(&self.weight_cap) {
            return Err(invalid(
                "weight_cap",
                format!("must be in 1..=2^30, got {}", self.weight_cap),
            ));
        }
        if !(self.y_min.is_finite() && self.y_max.is_finite() && self.y_min != self.y_max) {
            return Err(invalid(
                "y_min/y_max",
                format!(
                    "need finite y_min ≠ y_max, got [{}, {}]",
                    self.y_min, self.y_max
                ),
            ));
        }
        Ok(())
    }

    /// This configuration for a pruned machine of `clauses` clauses, with a new threshold and weight
    /// cap (everything else, the Q range and seed included, stays).
    pub fn pruned(&self, clauses: usize, threshold: u32, weight_cap: u32) -> Self {
        Self {
            clauses,
            threshold,
            weight_cap,
            ..self.clone()
        }
    }

    /// Whether the output falls as votes grow (`y_max` below `y_min`): a firing clause lowers it.
    pub fn counts_down(&self) -> bool {
        self.y_max < self.y_min
    }

    /// Bits per automaton state.
    pub fn state_bits(&self) -> u32 {
        self.states.trailing_zeros()
    }

    /// Maps a target value onto the vote scale [0, T] (clamped).
    pub fn target_votes(&self, y: f64) -> f64 {
        let t = f64::from(self.threshold);
        ((y - self.y_min) / (self.y_max - self.y_min) * t).clamp(0.0, t)
    }

    /// Maps a (clipped) vote sum onto [y_min, y_max].
    pub fn output(&self, votes: i64) -> f64 {
        let t = i64::from(self.threshold);
        let v = votes.clamp(0, t) as f64;
        // Clamped again because v·(y_max − y_min)/T can round past y_max when v = T.
        let (lo, hi) = (self.y_min.min(self.y_max), self.y_min.max(self.y_max));
        (self.y_min + v * (self.y_max - self.y_min) / t as f64).clamp(lo, hi)
    }

    /// Probability that one clause gets feedback for an error of `error` votes, scaled by `importance`.
    pub fn feedback_probability(&self, error: f64, importance: f64) -> f64 {
        let x = (error / f64::from(self.threshold)).abs();
        let p = match self.feedback {
            FeedbackRule::Squared => x * x,
            FeedbackRule::Linear => x,
        };
        (p * importance).min(self.feedback_cap)
    }

    /// The largest number of literals a clause may include and still get Type Ia feedback.
    pub fn literal_budget(&self) -> u32 {
        self.max_included_literals.unwrap_or(u32::MAX)
    }
}
