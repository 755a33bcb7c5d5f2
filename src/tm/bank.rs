//! The clause bank: every clause's Tsetlin automata, stored bit-sliced, with include masks in step.
//!
//! Automaton states run over `0..2^b` (b = `state_bits`, so 2N = 2^b states and N = 2^(b−1)). A state
//! below N means *exclude*, N or above *include*; all automata start at N − 1, excluding and one step
//! from including (in the 1-based numbering of the literature: state N of 2N).
//!
//! The states of the 64 automata of one literal word are stored as b bit planes (plane i holds bit i of
//! each state), so one increment or decrement of any subset of those 64 automata is a ripple-carry over
//! b words. The top plane *is* the include mask; a copy of it (`include`) is kept in step after every
//! change so that evaluation streams through one small array: a clause is true when
//! `include & !literals == 0` in every word. That copy is laid out in blocks of [`LANES`] clauses,
//! word-major inside a block (`[block][word][lane]`), so evaluating a block is the same few operations on
//! eight independent lanes, which the compiler turns into vector instructions.

use serde::{Deserialize, Serialize};

use super::literals::{valid_mask, words_for};

/// A bank of clauses over `2 · n_features` literals.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "BankData", into = "BankData")]
pub struct ClauseBank {
    n_clauses: usize,
    n_features: usize,
    /// Literal words per clause.
    words: usize,
    /// Bits per automaton state.
    state_bits: u32,
    /// Bit planes, indexed `[clause][word][plane]`.
    planes: Vec<u64>,
    /// Include masks (the top plane), indexed `[block][word]`, one lane per clause of the block;
    /// lanes past the last clause stay 0.
    include: Vec<[u64; LANES]>,
}

/// Clauses per evaluation block.
pub const LANES: usize = 8;

/// A clause-evaluation kernel: one block loop, compiled for an instruction set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// Plain Rust, for any CPU.
    Portable,
    /// Compiled with AVX2 (x86-64).
    Avx2,
    /// Compiled with AVX-512F (x86-64).
    Avx512,
}

impl Kernel {
    /// Whether this CPU can run the kernel.
    pub fn is_supported(self) -> bool {
        match self {
            Kernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The kernels this CPU can run.
    pub fn supported() -> Vec<Kernel> {
        [Kernel::Portable, Kernel::Avx2, Kernel::Avx512]
            .into_iter()
            .filter(|k| k.is_supported())
            .collect()
    }

    /// The fastest kernel this CPU can run.
    pub fn best() -> Kernel {
        if Kernel::Avx512.is_supported() {
            Kernel::Avx512
        } else if Kernel::Avx2.is_supported() {
            Kernel::Avx2
        } else {
            Kernel::Portable
        }
    }
}

/// Number of evaluation blocks for `n_clauses` clauses.
pub fn blocks_for(n_clauses: usize) -> usize {
    n_clauses.div_ceil(LANES)
}

/// The serialized form: the planes alone (the include masks are derived from them).
#[derive(Serialize, Deserialize)]
struct BankData {
    n_clauses: usize,
    n_features: usize,
    state_bits: u32,
    #[serde(with = "super::packed")]
    planes: Vec<u64>,
}

impl TryFrom<BankData> for ClauseBank {
    type Error = String;

    fn try_from(data: BankData) -> Result<Self, String> {
        if !(1..=16).contains(&data.state_bits) {
            return Err(format!("state_bits {} is not in 1..=16", data.state_bits));
        }
        let words = words_for(data.n_features);
        let expected = data
            .n_clauses
            .checked_mul(words)
            .and_then(|n| n.checked_mul(data.state_bits as usize))
            .ok_or("clause bank dimensions overflow")?;
        if data.planes.len() != expected {
            return Err(format!(
                "clause bank has {} state words, expected {expected}",
                data.planes.len()
            ));
        }
        let mut bank = ClauseBank {
            n_clauses: data.n_clauses,
            n_features: data.n_features,
            words,
            state_bits: data.state_bits,
            planes: data.planes,
            include: vec![[0; LANES]; blocks_for(data.n_clauses) * words],
        };
        for j in 0..bank.n_clauses {
            for k in 0..words {
                bank.sync_include(j, k);
            }
        }
        Ok(bank)
    }
}

impl From<ClauseBank> for BankData {
    fn from(bank: ClauseBank) -> Self {
        BankData {
            n_clauses: bank.n_clauses,
            n_features: bank.n_features,
            state_bits: bank.state_bits,
            planes: bank.planes,
        }
    }
}

impl ClauseBank {
    /// A bank with every automaton at N − 1 (exclude). `state_bits` must be in `1..=16`.
    pub fn new(n_clauses: usize, n_features: usize, state_bits: u32) -> Self {
        assert!(
            (1..=16).contains(&state_bits),
            "state_bits must be in 1..=16"
        );
        let words = words_for(n_features);
        let b = state_bits as usize;
        let mut planes = vec![0u64; n_clauses * words * b];
        for cell in planes.chunks_exact_mut(b) {
            // N − 1 = 0b0111…1: every plane but the top one set.
            cell[..b - 1].fill(u64::MAX);
        }
        Self {
            n_clauses,
            n_features,
            words,
            state_bits,
            planes,
            include: vec![[0; LANES]; blocks_for(n_clauses) * words],
        }
    }

    /// A bank of the chosen clauses of this one, in the given order, their automata as they are (a
    /// pruned machine keeps its clauses' learning state). Every index must be below `n_clauses`.
    pub fn select(&self, clauses: &[usize]) -> ClauseBank {
        let cell = self.words * self.state_bits as usize;
        let mut planes = Vec::with_capacity(clauses.len() * cell);
        for &j in clauses {
            planes.extend_from_slice(&self.planes[j * cell..(j + 1) * cell]);
        }
        ClauseBank::try_from(BankData {
            n_clauses: clauses.len(),
            n_features: self.n_features,
            state_bits: self.state_bits,
            planes,
        })
        .expect("a selection of a valid bank is valid")
    }

    /// The clauses of several banks one after another, their automata as they are (the pooling of
    /// snapshots of one machine); `None` when the banks differ in input bits or state bits, or
    /// there are none.
    pub fn concat(banks: &[&ClauseBank]) -> Option<ClauseBank> {
        let first = banks.first()?;
        if banks
            .iter()
            .any(|b| b.n_features != first.n_features || b.state_bits != first.state_bits)
        {
            return None;
        }
        let cell = first.words * first.state_bits as usize;
        let mut planes = Vec::with_capacity(banks.iter().map(|b| b.n_clauses * cell).sum());
        for bank in banks {
            planes.extend_from_slice(&bank.planes[..bank.n_clauses * cell]);
        }
        ClauseBank::try_from(BankData {
            n_clauses: banks.iter().map(|b| b.n_clauses).sum(),
            n_features: first.n_features,
            state_bits: first.state_bits,
            planes,
        })
        .ok()
    }

    /// Number of clauses.
    pub fn n_clauses(&self) -> usize {
        self.n_clauses
    }

    /// Number of input bits (literals are twice as many).
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Literal words per clause.
    pub fn words(&self) -> usize {
        self.words
    }

    /// Number of automaton states, 2N.
    pub fn n_states(&self) -> u32 {
        1 << self.state_bits
    }

    /// Word `k` of clause `j`'s include mask.
    #[inline]
    pub fn include_word(&self, j: usize, k: usize) -> u64 {
        self.include[(j / LANES) * self.words + k][j % LANES]
    }

    /// Evaluates every clause on one input and calls `visit(block, masks)` for every block of
    /// [`LANES`] clauses in order: `masks[i]` is `u64::MAX` when clause `LANES·block + i` fires and 0
    /// otherwise (always 0 past the last clause). `learning` makes empty clauses fire. The kernel is
    /// compiled for AVX-512 and AVX2 as well and the best one the CPU has is picked at run time, so a
    /// block is one or two vector operations per literal word.
    #[inline]
    pub fn for_each_block(
        &self,
        literals: &[u64],
        learning: bool,
        visit: impl FnMut(usize, &[u64; LANES]),
    ) {
        self.for_each_block_with(Kernel::best(), literals, learning, visit)
    }

    /// [`Self::for_each_block`] on a chosen kernel (the portable one when the CPU lacks it); every
    /// kernel gives the same masks, which a test checks.
    #[inline]
    pub fn for_each_block_with(
        &self,
        kernel: Kernel,
        literals: &[u64],
        learning: bool,
        visit: impl FnMut(usize, &[u64; LANES]),
    ) {
        #[cfg(target_arch = "x86_64")]
        if kernel == Kernel::Avx512 && Kernel::Avx512.is_supported() {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { self.blocks_avx512(literals, learning, visit) };
        }
        #[cfg(target_arch = "x86_64")]
        if kernel == Kernel::Avx2 && Kernel::Avx2.is_supported() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { self.blocks_avx2(literals, learning, visit) };
        }
        self.blocks_portable(literals, learning, visit)
    }

    /// [`Self::for_each_block`] compiled with AVX-512F: one block of eight lanes is one vector.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn blocks_avx512(
        &self,
        literals: &[u64],
        learning: bool,
        visit: impl FnMut(usize, &[u64; LANES]),
    ) {
        self.blocks_portable(literals, learning, visit)
    }

    /// [`Self::for_each_block`] compiled with AVX2: one block is two vectors.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn blocks_avx2(
        &self,
        literals: &[u64],
        learning: bool,
        visit: impl FnMut(usize, &[u64; LANES]),
    ) {
        self.blocks_portable(literals, learning, visit)
    }

    #[inline(always)]
    fn blocks_portable(
        &self,
        literals: &[u64],
        learning: bool,
        visit: impl FnMut(usize, &[u64; LANES]),
    ) {
        match self.words {
            1 => self.blocks_fixed::<1>(literals, learning, visit),
            2 => self.blocks_fixed::<2>(literals, learning, visit),
            3 => self.blocks_fixed::<3>(literals, learning, visit),
            4 => self.blocks_fixed::<4>(literals, learning, visit),
            _ => self.blocks_any(literals, learning, visit),
        }
    }

    /// The block loop for a word count known at compile time (fully unrolled word loop).
    #[inline(always)]
    fn blocks_fixed<const W: usize>(
        &self,
        literals: &[u64],
        learning: bool,
        mut visit: impl FnMut(usize, &[u64; LANES]),
    ) {
        let mut negated = [0u64; W];
        for k in 0..W {
            negated[k] = !literals[k];
        }
        let tail = self.tail_mask();
        let last = blocks_for(self.n_clauses) - 1;
        for (b, block) in self.include.chunks_exact(W).enumerate() {
            let mut miss = [0u64; LANES];
            let mut any = [0u64; LANES];
            for k in 0..W {
                for i in 0..LANES {
                    any[i] |= block[k][i];
                    miss[i] |= block[k][i] & negated[k];
                }
            }
            let masks = fire_masks(&miss, &any, learning, b == last, &tail);
            visit(b, &masks);
        }
    }

    /// The block loop for any word count.
    fn blocks_any(
        &self,
        literals: &[u64],
        learning: bool,
        mut visit: impl FnMut(usize, &[u64; LANES]),
    ) {
        let tail = self.tail_mask();
        let last = blocks_for(self.n_clauses) - 1;
        for (b, block) in self.include.chunks_exact(self.words).enumerate() {
            let mut miss = [0u64; LANES];
            let mut any = [0u64; LANES];
            for (lanes, &lit) in block.iter().zip(literals) {
                for i in 0..LANES {
                    any[i] |= lanes[i];
                    miss[i] |= lanes[i] & !lit;
                }
            }
            let masks = fire_masks(&miss, &any, learning, b == last, &tail);
            visit(b, &masks);
        }
    }

    /// All-ones for the lanes of the last block that hold real clauses, zero for padding lanes.
    fn tail_mask(&self) -> [u64; LANES] {
        let real = self.n_clauses - LANES * (blocks_for(self.n_clauses) - 1);
        std::array::from_fn(|i| if i < real { u64::MAX } else { 0 })
    }

    /// Clause output while learning: true when every included literal is true; an empty clause is true.
    #[inline]
    pub fn fires_learning(&self, j: usize, literals: &[u64]) -> bool {
        (0..self.words).all(|k| self.include_word(j, k) & !literals[k] == 0)
    }

    /// Clause output when predicting: as while learning, but an empty clause is false.
    #[inline]
    pub fn fires_predicting(&self, j: usize, literals: &[u64]) -> bool {
        self.fires_learning(j, literals) && self.included_count(j) > 0
    }

    /// Number of literals clause `j` includes.
    pub fn included_count(&self, j: usize) -> u32 {
        (0..self.words)
            .map(|k| self.include_word(j, k).count_ones())
            .sum()
    }

    /// The indices of the literals clause `j` includes, in increasing order.
    pub fn included_literals(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        (0..self.words).flat_map(move |k| BitIter(self.include_word(j, k)).map(move |b| 64 * k + b))
    }

    /// How many automata hold a different state in `other`, a bank of the same shape (`None` when
    /// the shapes differ).
    pub fn changed_automata(&self, other: &ClauseBank) -> Option<usize> {
        let same_shape = self.n_clauses == other.n_clauses
            && self.n_features == other.n_features
            && self.state_bits == other.state_bits;
        if !same_shape {
            return None;
        }
        let mut changed = 0;
        for j in 0..self.n_clauses {
            for k in 0..self.words {
                let (a, b) = (self.cell(j, k), other.cell(j, k));
                let moved = a.iter().zip(b).fold(0, |acc, (x, y)| acc | (x ^ y));
                changed += (moved & valid_mask(self.n_features, k)).count_ones() as usize;
            }
        }
        Some(changed)
    }

    /// The state of the automaton of clause `j` for literal `l`.
    pub fn state(&self, j: usize, l: usize) -> u32 {
        let cell = self.cell(j, l / 64);
        let bit = l % 64;
        (0..self.state_bits as usize).fold(0, |acc, i| acc | (((cell[i] >> bit) & 1) as u32) << i)
    }

    /// Sets the automaton of clause `j` for literal `l` to `state` (clamped to the valid range); used to
    /// build machines by hand, e.g. in tests and imports.
    pub fn set_state(&mut self, j: usize, l: usize, state: u32) {
        let state = state.min(self.n_states() - 1);
        let (k, bit) = (l / 64, l % 64);
        let cell = self.cell_mut(j, k);
        for (i, plane) in cell.iter_mut().enumerate() {
            if state >> i & 1 == 1 {
                *plane |= 1 << bit;
            } else {
                *plane &= !(1 << bit);
            }
        }
        self.sync_include(j, k);
    }

    /// Adds one to the states of clause `j`'s automata selected by `mask` in word `k` (saturating).
    #[inline]
    pub fn increment(&mut self, j: usize, k: usize, mask: u64) {
        let mask = mask & valid_mask(self.n_features, k);
        if mask == 0 {
            return;
        }
        let cell = self.cell_mut(j, k);
        let mut carry = mask;
        for plane in cell.iter_mut() {
            let next = *plane & carry;
            *plane ^= carry;
            carry = next;
            if carry == 0 {
                break;
            }
        }
        if carry != 0 {
            // These were at the top state and wrapped to 0: put them back at the top.
            cell.iter_mut().for_each(|plane| *plane |= carry);
        }
        self.sync_include(j, k);
    }

    /// Subtracts one from the states of clause `j`'s automata selected by `mask` in word `k` (saturating).
    #[inline]
    pub fn decrement(&mut self, j: usize, k: usize, mask: u64) {
        let mask = mask & valid_mask(self.n_features, k);
        if mask == 0 {
            return;
        }
        let cell = self.cell_mut(j, k);
        let mut borrow = mask;
        for plane in cell.iter_mut() {
            let next = !*plane & borrow;
            *plane ^= borrow;
            borrow = next;
            if borrow == 0 {
                break;
            }
        }
        if borrow != 0 {
            // These were at state 0 and wrapped to the top: put them back at 0.
            cell.iter_mut().for_each(|plane| *plane &= !borrow);
        }
        self.sync_include(j, k);
    }

    fn cell(&self, j: usize, k: usize) -> &[u64] {
        let b = self.state_bits as usize;
        let start = (j * self.words + k) * b;
        &self.planes[start..start + b]
    }

    fn cell_mut(&mut self, j: usize, k: usize) -> &mut [u64] {
        let b = self.state_bits as usize;
        let start = (j * self.words + k) * b;
        &mut self.planes[start..start + b]
    }

    fn sync_include(&mut self, j: usize, k: usize) {
        let top = self.cell(j, k)[self.state_bits as usize - 1];
        self.include[(j / LANES) * self.words + k][j % LANES] =
            top & valid_mask(self.n_features, k);
    }
}

/// 1 where `x != 0`, 0 where `x == 0`, without a comparison (so it vectorises on any SIMD width).
#[inline(always)]
fn nonzero(x: u64) -> u64 {
    (x | x.wrapping_neg()) >> 63
}

/// Per input and lane: all-ones when no included literal is false and (while learning, or when the
/// clause is non-empty), else zero; padding lanes of the last block are cleared with `tail`.
#[inline(always)]
fn fire_masks(
    miss: &[u64; LANES],
    any: &[u64; LANES],
    learning: bool,
    is_last: bool,
    tail: &[u64; LANES],
) -> [u64; LANES] {
    let learning = u64::from(learning);
    let keep: [u64; LANES] = if is_last { *tail } else { [u64::MAX; LANES] };
    let mut masks = [0u64; LANES];
    for i in 0..LANES {
        let fires = (nonzero(miss[i]) ^ 1) & (learning | nonzero(any[i]));
        masks[i] = fires.wrapping_neg() & keep[i];
    }
    masks
}

/// Iterates the positions of the set bits of a word, lowest first.
pub struct BitIter(pub u64);

impl Iterator for BitIter {
    type Item = usize;

    #[inline]
    fn next(&mut self) -> Option<usize> {
        if self.0 == 0 {
            return None;
        }
        let bit = self.0.trailing_zeros() as usize;
        self.0 &= self.0 - 1;
        Some(bit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn automata_start_one_step_below_include() {
        let bank = ClauseBank::new(3, 5, 8);
        assert_eq!(bank.state(2, 9), 127);
        assert!((0..3).all(|j| bank.included_count(j) == 0));
    }

    #[test]
    fn changed_automata_counts_every_state_that_moved_and_only_those() {
        let before = ClauseBank::new(3, 40, 8);
        let mut after = before.clone();
        assert_eq!(before.changed_automata(&after), Some(0));
        after.increment(0, 0, 0b101);
        after.decrement(2, 1, 1 << 3);
        after.set_state(1, 70, 127); // set to the state it already has: no change
        assert_eq!(before.changed_automata(&after), Some(3));
        // Moving a state away and back again leaves nothing changed.
        after.decrement(0, 0, 0b101);
        assert_eq!(before.changed_automata(&after), Some(1));
        assert_eq!(before.changed_automata(&ClauseBank::new(4, 40, 8)), None);
    }

    #[test]
    fn increment_and_decrement_saturate_and_track_include() {
        let mut bank = ClauseBank::new(1, 40, 3);
        bank.increment(0, 0, 1 << 5);
        assert_eq!(bank.state(0, 5), 4);
        assert_eq!(bank.included_literals(0).collect::<Vec<_>>(), vec![5]);
        for _ in 0..10 {
            bank.increment(0, 0, 1 << 5);
        }
        assert_eq!(bank.state(0, 5), 7);
        for _ in 0..10 {
            bank.decrement(0, 0, 1 << 5);
        }
        assert_eq!(bank.state(0, 5), 0);
        assert_eq!(bank.included_count(0), 0);
        // Padding literals (80..128) never move.
        bank.increment(0, 1, u64::MAX);
        assert_eq!(bank.included_count(0), 16);
        assert_eq!(bank.state(0, 100), 3);
    }

    #[test]
    fn decrement_leaves_padding_automata_alone() {
        let mut bank = ClauseBank::new(1, 40, 3);
        bank.decrement(0, 1, u64::MAX);
        assert_eq!(bank.state(0, 79), 2, "a real literal moves");
        assert_eq!(bank.state(0, 100), 3, "a padding literal does not");
    }

    #[test]
    fn every_supported_kernel_gives_the_portable_masks() {
        use crate::tm::random::TmRng;
        use rand::{Rng, SeedableRng};
        let kernels = Kernel::supported();
        assert!(kernels.contains(&Kernel::Portable) && kernels.contains(&Kernel::best()));
        let mut rng = TmRng::seed_from_u64(11);
        for (n_clauses, n_features) in [(1, 1), (7, 3), (8, 32), (61, 40), (130, 100), (33, 300)] {
            let mut bank = ClauseBank::new(n_clauses, n_features, 4);
            for j in 0..n_clauses {
                for l in 0..2 * n_features {
                    // Sparse includes, so that clauses fire on some inputs.
                    let state = if rng.random::<f64>() < 0.03 { 12 } else { 3 };
                    bank.set_state(j, l, state);
                }
            }
            for _ in 0..20 {
                let bits: Vec<bool> = (0..n_features).map(|_| rng.random()).collect();
                let input = crate::tm::Literals::from_bits(&bits);
                for learning in [false, true] {
                    let masks_of = |kernel| {
                        let mut all = Vec::new();
                        bank.for_each_block_with(kernel, input.words(), learning, |b, m| {
                            all.push((b, *m))
                        });
                        all
                    };
                    let portable = masks_of(Kernel::Portable);
                    assert_eq!(portable.len(), blocks_for(n_clauses));
                    for (b, m) in &portable {
                        for (i, &mask) in m.iter().enumerate() {
                            let j = LANES * b + i;
                            let expected = j < n_clauses
                                && if learning {
                                    bank.fires_learning(j, input.words())
                                } else {
                                    bank.fires_predicting(j, input.words())
                                };
                            assert_eq!(mask == u64::MAX, expected, "clause {j}");
                        }
                    }
                    for &kernel in &kernels {
                        assert_eq!(masks_of(kernel), portable, "{kernel:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn empty_clause_fires_only_while_learning() {
        let bank = ClauseBank::new(1, 2, 8);
        let lits = [0b0110];
        assert!(bank.fires_learning(0, &lits));
        assert!(!bank.fires_predicting(0, &lits));
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// After any sequence of increments and decrements, every include bit equals "state ≥ N", and
        /// every state equals a scalar model of saturating counters.
        #[test]
        fn include_masks_track_states(
            n_features in 1usize..80,
            state_bits in 1u32..10,
            ops in proptest::collection::vec((any::<bool>(), 0usize..3, 0usize..3, any::<u64>()), 0..200),
        ) {
            let n_clauses = 3;
            let mut bank = ClauseBank::new(n_clauses, n_features, state_bits);
            let top = (1u32 << state_bits) - 1;
            let half = 1u32 << (state_bits - 1);
            let mut model = vec![vec![half - 1; 2 * n_features]; n_clauses];
            for (up, j, k, mask) in ops {
                let k = k % bank.words();
                if up { bank.increment(j, k, mask) } else { bank.decrement(j, k, mask) }
                for bit in BitIter(mask) {
                    let l = 64 * k + bit;
                    if l < 2 * n_features {
                        let s = &mut model[j][l];
                        *s = if up { (*s + 1).min(top) } else { s.saturating_sub(1) };
                    }
                }
            }
            for (j, states) in model.iter().enumerate() {
                for (l, &state) in states.iter().enumerate() {
                    prop_assert_eq!(bank.state(j, l), state);
                    let included = bank.include_word(j, l / 64) >> (l % 64) & 1 == 1;
                    prop_assert_eq!(included, state >= half);
                }
            }
        }
    }
}
