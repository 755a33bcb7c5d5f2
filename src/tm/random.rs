//! The random draws Tsetlin-machine feedback needs, made cheaply.
//!
//! * [`select_clauses`] picks each clause independently with probability p by sampling the gaps between
//!   picked clauses from a geometric distribution: one draw per picked clause, not one per clause.
//! * [`BernoulliWords`] fills whole 64-bit words with independent bits that are 1 with probability p
//!   (1/s for the literal masks of Type I feedback), from the binary expansion of p: one 64-bit draw per
//!   expansion digit instead of one draw per literal.

use rand::{Rng, RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

/// The generator every machine owns: fast, small, seedable and serializable for checkpoints.
pub type TmRng = rand_xoshiro::Xoshiro256PlusPlus;

/// A machine's two random streams: one picks the clauses that get feedback, the other draws literal
/// masks, so that both can be used inside one pass over the clauses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Streams {
    /// Draws clause selections.
    pub clauses: TmRng,
    /// Draws the 1/s literal masks.
    pub literals: TmRng,
}

impl Streams {
    /// Both streams from one seed.
    pub fn new(seed: u64) -> Self {
        Self {
            clauses: TmRng::seed_from_u64(seed),
            literals: TmRng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15),
        }
    }
}

/// Calls `visit` with the index of every clause in `0..n` chosen independently with probability `p`.
pub fn select_clauses(rng: &mut TmRng, n: usize, p: f64, mut visit: impl FnMut(usize)) {
    if p >= 1.0 {
        (0..n).for_each(visit);
        return;
    }
    if p <= 0.0 || p.is_nan() {
        return;
    }
    // Gap to the next chosen index ~ Geometric(p): floor(ln U / ln(1 - p)), U in (0, 1].
    let log_q = (-p).ln_1p();
    let mut next = 0usize;
    loop {
        let u: f64 = 1.0 - rng.random::<f64>();
        let gap = (u.ln() / log_q).floor();
        if gap >= (n - next) as f64 {
            return;
        }
        next += gap as usize;
        visit(next);
        next += 1;
        if next >= n {
            return;
        }
    }
}

/// Number of binary digits of p that [`BernoulliWords`] uses: p is rounded to a multiple of 2⁻¹⁶.
const PRECISION_BITS: u32 = 16;

/// A generator of 64-bit words whose bits are independently 1 with probability p.
///
/// p is rounded to the nearest multiple of 2⁻¹⁶ (an error below 8·10⁻⁶), then each word is built by
/// walking p's binary expansion from its last 1-digit upwards: a 1-digit ORs in a fresh random word, a
/// 0-digit ANDs one in. After the walk every bit is 1 with exactly the rounded probability.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BernoulliWords {
    /// p · 2¹⁶, rounded; 0 means never and 2¹⁶ means always.
    scaled: u32,
}

impl BernoulliWords {
    /// A generator for probability `p` (clamped to [0, 1]).
    pub fn new(p: f64) -> Self {
        let scaled = (p.clamp(0.0, 1.0) * f64::from(1u32 << PRECISION_BITS)).round() as u32;
        Self { scaled }
    }

    /// The probability actually used, after rounding.
    pub fn probability(&self) -> f64 {
        f64::from(self.scaled) / f64::from(1u32 << PRECISION_BITS)
    }

    /// One word of independent Bernoulli(p) bits.
    #[inline]
    pub fn word(&self, rng: &mut TmRng) -> u64 {
        if self.scaled == 0 {
            return 0;
        }
        if self.scaled >= 1 << PRECISION_BITS {
            return u64::MAX;
        }
        // Digits of p = 0.d1 d2 … d16: digit i (1-based) is bit (16 - i) of `scaled`. Start at the
        // lowest set digit, which contributes the first random word.
        let lowest = self.scaled.trailing_zeros();
        let mut word = rng.next_u64();
        for bit in (lowest + 1)..PRECISION_BITS {
            word = if self.scaled >> bit & 1 == 1 {
                word | rng.next_u64()
            } else {
                word & rng.next_u64()
            };
        }
        word
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selected_fraction_matches_probability() {
        let mut rng = TmRng::seed_from_u64(1);
        for p in [0.001, 0.05, 0.3, 0.9] {
            let mut count = 0usize;
            let n = 200_000;
            select_clauses(&mut rng, n, p, |_| count += 1);
            let expected = p * n as f64;
            let sd = (n as f64 * p * (1.0 - p)).sqrt();
            assert!(
                (count as f64 - expected).abs() < 5.0 * sd,
                "p {p}: {count} vs {expected}"
            );
        }
    }

    #[test]
    fn selection_visits_increasing_indices_in_range() {
        let mut rng = TmRng::seed_from_u64(2);
        let mut seen = Vec::new();
        select_clauses(&mut rng, 50, 0.5, |j| seen.push(j));
        assert!(seen.windows(2).all(|w| w[0] < w[1]));
        assert!(seen.iter().all(|&j| j < 50));
        let mut all = Vec::new();
        select_clauses(&mut rng, 7, 1.0, |j| all.push(j));
        assert_eq!(all, (0..7).collect::<Vec<_>>());
        select_clauses(&mut rng, 7, 0.0, |_| panic!("p = 0 selects nothing"));
    }

    #[test]
    fn bernoulli_words_have_the_right_density() {
        let mut rng = TmRng::seed_from_u64(3);
        for p in [0.2, 0.5, 1.0 / 3.9, 0.01] {
            let bern = BernoulliWords::new(p);
            let words = 20_000;
            let ones: u32 = (0..words).map(|_| bern.word(&mut rng).count_ones()).sum();
            let n = 64.0 * words as f64;
            let q = bern.probability();
            let sd = (n * q * (1.0 - q)).sqrt();
            assert!(
                (f64::from(ones) - n * q).abs() < 5.0 * sd,
                "p {p}: {ones} of {n}"
            );
            assert!((q - p).abs() < 1e-5);
        }
        assert_eq!(BernoulliWords::new(0.0).word(&mut rng), 0);
        assert_eq!(BernoulliWords::new(1.0).word(&mut rng), u64::MAX);
    }
}
