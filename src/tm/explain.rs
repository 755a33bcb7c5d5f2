//! Interpretability: clauses as lists of literals, the clauses behind one prediction, and how much each
//! literal matters across the bank.
//!
//! This layer speaks in feature indices; the encoder layer turns them into readable rules such as
//! `pole_angle ≥ 0.03`.

use serde::Serialize;

use super::bank::ClauseBank;
use super::literals::Literals;

/// One literal of a clause: input bit `feature`, or its negation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct LiteralRef {
    /// Index of the input bit.
    pub feature: usize,
    /// True for ¬x, false for x.
    pub negated: bool,
}

impl LiteralRef {
    /// The literal with index `l` in a bank over `n_features` bits.
    pub fn from_index(n_features: usize, l: usize) -> Self {
        if l < n_features {
            Self {
                feature: l,
                negated: false,
            }
        } else {
            Self {
                feature: l - n_features,
                negated: true,
            }
        }
    }
}

/// The literals clause `j` includes.
pub fn clause_literals(bank: &ClauseBank, j: usize) -> Vec<LiteralRef> {
    bank.included_literals(j)
        .map(|l| LiteralRef::from_index(bank.n_features(), l))
        .collect()
}

/// A clause that fired for an input, with its part in the vote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FiredClause {
    /// Clause index in the bank.
    pub clause: usize,
    /// Its weight for the explained output (signed in a multi-output machine).
    pub weight: i64,
    /// weight / Σ |weight| over the fired clauses.
    pub share: f64,
    /// Its literals.
    pub literals: Vec<LiteralRef>,
}

/// Why a machine predicted what it did for one input and one output.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Explanation {
    /// The output explained (0 for a single-output machine).
    pub output: usize,
    /// The prediction.
    pub value: f64,
    /// The clipped vote sum behind it.
    pub votes: i64,
    /// The non-empty clauses that fired, largest |weight| first.
    pub fired: Vec<FiredClause>,
}

impl Explanation {
    /// Collects the non-empty clauses of `bank` that fire for `input`, weighted by `weight_of`.
    pub fn from_bank(
        bank: &ClauseBank,
        input: &Literals,
        weight_of: impl Fn(usize) -> i64,
        output: usize,
        value: f64,
        votes: i64,
    ) -> Self {
        let lits = input.words();
        let mut fired: Vec<FiredClause> = (0..bank.n_clauses())
            .filter(|&j| bank.fires_predicting(j, lits) && weight_of(j) != 0)
            .map(|j| FiredClause {
                clause: j,
                weight: weight_of(j),
                share: 0.0,
                literals: clause_literals(bank, j),
            })
            .collect();
        let total: i64 = fired.iter().map(|c| c.weight.abs()).sum();
        for c in &mut fired {
            c.share = c.weight as f64 / total as f64;
        }
        fired.sort_by_key(|c| (std::cmp::Reverse(c.weight.abs()), c.clause));
        Self {
            output,
            value,
            votes,
            fired,
        }
    }
}

/// Importance of every literal (index `0..2·n_features`): the sum of |weight| over the clauses that
/// include it.
pub fn literal_importance(bank: &ClauseBank, weight_of: impl Fn(usize) -> i64) -> Vec<f64> {
    let mut importance = vec![0.0; 2 * bank.n_features()];
    for j in 0..bank.n_clauses() {
        let w = weight_of(j).unsigned_abs() as f64;
        for l in bank.included_literals(j) {
            importance[l] += w;
        }
    }
    importance
}
