//! Every input bit as the set of float32 values that set it: one or two half-open spans
//! `low ≤ x < high` of the feature, both ends float32, so that code and proofs can test a bit with
//! float comparisons alone and know exactly where it changes.
//!
//! The server reads an observation as float32 and encodes `f64::from(x)`; a bit's set is worked out
//! by searching the float32 line with the encoder's own arithmetic (clamping, bin arithmetic,
//! comparisons), never by re-deriving it, so a span is exact by construction. The search needs the
//! predicate it bisects to be monotone: every bit here is a conjunction of one rising and one falling
//! monotone condition on the clamped value, or a union of two such (the thesis's magnitude bins, one
//! on each side of zero).

use serde::Serialize;

use super::thesis::Algorithm;
use super::{FeatureRule, bin_edges};

/// The float32 values `x` with `low ≤ x < high`; an absent end is unbounded. Only finite values
/// are meant: the server refuses the others.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Span {
    /// The smallest value inside, or none for no lower bound.
    pub low: Option<f32>,
    /// The smallest value past the top, or none for no upper bound.
    pub high: Option<f32>,
}

impl Span {
    /// Every finite value.
    pub const ALL: Span = Span {
        low: None,
        high: None,
    };

    /// Whether `x` lies inside.
    pub fn contains(&self, x: f32) -> bool {
        self.low.is_none_or(|low| x >= low) && self.high.is_none_or(|high| x < high)
    }

    /// The values at which membership can change: its finite ends.
    pub fn ends(&self) -> impl Iterator<Item = f32> {
        self.low.into_iter().chain(self.high)
    }
}

/// A float32's place in the total order of finite float32 values (−0 just below +0).
fn key(x: f32) -> i64 {
    let bits = i64::from(x.to_bits() as i32);
    if bits < 0 {
        -(bits & 0x7fff_ffff) - 1
    } else {
        bits
    }
}

fn from_key(k: i64) -> f32 {
    let bits = if k < 0 { (-(k + 1)) | 0x8000_0000 } else { k };
    f32::from_bits(bits as u32)
}

/// The smallest finite float32 where `rises` holds, for a predicate that is false then true along
/// the float32 line; none when it holds nowhere.
fn first_where(rises: impl Fn(f32) -> bool) -> Option<f32> {
    let (mut lo, mut hi) = (key(-f32::MAX), key(f32::MAX));
    if !rises(from_key(hi)) {
        return None;
    }
    // Invariant: rises(hi); everything below lo is false.
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        if rises(from_key(mid)) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    Some(from_key(hi))
}

/// The values where `starts` holds and `stops` does not, for two rising predicates with `stops`
/// implying `starts`: one span, or none when it is empty.
pub fn span_between(starts: impl Fn(f32) -> bool, stops: impl Fn(f32) -> bool) -> Option<Span> {
    let low = first_where(&starts)?;
    let high = first_where(&stops);
    if high.is_some_and(|h| key(h) <= key(low)) {
        return None;
    }
    Some(Span {
        low: (low != -f32::MAX).then_some(low),
        high,
    })
}

impl FeatureRule {
    /// The value the rule encodes for `x`, clamped into its range as [`FeatureRule::encode`] does.
    fn clamped(&self, x: f32) -> f64 {
        let (lo, hi) = match self {
            FeatureRule::Thesis { lo, hi, .. }
            | FeatureRule::Onehot { lo, hi, .. }
            | FeatureRule::Thermometer { lo, hi, .. } => (*lo, *hi),
        };
        f64::from(x).clamp(lo, hi)
    }

    /// The values of this feature that set each of its bits, in bit order.
    pub(super) fn spans(&self) -> Vec<Vec<Span>> {
        let y = |x: f32| self.clamped(x);
        // The values whose clamped value lies in [a, b] (each end inclusive or not).
        let between = |a: f64, b: f64, b_inclusive: bool| {
            span_between(
                |x| y(x) >= a,
                |x| if b_inclusive { y(x) > b } else { y(x) >= b },
            )
        };
        let one = |s: Option<Span>| s.into_iter().collect::<Vec<_>>();
        let both = |s: Option<Span>, t: Option<Span>| s.into_iter().chain(t).collect::<Vec<_>>();
        match self {
            FeatureRule::Thermometer { thresholds, .. } => thresholds
                .iter()
                .map(|&t| one(between(t, f64::INFINITY, true)))
                .collect(),
            FeatureRule::Onehot { lo, hi, bins } => {
                let index = |x: f32| {
                    let index = (((y(x) - lo) / (hi - lo)) * *bins as f64) as usize;
                    index.min(bins - 1)
                };
                (0..*bins)
                    .map(|i| one(span_between(|x| index(x) >= i, |x| index(x) > i)))
                    .collect()
            }
            FeatureRule::Thesis {
                algorithm,
                lo,
                hi,
                bins,
            } => {
                // |y| in [a, b]: y in [a′, b] or y in [−b, −a′], a′ = max(a, 0) (|y| is never below 0).
                let magnitude_in = |a: f64, b: f64| {
                    let a = a.max(0.0);
                    both(between(a, b, true), between(-b, -a, true))
                };
                let sign = || one(between(f64::NEG_INFINITY, 0.0, false));
                let delta = (hi - lo) / *bins as f64;
                let mut out = Vec::new();
                match algorithm {
                    Algorithm::Unsigned | Algorithm::SignedBins => {
                        if *algorithm == Algorithm::SignedBins {
                            out.push(sign());
                        }
                        for i in 0..*bins {
                            let (a, b) = bin_edges(*lo, *hi, *bins, i);
                            out.push(magnitude_in(a, b));
                        }
                    }
                    Algorithm::GreaterThan => {
                        out.push(sign());
                        for i in 0..*bins {
                            out.push(magnitude_in(lo + i as f64 * delta, f64::INFINITY));
                        }
                    }
                    Algorithm::LessThan => {
                        for i in 0..*bins {
                            let t = lo + i as f64 * delta;
                            out.push(one(between(f64::NEG_INFINITY, t, true)));
                        }
                    }
                }
                out
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng, rngs::StdRng};

    use super::*;
    use crate::encode::{Encoder, EncoderConfig, RangeSpec};

    /// Every encoder kind, over CartPole's declared ranges and (for the quantile thermometer) a
    /// warm-up with repeated values.
    fn encoders() -> Vec<Encoder> {
        let spec = crate::env::spec("CartPole-v1").unwrap();
        let ranges = || RangeSpec::default();
        let configs = [
            EncoderConfig::ThesisUnsigned {
                bins: 5,
                ranges: ranges(),
            },
            EncoderConfig::ThesisSignedBins {
                bins: 4,
                ranges: ranges(),
            },
            EncoderConfig::ThesisGreaterThan {
                bins: 6,
                ranges: ranges(),
            },
            EncoderConfig::ThesisLessThan {
                bins: 3,
                ranges: ranges(),
            },
            EncoderConfig::Onehot {
                bins: 7,
                ranges: ranges(),
            },
            EncoderConfig::Thermometer {
                bins: 9,
                ranges: ranges(),
            },
            EncoderConfig::QuantileThermometer {
                bins: 8,
                warmup_steps: 100,
            },
        ];
        let warmup: Vec<Vec<f32>> = (0..100)
            .map(|i| {
                vec![
                    (i % 3) as f32 * 0.1,
                    i as f32 * 0.01 - 0.5,
                    0.0,
                    (i as f32).sin(),
                ]
            })
            .collect();
        configs
            .iter()
            .map(|c| Encoder::build(c, spec, &warmup).unwrap())
            .collect()
    }

    #[test]
    fn spans_set_exactly_the_bits_the_encoder_sets() {
        let mut rng = StdRng::seed_from_u64(7);
        for encoder in encoders() {
            let spans = encoder.bit_spans();
            assert_eq!(spans.len(), encoder.n_bits());
            // Each span's ends and their neighbours, zeros, range ends and random values.
            let mut probes: Vec<f32> = vec![0.0, -0.0, f32::MAX, -f32::MAX, 1e-45, -1e-45];
            for s in spans.iter().flatten() {
                for e in s.ends() {
                    probes.extend([e, e.next_up(), e.next_down()]);
                }
            }
            probes.extend((0..2000).map(|_| rng.random_range(-6.0f32..6.0)));
            for &x in &probes {
                for f in 0..4 {
                    let mut obs = [0.3f32; 4];
                    obs[f] = x;
                    let bits = encoder.bits(&obs).unwrap();
                    for (b, bit_spans) in spans.iter().enumerate() {
                        let feature = encoder.meanings()[b].feature;
                        let v = obs[feature];
                        let set = bit_spans.iter().any(|s| s.contains(v));
                        assert_eq!(
                            set,
                            bits[b],
                            "bit {b} ({}) at {v}: {bit_spans:?}",
                            encoder.meanings()[b].when_set
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn the_float32_order_is_walked_without_gaps() {
        for x in [
            -f32::MAX,
            -1.5,
            -f32::MIN_POSITIVE,
            -0.0,
            0.0,
            1e-45,
            2.0,
            f32::MAX,
        ] {
            assert_eq!(from_key(key(x)).to_bits(), x.to_bits());
        }
        assert_eq!(key(0.0), key(-0.0) + 1);
        assert_eq!(from_key(key(1.0) + 1), 1.0f32.next_up());
        assert_eq!(from_key(key(-1.0) + 1), (-1.0f32).next_up());
    }

    #[test]
    fn first_where_finds_the_exact_float32_past_a_threshold() {
        let t = 0.1f64; // not a float32: the answer is the float32 just above it
        let x = first_where(|x| f64::from(x) >= t).unwrap();
        assert!(f64::from(x) >= t && f64::from(x.next_down()) < t);
        assert_eq!(first_where(|_| true), Some(-f32::MAX));
        assert_eq!(first_where(|_| false), None);
        assert_eq!(first_where(|x| f64::from(x) >= 1e300), None);
    }

    #[test]
    fn an_empty_span_is_none() {
        assert_eq!(span_between(|x| x >= 1.0, |x| x >= 1.0), None);
        assert_eq!(
            span_between(|x| x >= 1.0, |x| x >= 2.0),
            Some(Span {
                low: Some(1.0),
                high: Some(2.0)
            })
        );
        assert_eq!(span_between(|_| true, |_| false), Some(Span::ALL));
    }
}
