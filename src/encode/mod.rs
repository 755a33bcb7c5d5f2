//! Binarizers: continuous observations → input bits for a Tsetlin machine, each bit with a readable
//! meaning so that clauses print as rules (`pole_angle ≥ 0.031`, `cart_velocity in [0.2, 0.4)`).
//!
//! * The thesis's four binarizers exactly as its Algorithms 3–6 ([`thesis`]).
//! * Thermometer codes with evenly spaced thresholds, and quantile thermometers whose thresholds are
//!   fitted from a warm-up rollout ([`thermometer`]).
//! * One-hot binning with half-open bins, the corrected form of the thesis's unsigned binning.
//!
//! Values outside a feature's range are clamped into it first; NaN is an error.

mod ranges;
mod spans;
mod thermometer;
mod thesis;

pub use ranges::{RangeSpec, default_ranges, quantile_bounds, thesis_ranges};
pub use spans::{Span, span_between};

use serde::{Deserialize, Serialize};

use crate::env::EnvSpec;
use crate::tm::Literals;

/// Why an encoder could not be built or could not encode an observation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// A configuration value is out of range.
    #[error("invalid encoder: {0}")]
    InvalidConfig(String),
    /// An observation value is NaN.
    #[error("observation value {index} ({feature}) is NaN")]
    NotANumber {
        /// Position in the observation.
        index: usize,
        /// Feature name.
        feature: String,
    },
    /// The observation has the wrong number of values.
    #[error("observation has {got} values, expected {expected}")]
    WrongLength {
        /// Values expected.
        expected: usize,
        /// Values given.
        got: usize,
    },
}

/// Which binarizer to use, as it appears in an agent's JSON configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EncoderConfig {
    /// Algorithm 3: bins over |x|, closed on both sides.
    ThesisUnsigned {
        /// Bins per feature.
        bins: usize,
        /// Per-feature ranges.
        #[serde(default)]
        ranges: RangeSpec,
    },
    /// Algorithm 4: a sign bit, then bins over |x|.
    ThesisSignedBins {
        /// Bins per feature.
        bins: usize,
        /// Per-feature ranges.
        #[serde(default)]
        ranges: RangeSpec,
    },
    /// Algorithm 5: a sign bit, then |x| ≥ threshold bits.
    ThesisGreaterThan {
        /// Bins per feature.
        bins: usize,
        /// Per-feature ranges.
        #[serde(default)]
        ranges: RangeSpec,
    },
    /// Algorithm 6: x ≤ threshold bits.
    ThesisLessThan {
        /// Bins per feature.
        bins: usize,
        /// Per-feature ranges.
        #[serde(default)]
        ranges: RangeSpec,
    },
    /// One bit per half-open bin [lo, hi) (the last bin closed): exactly one bit set per feature.
    Onehot {
        /// Bins per feature.
        bins: usize,
        /// Per-feature ranges.
        #[serde(default)]
        ranges: RangeSpec,
    },
    /// Bits x ≥ tᵢ for `bins` evenly spaced interior thresholds.
    Thermometer {
        /// Thresholds per feature.
        bins: usize,
        /// Per-feature ranges.
        #[serde(default)]
        ranges: RangeSpec,
    },
    /// Bits x ≥ tᵢ with thresholds at the quantiles of a warm-up rollout's observations.
    QuantileThermometer {
        /// Thresholds per feature.
        bins: usize,
        /// Random-policy steps observed to fit the thresholds.
        #[serde(default = "default_warmup_steps")]
        warmup_steps: usize,
    },
}

fn default_warmup_steps() -> usize {
    5000
}

/// Largest number of bits per feature.
pub const MAX_BINS: usize = 256;

impl EncoderConfig {
    /// Bits or thresholds per feature.
    pub fn bins(&self) -> usize {
        match self {
            EncoderConfig::ThesisUnsigned { bins, .. }
            | EncoderConfig::ThesisSignedBins { bins, .. }
            | EncoderConfig::ThesisGreaterThan { bins, .. }
            | EncoderConfig::ThesisLessThan { bins, .. }
            | EncoderConfig::Onehot { bins, .. }
            | EncoderConfig::Thermometer { bins, .. }
            | EncoderConfig::QuantileThermometer { bins, .. } => *bins,
        }
    }

    /// Where the per-feature ranges come from, mutable; none for a quantile thermometer, which
    /// places its thresholds from warm-up observations.
    pub fn ranges_mut(&mut self) -> Option<&mut RangeSpec> {
        match self {
            EncoderConfig::ThesisUnsigned { ranges, .. }
            | EncoderConfig::ThesisSignedBins { ranges, .. }
            | EncoderConfig::ThesisGreaterThan { ranges, .. }
            | EncoderConfig::ThesisLessThan { ranges, .. }
            | EncoderConfig::Onehot { ranges, .. }
            | EncoderConfig::Thermometer { ranges, .. } => Some(ranges),
            EncoderConfig::QuantileThermometer { .. } => None,
        }
    }

    /// Checks the configuration against an environment.
    pub fn validate(&self, spec: &EnvSpec) -> Result<(), EncodeError> {
        let bins = self.bins();
        if !(1..=MAX_BINS).contains(&bins) {
            return Err(EncodeError::InvalidConfig(format!(
                "bins must be in 1..={MAX_BINS}, got {bins}"
            )));
        }
        match self {
            EncoderConfig::QuantileThermometer { warmup_steps, .. } => {
                if !(100..=1_000_000).contains(warmup_steps) {
                    return Err(EncodeError::InvalidConfig(format!(
                        "warmup_steps must be in 100..=1000000, got {warmup_steps}"
                    )));
                }
                Ok(())
            }
            EncoderConfig::ThesisUnsigned { ranges, .. }
            | EncoderConfig::ThesisSignedBins { ranges, .. }
            | EncoderConfig::ThesisGreaterThan { ranges, .. }
            | EncoderConfig::ThesisLessThan { ranges, .. }
            | EncoderConfig::Onehot { ranges, .. }
            | EncoderConfig::Thermometer { ranges, .. } => ranges.resolve(spec).map(|_| ()),
        }
    }
}

/// The meaning of one input bit, in both polarities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BitMeaning {
    /// Observation feature the bit reads.
    pub feature: usize,
    /// What the bit being 1 means, e.g. `pole_angle ≥ 0.031`.
    pub when_set: String,
    /// What the bit being 0 means, e.g. `pole_angle < 0.031`.
    pub when_clear: String,
    /// For thermometer bits: the bit is 1 exactly when the feature is ≥ this threshold, so rules can
    /// merge several such bits of one feature into an interval.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_least: Option<f64>,
}

/// How one feature turns into bits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "snake_case")]
enum FeatureRule {
    /// Thesis Algorithms 3–6.
    Thesis {
        algorithm: thesis::Algorithm,
        lo: f64,
        hi: f64,
        bins: usize,
    },
    /// Half-open one-hot bins over [lo, hi].
    Onehot { lo: f64, hi: f64, bins: usize },
    /// Bits x ≥ tᵢ.
    Thermometer {
        lo: f64,
        hi: f64,
        thresholds: Vec<f64>,
    },
}

impl FeatureRule {
    /// Whether the rule can encode: a finite range with lo ≤ hi (and a usable bin count), as
    /// [`Encoder::build`] makes them; a rule read back from a file may not be.
    fn is_sound(&self) -> bool {
        let (lo, hi) = match self {
            FeatureRule::Thesis { lo, hi, bins, .. } | FeatureRule::Onehot { lo, hi, bins } => {
                if !(1..=MAX_BINS).contains(bins) {
                    return false;
                }
                (lo, hi)
            }
            FeatureRule::Thermometer { lo, hi, thresholds } => {
                if thresholds.iter().any(|t| t.is_nan()) || !thresholds.is_sorted() {
                    return false;
                }
                (lo, hi)
            }
        };
        lo.is_finite() && hi.is_finite() && lo <= hi
    }

    fn n_bits(&self) -> usize {
        match self {
            FeatureRule::Thesis {
                algorithm, bins, ..
            } => algorithm.n_bits(*bins),
            FeatureRule::Onehot { bins, .. } => *bins,
            FeatureRule::Thermometer { thresholds, .. } => thresholds.len(),
        }
    }

    /// Writes the rule's bits for `x` into `out` from input bit `offset` on.
    fn encode(&self, x: f64, out: &mut Literals, offset: usize) {
        match self {
            FeatureRule::Thesis {
                algorithm,
                lo,
                hi,
                bins,
            } => algorithm.encode(x.clamp(*lo, *hi), *lo, *hi, *bins, &mut |i, b| {
                out.assign(offset + i, b)
            }),
            FeatureRule::Onehot { lo, hi, bins } => {
                let x = x.clamp(*lo, *hi);
                let index = (((x - lo) / (hi - lo)) * *bins as f64) as usize;
                let index = index.min(bins - 1);
                (0..*bins).for_each(|i| out.assign(offset + i, i == index));
            }
            FeatureRule::Thermometer { lo, hi, thresholds } => {
                // Thresholds ascend (checked when read back), so the bits x ≥ tᵢ are a run of ones
                // then a run of zeros, written a word at a time.
                let x = x.clamp(*lo, *hi);
                let ones = thresholds.partition_point(|&t| x >= t);
                out.assign_range(offset, ones, true);
                out.assign_range(offset + ones, thresholds.len() - ones, false);
            }
        }
    }

    fn meanings(&self, name: &str) -> Vec<(String, String)> {
        match self {
            FeatureRule::Thesis {
                algorithm,
                lo,
                hi,
                bins,
            } => algorithm.meanings(name, *lo, *hi, *bins),
            FeatureRule::Onehot { lo, hi, bins } => (0..*bins)
                .map(|i| {
                    let (a, b) = bin_edges(*lo, *hi, *bins, i);
                    let close = if i + 1 == *bins { "]" } else { ")" };
                    let set = format!("{name} in [{}, {}{close}", fmt(a), fmt(b));
                    (set.clone(), format!("NOT {set}"))
                })
                .collect(),
            FeatureRule::Thermometer { thresholds, .. } => thresholds
                .iter()
                .map(|&t| {
                    (
                        format!("{name} ≥ {}", fmt(t)),
                        format!("{name} < {}", fmt(t)),
                    )
                })
                .collect(),
        }
    }
}

/// Edges of bin `i` of `bins` equal bins over [lo, hi].
fn bin_edges(lo: f64, hi: f64, bins: usize, i: usize) -> (f64, f64) {
    let delta = (hi - lo) / bins as f64;
    (lo + i as f64 * delta, lo + (i + 1) as f64 * delta)
}

/// A threshold printed with 3 significant digits (enough to read, short enough for a rule).
pub fn fmt(x: f64) -> String {
    if x == 0.0 {
        return "0".to_string();
    }
    let digits = (3 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    let text = format!("{x:.digits$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// A built encoder for one environment: per-feature rules and the meaning of every bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Encoder {
    rules: Vec<FeatureRule>,
    /// Observation names, for error messages.
    names: Vec<String>,
    meanings: Vec<BitMeaning>,
}

impl Encoder {
    /// Builds an encoder. Quantile thermometers fit their thresholds from `warmup` (observations of a
    /// warm-up rollout); other encoders ignore it.
    pub fn build(
        config: &EncoderConfig,
        spec: &EnvSpec,
        warmup: &[Vec<f32>],
    ) -> Result<Self, EncodeError> {
        config.validate(spec)?;
        let bins = config.bins();
        let rules: Vec<FeatureRule> = match config {
            EncoderConfig::QuantileThermometer { .. } => {
                let bounds = quantile_bounds(spec, warmup)?;
                (0..spec.obs_dim())
                    .map(|f| {
                        let values: Vec<f64> = warmup.iter().map(|o| f64::from(o[f])).collect();
                        let [lo, hi] = bounds[f];
                        let thresholds = thermometer::quantile_thresholds(&values, bins, lo, hi);
                        FeatureRule::Thermometer { lo, hi, thresholds }
                    })
                    .collect()
            }
            EncoderConfig::Thermometer { ranges, .. } => ranges
                .resolve(spec)?
                .into_iter()
                .map(|[lo, hi]| FeatureRule::Thermometer {
                    lo,
                    hi,
                    thresholds: thermometer::even_thresholds(lo, hi, bins),
                })
                .collect(),
            EncoderConfig::Onehot { ranges, .. } => ranges
                .resolve(spec)?
                .into_iter()
                .map(|[lo, hi]| FeatureRule::Onehot { lo, hi, bins })
                .collect(),
            EncoderConfig::ThesisUnsigned { ranges, .. }
            | EncoderConfig::ThesisSignedBins { ranges, .. }
            | EncoderConfig::ThesisGreaterThan { ranges, .. }
            | EncoderConfig::ThesisLessThan { ranges, .. } => {
                let algorithm = thesis::Algorithm::of(config).expect("a thesis encoder");
                ranges
                    .resolve(spec)?
                    .into_iter()
                    .map(|[lo, hi]| FeatureRule::Thesis {
                        algorithm,
                        lo,
                        hi,
                        bins,
                    })
                    .collect()
            }
        };
        let names: Vec<String> = spec
            .observations
            .iter()
            .map(|f| f.name.to_string())
            .collect();
        let meanings = rules
            .iter()
            .enumerate()
            .flat_map(|(f, rule)| {
                let thresholds: Vec<Option<f64>> = match rule {
                    FeatureRule::Thermometer { thresholds, .. } => {
                        thresholds.iter().map(|&t| Some(t)).collect()
                    }
                    other => vec![None; other.n_bits()],
                };
                rule.meanings(&names[f]).into_iter().zip(thresholds).map(
                    move |((when_set, when_clear), at_least)| BitMeaning {
                        feature: f,
                        when_set,
                        when_clear,
                        at_least,
                    },
                )
            })
            .collect();
        Ok(Self {
            rules,
            names,
            meanings,
        })
    }

    /// Checks that a deserialized encoder is consistent with an environment.
    pub fn check_integrity(&self, spec: &EnvSpec) -> Result<(), EncodeError> {
        let bits: usize = self.rules.iter().map(FeatureRule::n_bits).sum();
        if self.rules.len() != spec.obs_dim()
            || self.names.len() != spec.obs_dim()
            || bits != self.meanings.len()
            || self.meanings.iter().any(|m| m.feature >= spec.obs_dim())
            || !self.rules.iter().all(FeatureRule::is_sound)
        {
            return Err(EncodeError::InvalidConfig(
                "encoder does not match the environment".into(),
            ));
        }
        Ok(())
    }

    /// Total number of bits.
    pub fn n_bits(&self) -> usize {
        self.meanings.len()
    }

    /// Meaning of every bit, in bit order.
    pub fn meanings(&self) -> &[BitMeaning] {
        &self.meanings
    }

    /// Names of the observation features.
    pub fn feature_names(&self) -> &[String] {
        &self.names
    }

    /// For every bit, in bit order, the float32 values of its feature that set it (one span, two for
    /// the thesis's magnitude bins, none for a bit that is never set): exact, so a program testing
    /// them decides bit for bit as [`Encoder::encode`] does on finite values.
    pub fn bit_spans(&self) -> Vec<Vec<Span>> {
        self.rules.iter().flat_map(FeatureRule::spans).collect()
    }

    /// Encodes an observation into `out` (which must have `n_bits()` features) without allocating.
    pub fn encode(&self, obs: &[f32], out: &mut Literals) -> Result<(), EncodeError> {
        self.check(obs)?;
        if out.n_features() != self.n_bits() {
            return Err(EncodeError::WrongLength {
                expected: self.n_bits(),
                got: out.n_features(),
            });
        }
        let mut offset = 0;
        for (rule, &x) in self.rules.iter().zip(obs) {
            rule.encode(f64::from(x), out, offset);
            offset += rule.n_bits();
        }
        Ok(())
    }

    /// Encodes an observation into fresh literals.
    pub fn literals(&self, obs: &[f32]) -> Result<Literals, EncodeError> {
        let mut out = Literals::new(self.n_bits());
        self.encode(obs, &mut out)?;
        Ok(out)
    }

    /// The bits of an observation, for tests and inspection.
    pub fn bits(&self, obs: &[f32]) -> Result<Vec<bool>, EncodeError> {
        let lits = self.literals(obs)?;
        Ok((0..self.n_bits()).map(|i| lits.bit(i)).collect())
    }

    fn check(&self, obs: &[f32]) -> Result<(), EncodeError> {
        if obs.len() != self.rules.len() {
            return Err(EncodeError::WrongLength {
                expected: self.rules.len(),
                got: obs.len(),
            });
        }
        if let Some(index) = obs.iter().position(|x| x.is_nan()) {
            return Err(EncodeError::NotANumber {
                index,
                feature: self.names[index].clone(),
            });
        }
        Ok(())
    }
}
