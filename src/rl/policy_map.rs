//! Policy maps: the action a policy chooses over a grid of two observation features, every other
//! feature held at its median along one greedy episode of the same policy, with that episode's
//! trajectory in the two features. When the caller names no features, the two the policy is most
//! sensitive to are drawn: for states along the episode, the share of values across a feature's
//! range that change the chosen action.

use serde::Serialize;

use super::eval::{ByObservation, run_episode};
use crate::env::{EnvError, EnvSource, EnvSpec, Slot};

/// Grid cells per axis when the caller gives none.
pub const DEFAULT_RESOLUTION: usize = 48;
/// The finest grid a caller may ask for, per axis.
pub const MAX_RESOLUTION: usize = 128;
/// States along the episode that feature sensitivity is measured at.
const SENSITIVITY_STATES: usize = 48;
/// Values across a feature's range tried at each of those states.
const SENSITIVITY_VALUES: usize = 9;

/// The action chosen over a grid of two features.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyMap {
    /// The horizontal feature's index.
    pub x: usize,
    /// The vertical feature's index.
    pub y: usize,
    /// The horizontal axis's range: the feature's range along the episode, padded by 5 %.
    pub x_range: [f32; 2],
    /// The vertical axis's range.
    pub y_range: [f32; 2],
    /// Cells per axis.
    pub resolution: usize,
    /// The chosen action of every cell, row by row from the bottom (lowest y) and left to right.
    pub actions: Vec<usize>,
    /// The observation the grid varies: every feature at its median along the episode.
    pub held: Vec<f32>,
    /// The episode's observations in the two features, with the action chosen at each.
    pub trajectory: Vec<TrajectoryPoint>,
    /// The episode's return.
    pub episode_return: f64,
    /// Each feature's sensitivity: the share of tried values that changed the chosen action.
    pub sensitivity: Vec<f64>,
}

/// One step of the drawn episode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrajectoryPoint {
    /// The horizontal feature's value.
    pub x: f32,
    /// The vertical feature's value.
    pub y: f32,
    /// The action chosen there.
    pub action: usize,
}

/// Why a policy map cannot be drawn as asked.
#[derive(Debug, thiserror::Error)]
pub enum PolicyMapError {
    /// The two axes are the same feature.
    #[error("x and y must be two different features, both are {0:?}")]
    SameFeature(&'static str),
    /// The resolution is out of range.
    #[error("resolution must be between 2 and {MAX_RESOLUTION}, got {0}")]
    Resolution(usize),
    /// The environment has a single feature.
    #[error("a policy map needs at least two observation features")]
    OneFeature,
    /// The episode could not be run.
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// The map of `policy` (an observation's action) over features `axes` (or the two it is most
/// sensitive to), from one greedy episode on `source` from `seed`. CPU work: `resolution`² decisions
/// and a sensitivity scan; `cancelled` ends the episode early.
pub fn policy_map(
    policy: &dyn Fn(&[f32]) -> usize,
    source: &EnvSource,
    seed: u64,
    axes: Option<(usize, usize)>,
    resolution: usize,
    cancelled: &dyn Fn() -> bool,
) -> Result<PolicyMap, PolicyMapError> {
    let spec: &EnvSpec = source.spec();
    if spec.obs_dim() < 2 {
        return Err(PolicyMapError::OneFeature);
    }
    if !(2..=MAX_RESOLUTION).contains(&resolution) {
        return Err(PolicyMapError::Resolution(resolution));
    }
    if let Some((x, y)) = axes
        && x == y
    {
        return Err(PolicyMapError::SameFeature(spec.observations[x].name));
    }
    let mut environment = source.make(Slot::Greedy)?;
    let mut visited: Vec<(Vec<f32>, usize)> = Vec::new();
    let mut actor = ByObservation(|obs: &[f32]| {
        let action = policy(obs);
        visited.push((obs.to_vec(), action));
        action
    });
    let end = run_episode(environment.as_mut(), Some(seed), &mut actor, cancelled)?;
    let episode_return = end.map_or(f64::NAN, |e| e.total);
    let dim = spec.obs_dim();
    let ranges: Vec<[f32; 2]> = (0..dim).map(|f| padded_range(&visited, f)).collect();
    let held: Vec<f32> = (0..dim).map(|f| median(&visited, f)).collect();
    let sensitivity = sensitivity(policy, &visited, &ranges);
    let (x, y) = axes.unwrap_or_else(|| most_sensitive_pair(&sensitivity));
    let mut actions = Vec::with_capacity(resolution * resolution);
    let mut obs = held.clone();
    for row in 0..resolution {
        obs[y] = cell_centre(ranges[y], row, resolution);
        for column in 0..resolution {
            obs[x] = cell_centre(ranges[x], column, resolution);
            actions.push(policy(&obs));
        }
    }
    let trajectory = visited
        .iter()
        .map(|(o, a)| TrajectoryPoint {
            x: o[x],
            y: o[y],
            action: *a,
        })
        .collect();
    Ok(PolicyMap {
        x,
        y,
        x_range: ranges[x],
        y_range: ranges[y],
        resolution,
        actions,
        held,
        trajectory,
        episode_return,
        sensitivity,
    })
}

fn cell_centre(range: [f32; 2], cell: usize, cells: usize) -> f32 {
    range[0] + (range[1] - range[0]) * (cell as f32 + 0.5) / cells as f32
}

/// The feature's range along the episode, padded by 5 % each side (by 0.05 when it never moved).
fn padded_range(visited: &[(Vec<f32>, usize)], feature: usize) -> [f32; 2] {
    let (lo, hi) = visited
        .iter()
        .map(|(o, _)| o[feature])
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() || !hi.is_finite() {
        return [-1.0, 1.0];
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.05 };
    [lo - pad, hi + pad]
}

fn median(visited: &[(Vec<f32>, usize)], feature: usize) -> f32 {
    let mut values: Vec<f32> = visited.iter().map(|(o, _)| o[feature]).collect();
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f32::total_cmp);
    values[values.len() / 2]
}

/// Per feature, the share of (state, value) pairs at which setting the feature to the value changed
/// the action chosen in that state.
fn sensitivity(
    policy: &dyn Fn(&[f32]) -> usize,
    visited: &[(Vec<f32>, usize)],
    ranges: &[[f32; 2]],
) -> Vec<f64> {
    let step = visited.len().div_ceil(SENSITIVITY_STATES).max(1);
    let states: Vec<&(Vec<f32>, usize)> = visited.iter().step_by(step).collect();
    ranges
        .iter()
        .enumerate()
        .map(|(feature, range)| {
            let mut changed = 0usize;
            for (obs, action) in &states {
                let mut probe = obs.clone();
                for k in 0..SENSITIVITY_VALUES {
                    probe[feature] = cell_centre(*range, k, SENSITIVITY_VALUES);
                    changed += usize::from(policy(&probe) != *action);
                }
            }
            changed as f64 / (states.len() * SENSITIVITY_VALUES).max(1) as f64
        })
        .collect()
}

/// The two most sensitive features, the more sensitive first (ties: the lower index).
fn most_sensitive_pair(sensitivity: &[f64]) -> (usize, usize) {
    let mut order: Vec<usize> = (0..sensitivity.len()).collect();
    order.sort_by(|&a, &b| sensitivity[b].total_cmp(&sensitivity[a]).then(a.cmp(&b)));
    (order[0], order[1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvSource;

    #[test]
    fn a_policy_of_one_feature_maps_as_that_feature_and_picks_it_first() {
        // CartPole: push right when the pole leans right (angle > 0), else left.
        let source = EnvSource::Embedded(crate::env::spec("CartPole-v1").unwrap());
        let policy = |obs: &[f32]| usize::from(obs[2] > 0.0);
        let map = policy_map(&policy, &source, 3, None, 16, &|| false).unwrap();
        assert_eq!(map.x, 2, "{:?}", map.sensitivity);
        assert!(map.sensitivity[2] > 0.0);
        assert_eq!(map.sensitivity[0], 0.0);
        assert_eq!(map.actions.len(), 16 * 16);
        for row in 0..16 {
            for column in 0..16 {
                let angle = cell_centre(map.x_range, column, 16);
                assert_eq!(map.actions[row * 16 + column], usize::from(angle > 0.0));
            }
        }
        assert!(!map.trajectory.is_empty());
        assert_eq!(map.episode_return, map.trajectory.len() as f64);
    }

    #[test]
    fn named_axes_and_resolution_are_checked() {
        let source = EnvSource::Embedded(crate::env::spec("CartPole-v1").unwrap());
        let policy = |_: &[f32]| 0;
        assert!(matches!(
            policy_map(&policy, &source, 1, Some((1, 1)), 16, &|| false),
            Err(PolicyMapError::SameFeature(_))
        ));
        assert!(matches!(
            policy_map(&policy, &source, 1, Some((0, 1)), 1, &|| false),
            Err(PolicyMapError::Resolution(1))
        ));
        let map = policy_map(&policy, &source, 1, Some((3, 0)), 8, &|| false).unwrap();
        assert_eq!((map.x, map.y), (3, 0));
        assert!(map.actions.iter().all(|&a| a == 0));
    }
}
