//! Type I and Type II feedback on one clause of a bank.
//!
//! * **Type Ia** (the clause is true): true literals move toward include (with probability 1 under
//!   boost, (s−1)/s otherwise), false literals move toward exclude with probability 1/s.
//! * **Type Ib** (the clause is false, or already at its literal budget): every literal moves toward
//!   exclude with probability 1/s ("forgetting").
//! * **Type II** (the clause is true but should not be): every excluded false literal moves one step
//!   toward include, so the clause will turn false on this input.
//!
//! The 1/s decisions of a whole literal word come from one [`BernoulliWords`] draw sequence.

use super::bank::ClauseBank;
use super::random::{BernoulliWords, TmRng};

/// The per-machine constants Type I feedback needs.
#[derive(Debug, Clone)]
pub struct TypeIParams {
    /// Bernoulli(1/s) literal masks.
    pub forget: BernoulliWords,
    /// Reward true literals with probability 1.
    pub boost_true_positive: bool,
    /// Clauses with this many included literals get Ib instead of Ia.
    pub literal_budget: u32,
}

/// Which branch of Type I feedback a clause received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TypeI {
    /// The clause was true and under its literal budget: it was reinforced.
    Ia,
    /// The clause was false (or full): its literals were forgotten.
    Ib,
}

/// Gives clause `j` Type I feedback for `literals`, given whether it fired (in learning mode).
pub fn type_i(
    bank: &mut ClauseBank,
    j: usize,
    literals: &[u64],
    fired: bool,
    params: &TypeIParams,
    rng: &mut TmRng,
) -> TypeI {
    if fired && bank.included_count(j) < params.literal_budget {
        for (k, &lit) in literals.iter().enumerate() {
            let forget = params.forget.word(rng);
            let reward = if params.boost_true_positive {
                lit
            } else {
                lit & !forget
            };
            bank.increment(j, k, reward);
            bank.decrement(j, k, !lit & forget);
        }
        TypeI::Ia
    } else {
        for k in 0..literals.len() {
            let forget = params.forget.word(rng);
            bank.decrement(j, k, forget);
        }
        TypeI::Ib
    }
}

/// Gives clause `j` (which fired) Type II feedback: its excluded false literals step toward include.
pub fn type_ii(bank: &mut ClauseBank, j: usize, literals: &[u64]) {
    for (k, &lit) in literals.iter().enumerate() {
        let excluded = !bank.include_word(j, k);
        bank.increment(j, k, !lit & excluded);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tm::literals::Literals;
    use rand::SeedableRng;

    fn params(s: f64, boost: bool) -> TypeIParams {
        TypeIParams {
            forget: BernoulliWords::new(1.0 / s),
            boost_true_positive: boost,
            literal_budget: u32::MAX,
        }
    }

    /// 3 input bits x = (1, 0, 1): literals x0 x1 x2 ¬x0 ¬x1 ¬x2 = 1 0 1 0 1 0.
    fn input() -> Literals {
        Literals::from_bits(&[true, false, true])
    }

    #[test]
    fn type_ia_with_boost_includes_true_literals_and_leaves_false_ones_with_s_1_impossible() {
        // s = 1: forget probability 1, so every false literal of a firing clause steps down.
        let mut bank = ClauseBank::new(1, 3, 8);
        let mut rng = TmRng::seed_from_u64(0);
        let lits = input();
        let kind = type_i(
            &mut bank,
            0,
            lits.words(),
            true,
            &params(1.0, true),
            &mut rng,
        );
        assert_eq!(kind, TypeI::Ia);
        let states: Vec<u32> = (0..6).map(|l| bank.state(0, l)).collect();
        assert_eq!(states, vec![128, 126, 128, 126, 128, 126]);
    }

    #[test]
    fn type_ia_without_boost_and_forgetting_always_rewards_nothing() {
        // s = 1 and no boost: true literals are rewarded with probability (s-1)/s = 0.
        let mut bank = ClauseBank::new(1, 3, 8);
        let mut rng = TmRng::seed_from_u64(0);
        type_i(
            &mut bank,
            0,
            input().words(),
            true,
            &params(1.0, false),
            &mut rng,
        );
        let states: Vec<u32> = (0..6).map(|l| bank.state(0, l)).collect();
        assert_eq!(states, vec![127, 126, 127, 126, 127, 126]);
    }

    #[test]
    fn type_ib_forgets_every_literal_with_probability_one_over_s() {
        let mut bank = ClauseBank::new(1, 3, 8);
        for l in 0..6 {
            bank.set_state(0, l, 200);
        }
        let mut rng = TmRng::seed_from_u64(0);
        let kind = type_i(
            &mut bank,
            0,
            input().words(),
            false,
            &params(1.0, true),
            &mut rng,
        );
        assert_eq!(kind, TypeI::Ib);
        assert!((0..6).all(|l| bank.state(0, l) == 199));
    }

    #[test]
    fn a_full_clause_gets_type_ib_even_when_it_fires() {
        let mut bank = ClauseBank::new(1, 3, 8);
        bank.set_state(0, 0, 140);
        let mut rng = TmRng::seed_from_u64(0);
        let mut p = params(1.0, true);
        p.literal_budget = 1;
        let kind = type_i(&mut bank, 0, input().words(), true, &p, &mut rng);
        assert_eq!(kind, TypeI::Ib);
        assert_eq!(bank.state(0, 0), 139);
    }

    #[test]
    fn type_ii_moves_only_excluded_false_literals_toward_include() {
        let mut bank = ClauseBank::new(1, 3, 8);
        bank.set_state(0, 0, 130); // x0: included, true
        bank.set_state(0, 1, 100); // x1: excluded, false -> +1
        bank.set_state(0, 4, 150); // ¬x1: included, true
        let lits = input();
        type_ii(&mut bank, 0, lits.words());
        let states: Vec<u32> = (0..6).map(|l| bank.state(0, l)).collect();
        // False literals: x1 (100 -> 101), ¬x0 (127 -> 128), ¬x2 (127 -> 128); true ones unchanged.
        assert_eq!(states, vec![130, 101, 127, 128, 150, 128]);
    }

    #[test]
    fn forgetting_rate_is_one_over_s() {
        let mut bank = ClauseBank::new(1, 32, 16);
        let mut rng = TmRng::seed_from_u64(4);
        let lits = Literals::new(32);
        let rounds = 2000;
        for _ in 0..rounds {
            type_i(
                &mut bank,
                0,
                lits.words(),
                false,
                &params(4.0, true),
                &mut rng,
            );
        }
        let mean_drop: f64 = (0..64)
            .map(|l| f64::from(32767 - bank.state(0, l)))
            .sum::<f64>()
            / 64.0;
        let expected = rounds as f64 / 4.0;
        assert!(
            (mean_drop - expected).abs() < 0.05 * expected,
            "{mean_drop} vs {expected}"
        );
    }
}
