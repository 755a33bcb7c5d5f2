//! The thesis's four binarizers (Appendix B, Algorithms 3–6), exactly as written, applied to a value
//! already clamped into [range_min, range_max]:
//!
//! * Algorithm 3, unsigned binning: bit i = [lo_i ≤ |x| ≤ hi_i], lo_i = min + i·δ, hi_i = min + (i+1)·δ,
//!   δ = (max − min)/bins. Both ends closed, so a value on an interior edge sets two bits.
//! * Algorithm 4, binning with a sign bit: bit 0 = [x < 0], then the bins of Algorithm 3 on |x|.
//! * Algorithm 5, greater-than with a sign bit: bit 0 = [x < 0], bit i = [|x| ≥ min + (i−1)·δ].
//! * Algorithm 6, less-than: bit i = [x ≤ min + i·δ], i = 0 … bins−1.

use serde::{Deserialize, Serialize};

use super::{EncoderConfig, bin_edges, fmt};

/// Which of the four algorithms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algorithm {
    /// Algorithm 3.
    Unsigned,
    /// Algorithm 4.
    SignedBins,
    /// Algorithm 5.
    GreaterThan,
    /// Algorithm 6.
    LessThan,
}

impl Algorithm {
    /// The algorithm behind a thesis encoder configuration.
    pub fn of(config: &EncoderConfig) -> Option<Self> {
        match config {
            EncoderConfig::ThesisUnsigned { .. } => Some(Algorithm::Unsigned),
            EncoderConfig::ThesisSignedBins { .. } => Some(Algorithm::SignedBins),
            EncoderConfig::ThesisGreaterThan { .. } => Some(Algorithm::GreaterThan),
            EncoderConfig::ThesisLessThan { .. } => Some(Algorithm::LessThan),
            _ => None,
        }
    }

    /// Bits per feature.
    pub fn n_bits(self, bins: usize) -> usize {
        match self {
            Algorithm::Unsigned | Algorithm::LessThan => bins,
            Algorithm::SignedBins | Algorithm::GreaterThan => bins + 1,
        }
    }

    /// Calls `bit(i, value)` for every bit of `x`.
    pub fn encode(self, x: f64, lo: f64, hi: f64, bins: usize, bit: &mut dyn FnMut(usize, bool)) {
        let delta = (hi - lo) / bins as f64;
        match self {
            Algorithm::Unsigned => (0..bins).for_each(|i| {
                let (a, b) = bin_edges(lo, hi, bins, i);
                bit(i, a <= x.abs() && x.abs() <= b)
            }),
            Algorithm::SignedBins => {
                bit(0, x < 0.0);
                (0..bins).for_each(|i| {
                    let (a, b) = bin_edges(lo, hi, bins, i);
                    bit(i + 1, a <= x.abs() && x.abs() <= b)
                })
            }
            Algorithm::GreaterThan => {
                bit(0, x < 0.0);
                (0..bins).for_each(|i| bit(i + 1, x.abs() >= lo + i as f64 * delta))
            }
            Algorithm::LessThan => (0..bins).for_each(|i| bit(i, x <= lo + i as f64 * delta)),
        }
    }

    /// (when set, when clear) descriptions of every bit.
    pub fn meanings(self, name: &str, lo: f64, hi: f64, bins: usize) -> Vec<(String, String)> {
        let delta = (hi - lo) / bins as f64;
        let magnitude_bins = |out: &mut Vec<(String, String)>| {
            for i in 0..bins {
                let (a, b) = bin_edges(lo, hi, bins, i);
                let set = format!("|{name}| in [{}, {}]", fmt(a), fmt(b));
                out.push((set.clone(), format!("NOT {set}")));
            }
        };
        let sign = (format!("{name} < 0"), format!("{name} ≥ 0"));
        let mut out = Vec::new();
        match self {
            Algorithm::Unsigned => magnitude_bins(&mut out),
            Algorithm::SignedBins => {
                out.push(sign);
                magnitude_bins(&mut out);
            }
            Algorithm::GreaterThan => {
                out.push(sign);
                for i in 0..bins {
                    let t = fmt(lo + i as f64 * delta);
                    out.push((format!("|{name}| ≥ {t}"), format!("|{name}| < {t}")));
                }
            }
            Algorithm::LessThan => {
                for i in 0..bins {
                    let t = fmt(lo + i as f64 * delta);
                    out.push((format!("{name} ≤ {t}"), format!("{name} > {t}")));
                }
            }
        }
        out
    }
}
