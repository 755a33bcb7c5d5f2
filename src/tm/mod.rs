//! The Tsetlin-machine core: clause banks, feedback, regression machines and their explanations.
//!
//! No async, no I/O. Inputs are [`Literals`] (packed x and ¬x bits); machines are seeded, deterministic,
//! `Clone`, and serialize compactly for checkpoints.
//!
//! * [`ClauseBank`]: bit-sliced Tsetlin automata with include masks kept in step ([`bank`]).
//! * [`feedback`]: Type Ia, Ib and II feedback on one clause.
//! * [`Regressor`]: the RTM and the integer-weighted RTM.
//! * [`MultiOutputRegressor`]: one bank shared by several outputs with signed weights.
//! * [`explain`]: clauses as literal lists, fired clauses with vote shares, literal importance.

pub mod bank;
mod config;
pub mod explain;
pub mod feedback;
mod literals;
mod multi;
pub mod packed;
pub mod random;
mod regressor;

pub use bank::{ClauseBank, Kernel};
pub use config::{FeedbackRule, MAX_CLAUSES, MAX_THRESHOLD, TmConfig, TmError};
pub use explain::{Explanation, FiredClause, LiteralRef};
pub use literals::Literals;
pub use multi::MultiOutputRegressor;
pub use regressor::Regressor;
