//! Packed literals: for o input bits, 2·o literals (x₀ … x_{o−1}, then ¬x₀ … ¬x_{o−1}) in u64 words.
//!
//! Padding bits past the last literal are always 0, so word-wise operations never see them as true.

use serde::{Deserialize, Serialize};

/// Number of u64 words that hold `2 · n_features` literals.
pub fn words_for(n_features: usize) -> usize {
    (2 * n_features).div_ceil(64)
}

/// The mask of real (non-padding) literal bits in word `k` of `words_for(n_features)` words.
pub fn valid_mask(n_features: usize, k: usize) -> u64 {
    let n_literals = 2 * n_features;
    let start = 64 * k;
    match n_literals.saturating_sub(start) {
        0 => 0,
        n if n >= 64 => u64::MAX,
        n => (1u64 << n) - 1,
    }
}

/// One input as packed literals, reusable without allocation via [`Literals::fill`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Literals {
    n_features: usize,
    words: Vec<u64>,
}

impl Literals {
    /// All-zero input bits (every negated literal true) for `n_features` bits.
    pub fn new(n_features: usize) -> Self {
        let mut lits = Self {
            n_features,
            words: vec![0; words_for(n_features)],
        };
        lits.fill(|_| false);
        lits
    }

    /// Literals for the given input bits.
    pub fn from_bits(bits: &[bool]) -> Self {
        let mut lits = Self::new(bits.len());
        lits.fill(|i| bits[i]);
        lits
    }

    /// Overwrites the input with `bit(i)` for every feature i, in place.
    pub fn fill(&mut self, mut bit: impl FnMut(usize) -> bool) {
        self.words.fill(0);
        let o = self.n_features;
        for i in 0..o {
            let literal = if bit(i) { i } else { o + i };
            self.words[literal / 64] |= 1 << (literal % 64);
        }
    }

    /// Sets input bit `i` to `value` (and its negated literal to the opposite).
    #[inline]
    pub fn assign(&mut self, i: usize, value: bool) {
        let (set, clear) = if value {
            (i, self.n_features + i)
        } else {
            (self.n_features + i, i)
        };
        self.words[set / 64] |= 1 << (set % 64);
        self.words[clear / 64] &= !(1 << (clear % 64));
    }

    /// Sets input bits `start..start + len` to `value` and their negations to its opposite, a word
    /// at a time ([`Literals::assign`] for each bit, faster).
    pub fn assign_range(&mut self, start: usize, len: usize, value: bool) {
        let (set, clear) = if value {
            (start, self.n_features + start)
        } else {
            (self.n_features + start, start)
        };
        fill(&mut self.words, set, len, true);
        fill(&mut self.words, clear, len, false);
    }

    /// Number of input bits (half the number of literals).
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// The packed literal words.
    pub fn words(&self) -> &[u64] {
        &self.words
    }

    /// Whether literal `l` (in `0..2·n_features`) is true.
    pub fn literal(&self, l: usize) -> bool {
        self.words[l / 64] >> (l % 64) & 1 == 1
    }

    /// Whether input bit `i` is set.
    pub fn bit(&self, i: usize) -> bool {
        self.literal(i)
    }
}

/// Sets (`one`) or clears bits `start..start + len` of `words`, a word at a time.
fn fill(words: &mut [u64], start: usize, len: usize, one: bool) {
    let end = start + len;
    let mut i = start;
    while i < end {
        let shift = i % 64;
        let n = (64 - shift).min(end - i);
        let mask = if n == 64 {
            u64::MAX
        } else {
            ((1u64 << n) - 1) << shift
        };
        if one {
            words[i / 64] |= mask;
        } else {
            words[i / 64] &= !mask;
        }
        i += n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negations_follow_the_positive_literals() {
        let lits = Literals::from_bits(&[true, false, true]);
        assert_eq!(lits.words(), &[0b01_0101]);
        assert!(lits.bit(0) && !lits.bit(1) && lits.bit(2));
        assert!(!lits.literal(3) && lits.literal(4) && !lits.literal(5));
    }

    #[test]
    fn a_range_is_assigned_as_its_bits_one_by_one() {
        let n = 150;
        for (start, len, value) in [(0, 0, true), (3, 70, true), (60, 90, false), (64, 64, true)] {
            let initial: Vec<bool> = (0..n).map(|i| i % 5 < 2).collect();
            let mut by_range = Literals::from_bits(&initial);
            let mut by_bit = by_range.clone();
            by_range.assign_range(start, len, value);
            (start..start + len).for_each(|i| by_bit.assign(i, value));
            assert_eq!(
                by_range.words(),
                by_bit.words(),
                "{start}..+{len} = {value}"
            );
        }
    }

    #[test]
    fn padding_stays_zero_across_words() {
        let bits: Vec<bool> = (0..40).map(|i| i % 3 == 0).collect();
        let lits = Literals::from_bits(&bits);
        assert_eq!(lits.words().len(), 2);
        assert_eq!(lits.words()[1] & !valid_mask(40, 1), 0);
        let ones: u32 = lits.words().iter().map(|w| w.count_ones()).sum();
        assert_eq!(ones, 40, "exactly one of x and ¬x per feature");
        assert_eq!(valid_mask(40, 0), u64::MAX);
        assert_eq!(valid_mask(40, 1), (1 << 16) - 1);
        assert_eq!(valid_mask(32, 1), 0);
    }
}
