//! Per-feature value ranges for binarizers: Clausal's defaults, the thesis's Tables 5.1 and 5.2, or
//! explicit ranges.

use serde::{Deserialize, Serialize};

use super::EncodeError;
use crate::env::{EnvKind, EnvSpec};

/// Where an encoder's per-feature ranges come from.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RangeSpec {
    /// Ranges that cover what the environment visits, so values spread over the bins.
    #[default]
    Default,
    /// The thesis's "experimental ranges" (Tables 5.1 and 5.2), used exactly as written.
    Thesis,
    /// One `[low, high]` per observation feature.
    Explicit(Vec<[f64; 2]>),
    /// The default ranges of the embedded environment of this name, for a remote environment of the
    /// same shape (a preset used with a remote environment declaring an embedded one's id takes them).
    Embedded(String),
}

impl RangeSpec {
    /// The ranges for an environment, checked.
    pub fn resolve(&self, spec: &EnvSpec) -> Result<Vec<[f64; 2]>, EncodeError> {
        let ranges = match self {
            RangeSpec::Default => default_ranges(spec)?,
            RangeSpec::Thesis => thesis_ranges(spec)?,
            RangeSpec::Explicit(r) => r.clone(),
            RangeSpec::Embedded(name) => embedded_default_ranges(name, spec)?,
        };
        if ranges.len() != spec.obs_dim() {
            return Err(EncodeError::InvalidConfig(format!(
                "{} ranges given, {} has {} observation features",
                ranges.len(),
                spec.name,
                spec.obs_dim()
            )));
        }
        for (f, [lo, hi]) in ranges.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(EncodeError::InvalidConfig(format!(
                    "range of {} must be finite with low < high, got [{lo}, {hi}]",
                    spec.observations[f].name
                )));
            }
        }
        Ok(ranges)
    }
}

/// The default ranges of the embedded environment `name`, checked to have `spec`'s features.
fn embedded_default_ranges(name: &str, spec: &EnvSpec) -> Result<Vec<[f64; 2]>, EncodeError> {
    let embedded = crate::env::spec(name)
        .ok()
        .filter(|e| e.kind != EnvKind::Remote)
        .ok_or_else(|| {
            EncodeError::InvalidConfig(format!("no embedded environment is named {name:?}"))
        })?;
    if embedded.obs_dim() != spec.obs_dim() {
        return Err(EncodeError::InvalidConfig(format!(
            "{name} has {} observation features, {} has {}",
            embedded.obs_dim(),
            spec.name,
            spec.obs_dim()
        )));
    }
    default_ranges(embedded)
}

/// Clausal's default ranges: CartPole's termination bounds for position and angle and the speeds a
/// balancing run reaches; MountainCar's full observation space; Acrobot's observation space and a
/// remote environment's declared bounds (every feature must have both).
pub fn default_ranges(spec: &EnvSpec) -> Result<Vec<[f64; 2]>, EncodeError> {
    Ok(match spec.kind {
        EnvKind::CartPole => vec![[-2.4, 2.4], [-3.0, 3.0], [-0.2095, 0.2095], [-3.5, 3.5]],
        EnvKind::MountainCar => vec![[-1.2, 0.6], [-0.07, 0.07]],
        EnvKind::Acrobot | EnvKind::Remote => spec
            .observations
            .iter()
            .map(|f| match (f.low, f.high) {
                (Some(lo), Some(hi)) => Ok([lo, hi]),
                _ => Err(EncodeError::InvalidConfig(format!(
                    "feature {} of {} is unbounded: declare its low and high, give explicit \
                     ranges, or use a quantile thermometer (which learns ranges from warm-up)",
                    f.name, spec.name
                ))),
            })
            .collect::<Result<_, _>>()?,
    })
}

/// The ranges a quantile thermometer clips to: the default ranges of an embedded environment; for a
/// remote one each feature's declared bounds, or the extent of the warm-up observations where it
/// declares none.
pub fn quantile_bounds(spec: &EnvSpec, warmup: &[Vec<f32>]) -> Result<Vec<[f64; 2]>, EncodeError> {
    if spec.kind != EnvKind::Remote {
        return default_ranges(spec);
    }
    Ok(spec
        .observations
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let seen = warmup.iter().map(|o| f64::from(o[i]));
            let lo = f
                .low
                .unwrap_or_else(|| seen.clone().fold(f64::INFINITY, f64::min));
            let hi = f
                .high
                .unwrap_or_else(|| seen.fold(f64::NEG_INFINITY, f64::max));
            if lo.is_finite() && hi.is_finite() && lo < hi {
                [lo, hi]
            } else {
                // No spread seen: a unit-wide range around the one value (or 0).
                let mid = if lo.is_finite() { lo } else { 0.0 };
                [mid - 0.5, mid + 0.5]
            }
        })
        .collect())
}

/// Tables 5.1 and 5.2 of the thesis, as written (the angle range is in the units the code applied it
/// to, radians, although the table says degrees).
pub fn thesis_ranges(spec: &EnvSpec) -> Result<Vec<[f64; 2]>, EncodeError> {
    Ok(match spec.kind {
        EnvKind::CartPole => vec![[-1.5, 1.5], [-100.0, 100.0], [-15.0, 15.0], [-100.0, 100.0]],
        EnvKind::MountainCar => vec![[-1.2, 1.2], [-0.1, 0.1]],
        EnvKind::Acrobot | EnvKind::Remote => {
            return Err(EncodeError::InvalidConfig(format!(
                "the thesis's ranges are for CartPole and MountainCar, not {}",
                spec.name
            )));
        }
    })
}
