//! How much of a Tsetlin-machine approximator changed between two points of training: the share of
//! its automata whose state moved and the share of its clause weights that moved. A learner that
//! stays solved while it still learns shows both above zero; one that froze shows zeros.

use super::approximator::Approximator;
use crate::tm::{ClauseBank, MultiOutputRegressor, Regressor};

/// The shares of an approximator that differ from an earlier copy of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drift {
    /// Automata (clause × literal) whose state differs, as a share of all of them.
    pub automata: f64,
    /// Clause weights (one per clause and output) that differ, as a share of all of them.
    pub weights: f64,
}

/// Counts of changed and total automata and weights, summed over machines.
#[derive(Default)]
struct Tally {
    automata: (usize, usize),
    weights: (usize, usize),
}

impl Tally {
    fn bank(&mut self, before: &ClauseBank, after: &ClauseBank) -> Option<()> {
        self.automata.0 += before.changed_automata(after)?;
        self.automata.1 += before.n_clauses() * 2 * before.n_features();
        Some(())
    }

    fn regressor(&mut self, before: &Regressor, after: &Regressor) -> Option<()> {
        self.bank(before.bank(), after.bank())?;
        let n = before.bank().n_clauses();
        let pairs = before.weights()[..n].iter().zip(&after.weights()[..n]);
        self.weights.0 += pairs.filter(|(a, b)| a != b).count();
        self.weights.1 += n;
        Some(())
    }

    fn multi(&mut self, before: &MultiOutputRegressor, after: &MultiOutputRegressor) -> Option<()> {
        if before.outputs() != after.outputs() {
            return None;
        }
        self.bank(before.bank(), after.bank())?;
        for j in 0..before.bank().n_clauses() {
            let pairs = before.clause_weights(j).iter().zip(after.clause_weights(j));
            self.weights.0 += pairs.filter(|(a, b)| a != b).count();
        }
        self.weights.1 += before.bank().n_clauses() * before.outputs();
        Some(())
    }

    fn shares(&self) -> Drift {
        let share = |(changed, total): (usize, usize)| changed as f64 / total.max(1) as f64;
        Drift {
            automata: share(self.automata),
            weights: share(self.weights),
        }
    }
}

/// What changed from `before` to `after`, two copies of one Tsetlin-machine approximator at two
/// points of training; `None` for the MLP, or when the two are not the same shape.
pub fn drift(before: &Approximator, after: &Approximator) -> Option<Drift> {
    let mut tally = Tally::default();
    match (before, after) {
        (
            Approximator::PerAction { machines: a, .. },
            Approximator::PerAction { machines: b, .. },
        ) if a.len() == b.len() => {
            for (x, y) in a.iter().zip(b) {
                tally.regressor(x, y)?;
            }
        }
        (Approximator::Shared { machine: a, .. }, Approximator::Shared { machine: b, .. }) => {
            tally.multi(a, b)?;
        }
        (
            Approximator::Dueling {
                value: va,
                advantage: aa,
                ..
            },
            Approximator::Dueling {
                value: vb,
                advantage: ab,
                ..
            },
        ) => {
            tally.regressor(va, vb)?;
            tally.multi(aa, ab)?;
        }
        _ => return None,
    }
    Some(tally.shares())
}
