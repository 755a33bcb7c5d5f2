//! Exact checks of a property of a policy over a box of observations, by cells rather than samples.
//!
//! A policy decides from its tests ([`Program`]), and a test's result changes only at its spans'
//! float32 ends, so along each feature the box splits at those *cuts* into pieces on which every
//! test, and therefore the decision, is constant. The box is the product of the pieces; checking one
//! observation per cell (each piece's first value) checks every observation the box holds. The
//! decision checked is the server's own (the caller's `decide`), not the program's, so a cell's
//! verdict is the one `act` gives.
//!
//! A box's bounds are closed intervals over the values a user sends; the server reads them as
//! float32 (round to nearest), so the box's float32 interval runs from the rounded low to the
//! rounded high and a counterexample is given inside the asked bounds, reading back to its cell.

use serde::Serialize;

use crate::env::{EnvSpec, fits_f32};

/// The most cells a request may ask to check.
pub const MAX_CELLS: u64 = 100_000_000;
/// Cells checked when a request does not say.
pub const DEFAULT_MAX_CELLS: u64 = 10_000_000;

/// A request value that is wrong: the field it is at and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct VerifyError {
    /// The field's path in the request (`region.pole_angle`).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn refuse(field: impl Into<String>, message: impl Into<String>) -> VerifyError {
    VerifyError {
        field: field.into(),
        message: message.into(),
    }
}

/// One feature's closed interval as asked (an absent end is unbounded).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bounds {
    /// The low end.
    pub low: Option<f64>,
    /// The high end.
    pub high: Option<f64>,
}

impl Bounds {
    /// The float32 values the server can read from a value inside.
    fn float32(&self) -> (f32, f32) {
        (
            self.low.map_or(-f32::MAX, |l| l as f32),
            self.high.map_or(f32::MAX, |h| h as f32),
        )
    }

    /// A value inside the asked bounds that the server reads as `x` (x in [`Bounds::float32`]).
    fn asked_value(&self, x: f32) -> f64 {
        let v = f64::from(x);
        let v = self.low.map_or(v, |l| v.max(l));
        self.high.map_or(v, |h| v.min(h))
    }
}

/// A box over the observation: one interval per feature, every feature unbounded unless named.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    /// Per feature, in observation order.
    pub bounds: Vec<Bounds>,
}

impl Region {
    /// The box from `(feature name, [low, high])` pairs; `field` prefixes the errors' fields.
    pub fn parse(
        spec: &EnvSpec,
        named: &[(String, Vec<Option<f64>>)],
        field: &str,
    ) -> Result<Region, VerifyError> {
        let names: Vec<&str> = spec.observations.iter().map(|f| f.name).collect();
        let mut bounds = vec![
            Bounds {
                low: None,
                high: None
            };
            names.len()
        ];
        for (name, interval) in named {
            let at = format!("{field}.{name}");
            let Some(index) = names.iter().position(|n| n == name) else {
                return Err(refuse(
                    at,
                    format!(
                        "{name:?} is not a feature of {}: one of {names:?}",
                        spec.name
                    ),
                ));
            };
            let [low, high] = interval[..] else {
                return Err(refuse(
                    at,
                    format!(
                        "must be [low, high] (null for an open end), got {} values",
                        interval.len()
                    ),
                ));
            };
            for (end, value) in [("low", low), ("high", high)] {
                if value.is_some_and(|v| !fits_f32(v)) {
                    return Err(refuse(
                        &at,
                        format!("the {end} end must be a finite float32 (null for none)"),
                    ));
                }
            }
            if let (Some(l), Some(h)) = (low, high)
                && l >= h
            {
                return Err(refuse(
                    at,
                    format!(
                        "[{l}, {h}] is empty or inverted: the low end must be below the high end"
                    ),
                ));
            }
            bounds[index] = Bounds { low, high };
        }
        Ok(Region { bounds })
    }
}

/// What must hold in every cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Property {
    /// None of these actions is ever taken.
    Never(Vec<usize>),
    /// This action is always taken.
    Always(usize),
    /// The greedy action's Q-value beats every other by at least this much (machines only).
    QMarginAtLeast(f64),
}

/// The greedy action's lead over the best other action (infinite with one action).
pub fn margin(q: &[f64], action: usize) -> f64 {
    let other = q
        .iter()
        .enumerate()
        .filter(|&(a, _)| a != action)
        .map(|(_, &v)| v)
        .fold(f64::NEG_INFINITY, f64::max);
    q[action] - other
}

/// Where the property fails: an observation and the decision there.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    /// The observation, inside the asked box; `act` on it decides as reported.
    pub counterexample: Vec<f64>,
    /// The action taken there.
    pub action: usize,
    /// Every action's Q-value there (machines).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q_values: Option<Vec<f64>>,
    /// The greedy action's lead there (for a margin property).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
}

/// The answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// Whether the property holds on every observation in the box.
    pub holds: bool,
    /// Cells the policy's input splits the box into (a machine's: its encoder's thresholds).
    pub cells: u64,
    /// Cells checked: merged where no test the decision reads tells them apart, all of those when
    /// it holds, up to the counterexample when it does not.
    pub cells_checked: u64,
    /// Where it fails, when it does.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub failure: Option<Failure>,
}

/// Per feature, one value of every piece the box splits into along it at `cuts` (ascending): each
/// piece's first value, but for a piece that runs down without bound, a value a little below its
/// top (any value of a piece decides alike; this one reads better than −3.4e38).
pub fn pieces(cuts: &[Vec<f32>], region: &Region) -> Vec<Vec<f32>> {
    cuts.iter()
        .zip(&region.bounds)
        .map(|(cuts, bounds)| {
            let (low, high) = bounds.float32();
            let inside: Vec<f32> = cuts
                .iter()
                .copied()
                .filter(|&c| c > low && c <= high)
                .collect();
            let first = match (bounds.low, inside.first()) {
                (None, Some(&top)) => below(top),
                _ => low,
            };
            std::iter::once(first).chain(inside).collect()
        })
        .collect()
}

/// A float32 below `top` by about its size (at least 1): inside an unbounded piece that ends there.
fn below(top: f32) -> f32 {
    let v = (f64::from(top) - f64::from(top.abs()).max(1.0)) as f32;
    if v < top && v >= -f32::MAX {
        v
    } else {
        top.next_down()
    }
}

/// Cells of a split box (saturating).
pub fn cell_count(pieces: &[Vec<f32>]) -> u128 {
    pieces
        .iter()
        .fold(1u128, |n, p| n.saturating_mul(p.len() as u128))
}

/// The server's decision for one observation, as a verification asks it: the action taken, with
/// every action's Q-value written into the buffer (a machine), or the buffer left empty (a compact
/// policy). The buffer is the check's own, reused from cell to cell.
pub type Decide<'a> = dyn FnMut(&[f32], &mut Vec<f64>) -> usize + 'a;

/// Checks `property` in every cell of `pieces` with the server's `decide`, reporting `cells` as the
/// box's; `None` when `cancelled` turned true first.
pub fn check(
    pieces: &[Vec<f32>],
    cells: u64,
    region: &Region,
    property: &Property,
    decide: &mut Decide,
    cancelled: &dyn Fn() -> bool,
) -> Option<Verdict> {
    let mut index = vec![0usize; pieces.len()];
    let mut obs: Vec<f32> = pieces.iter().map(|p| p[0]).collect();
    let mut q = Vec::new();
    let mut cells_checked = 0u64;
    loop {
        if cells_checked.is_multiple_of(4096) && cancelled() {
            return None;
        }
        let action = decide(&obs, &mut q);
        cells_checked += 1;
        let margin = match property {
            Property::QMarginAtLeast(_) if !q.is_empty() => Some(margin(&q, action)),
            _ => None,
        };
        let fails = match property {
            Property::Never(actions) => actions.contains(&action),
            Property::Always(taken) => action != *taken,
            Property::QMarginAtLeast(at_least) => margin.is_none_or(|m| m < *at_least),
        };
        if fails {
            let observation = obs
                .iter()
                .zip(&region.bounds)
                .map(|(&x, b)| b.asked_value(x))
                .collect();
            return Some(Verdict {
                holds: false,
                cells,
                cells_checked,
                failure: Some(Failure {
                    counterexample: observation,
                    action,
                    q_values: (!q.is_empty()).then_some(q),
                    margin,
                }),
            });
        }
        // The next cell, the last feature fastest.
        let mut f = pieces.len();
        loop {
            if f == 0 {
                return Some(Verdict {
                    holds: true,
                    cells,
                    cells_checked,
                    failure: None,
                });
            }
            f -= 1;
            index[f] += 1;
            if index[f] < pieces[f].len() {
                obs[f] = pieces[f][index[f]];
                break;
            }
            index[f] = 0;
            obs[f] = pieces[f][0];
        }
    }
}
