//! Embedded control environments, step-for-step identical to Gymnasium 1.x.
//!
//! `CartPole-v1`, `CartPole-v0`, `MountainCar-v0` and `Acrobot-v1` keep a float64 state, hand out float32
//! observations, and apply Gymnasium's termination rules, rewards and `TimeLimit` truncation. Resets are
//! seeded exactly as Gymnasium seeds them (see [`seeding`]), so a trace recorded from Gymnasium replays
//! here bit for bit. Each environment describes itself with an [`EnvSpec`] (feature names, units,
//! bounds, action names, limits, what counts as a win) so encoders and explanations can speak its
//! language.

mod acrobot;
mod cartpole;
mod mountain_car;
mod numpy_f32;
pub mod remote;
pub mod remote_vector;
pub mod seeding;
mod source;

pub use acrobot::Acrobot;
pub use cartpole::CartPole;
pub use mountain_car::MountainCar;
pub use numpy_f32::{cos as numpy_f32_cos, sin as numpy_f32_sin};
pub use remote::{RemoteDecl, RemoteLink};
pub use source::{EnvSource, Slot};

use serde::{Deserialize, Serialize};

/// Why an environment call was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The environment name is not one Clausal embeds.
    #[error("unknown environment {name:?}; known: {known}")]
    UnknownEnvironment {
        /// The name that was asked for.
        name: String,
        /// The names that exist, comma separated.
        known: String,
    },
    /// The action index is not in `0..n_actions`.
    #[error("action {action} is out of range for {env}: expected 0..{n_actions}")]
    InvalidAction {
        /// The environment's name.
        env: &'static str,
        /// The rejected action.
        action: usize,
        /// How many actions the environment has.
        n_actions: usize,
    },
    /// An explicit state had the wrong length or a non-finite component.
    #[error("invalid state for {env}: {reason}")]
    InvalidState {
        /// The environment's name.
        env: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// `step` was called before `reset`, or after the episode ended.
    #[error("{env} needs a reset: the episode has ended or not started")]
    NeedsReset {
        /// The environment's name.
        env: &'static str,
    },
    /// A remote environment has no client connected, or its client left or stopped answering.
    #[error("{0}")]
    Remote(#[from] remote::RemoteFault),
}

/// How an episode counts as a success for win-rate reporting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WinRule {
    /// Surviving until the time limit truncates the episode (CartPole).
    ReachTimeLimit,
    /// Terminating by reaching the goal (MountainCar's flag).
    ReachGoal,
    /// Returning at least the solved threshold (a remote environment that declares no other rule).
    ReachThreshold,
}

impl WinRule {
    /// Whether an episode of `spec` that ended with these flags and this return is a win.
    pub fn is_win(self, spec: &EnvSpec, terminated: bool, truncated: bool, total: f64) -> bool {
        match self {
            WinRule::ReachTimeLimit => truncated && !terminated,
            WinRule::ReachGoal => terminated,
            WinRule::ReachThreshold => total >= spec.solved_threshold,
        }
    }
}

/// Which simulator runs an environment: every place that depends on it matches on this, so a new
/// environment is a compile error wherever it is not handled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EnvKind {
    /// Gymnasium's `CartPole` (v0 and v1 differ only in limits).
    CartPole,
    /// Gymnasium's `MountainCar-v0`.
    MountainCar,
    /// Gymnasium's `Acrobot-v1`.
    Acrobot,
    /// The user's own environment, stepped by a client over the agent's WebSocket.
    Remote,
}

/// One observation feature: its name, unit and the bounds of Gymnasium's observation space.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FeatureSpec {
    /// Snake-case name used in rules, e.g. `pole_angle`.
    pub name: &'static str,
    /// Physical unit, e.g. `rad/s`.
    pub unit: &'static str,
    /// Lower bound of the observation space, `None` when unbounded.
    pub low: Option<f64>,
    /// Upper bound of the observation space, `None` when unbounded.
    pub high: Option<f64>,
}

/// Everything a client or an encoder needs to know about an environment. Two specs are equal when
/// every field is, a NaN `reward_per_step` (a remote environment that declares none) equal to NaN.
#[derive(Debug, Clone, Serialize)]
pub struct EnvSpec {
    /// Gymnasium id, e.g. `CartPole-v1`.
    pub name: &'static str,
    /// Family shared by versions, e.g. `cartpole`.
    pub family: &'static str,
    /// The simulator behind it.
    pub kind: EnvKind,
    /// Observation features, in observation order.
    pub observations: &'static [FeatureSpec],
    /// The internal state's components, in order (what `reset_to` takes and rollouts record); the
    /// observation's features where they are the state.
    pub state_names: &'static [&'static str],
    /// Action names, indexed by action.
    pub actions: &'static [&'static str],
    /// Steps after which `TimeLimit` truncates an episode.
    pub max_episode_steps: u32,
    /// Mean return over 100 episodes that counts as solving the task.
    pub solved_threshold: f64,
    /// What counts as a win.
    pub win: WinRule,
    /// Reward per step, for documentation and Q-value ranges (NaN when a remote environment does not
    /// declare one).
    pub reward_per_step: f64,
}

impl PartialEq for EnvSpec {
    fn eq(&self, other: &Self) -> bool {
        let same = |a: f64, b: f64| a == b || (a.is_nan() && b.is_nan());
        self.name == other.name
            && self.family == other.family
            && self.kind == other.kind
            && self.observations == other.observations
            && self.state_names == other.state_names
            && self.actions == other.actions
            && self.max_episode_steps == other.max_episode_steps
            && same(self.solved_threshold, other.solved_threshold)
            && self.win == other.win
            && same(self.reward_per_step, other.reward_per_step)
    }
}

/// The most an episode of at most `max_steps` steps, each rewarded `reward_per_step`, can return:
/// every step until the limit when rewards are positive, a single step when they are costs; unbounded
/// when the reward is not known.
pub(crate) fn best_return(reward_per_step: f64, max_steps: u32) -> f64 {
    if !reward_per_step.is_finite() {
        f64::INFINITY
    } else if reward_per_step > 0.0 {
        reward_per_step * f64::from(max_steps)
    } else {
        reward_per_step
    }
}

impl EnvSpec {
    /// The most an episode can return: every step rewarded until the time limit when rewards are
    /// positive, a single step when they are costs; unbounded when the reward is not known.
    pub fn best_episode_return(&self) -> f64 {
        best_return(self.reward_per_step, self.max_episode_steps)
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.actions.len()
    }

    /// Length of an observation.
    pub fn obs_dim(&self) -> usize {
        self.observations.len()
    }

    /// Length of the internal state.
    pub fn state_dim(&self) -> usize {
        self.state_names.len()
    }
}

/// The result of one `step`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// Reward for this transition.
    pub reward: f64,
    /// The MDP reached a terminal state (no bootstrapping from it).
    pub terminated: bool,
    /// The time limit cut the episode (the next state still has value).
    pub truncated: bool,
}

impl StepOutcome {
    /// The episode is over for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A Gymnasium-style environment with a time limit.
///
/// The observation is read through [`Environment::observation`] so stepping never allocates.
pub trait Environment: Send {
    /// The static description of this environment.
    fn spec(&self) -> &'static EnvSpec;
    /// Starts an episode. `Some(seed)` reseeds exactly as Gymnasium's `reset(seed=seed)`; `None`
    /// continues the current random stream.
    fn reset(&mut self, seed: Option<u64>);
    /// [`Environment::reset`] that reports why it could not start an episode (only a remote
    /// environment can fail to).
    fn try_reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        self.reset(seed);
        Ok(())
    }
    /// Announces a [`Environment::try_reset`] with `seed` that follows, so that the sub-environments
    /// of a remote vector that reset together are asked in one call. Others do nothing.
    fn begin_reset(&mut self, _seed: Option<u64>) {}
    /// Whether the environment starts its next episode in the next step instead of a reset (a
    /// remote vector with `next_step` autoreset: that step ignores its action, rewards nothing and
    /// returns the next episode's first observation).
    fn resets_with_next_step(&self) -> bool {
        false
    }
    /// Starts an episode from an explicit float64 state.
    fn reset_to(&mut self, state: &[f64]) -> Result<(), EnvError>;
    /// Starts [`Environment::step`] with `action` where it can run while the caller works (a remote
    /// client steps while the learner trains); the next `step`, with the same action, completes it.
    /// An environment that steps in place starts nothing.
    fn begin_step(&mut self, _action: usize) {}
    /// Applies an action.
    fn step(&mut self, action: usize) -> Result<StepOutcome, EnvError>;
    /// The float64 internal state.
    fn state(&self) -> &[f64];
    /// The float32 observation of the current state.
    fn observation(&self) -> &[f32];
    /// Steps taken in the current episode.
    fn elapsed_steps(&self) -> u32;
    /// Everything needed to continue exactly where this environment is (for checkpoints).
    fn snapshot(&self) -> EnvSnapshot;
    /// Continues from a snapshot taken of the same environment.
    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError>;
    /// Whether an episode is under way (reset done, not over yet).
    fn is_running(&self) -> bool;
}

/// An environment's complete state: its float64 state, the `TimeLimit` clock and the random stream.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnvSnapshot {
    /// The environment's id.
    pub env: String,
    /// Its float64 state.
    pub state: Vec<f64>,
    /// Steps into the current episode.
    pub elapsed: u32,
    /// Whether an episode is running.
    pub running: bool,
    /// The reset random stream.
    pub rng: seeding::NumpyRng,
}

/// Every environment Clausal embeds.
pub fn specs() -> [&'static EnvSpec; 4] {
    [
        &cartpole::CARTPOLE_V1,
        &cartpole::CARTPOLE_V0,
        &mountain_car::MOUNTAIN_CAR_V0,
        &acrobot::ACROBOT_V1,
    ]
}

/// Looks up an environment's description by its Gymnasium id.
pub fn spec(name: &str) -> Result<&'static EnvSpec, EnvError> {
    specs()
        .into_iter()
        .find(|s| s.name == name)
        .ok_or_else(|| EnvError::UnknownEnvironment {
            name: name.to_string(),
            known: specs().map(|s| s.name).join(", "),
        })
}

/// Creates an embedded environment by its Gymnasium id. It must be reset before the first step.
pub fn make(name: &str) -> Result<Box<dyn Environment>, EnvError> {
    EnvSource::Embedded(spec(name)?).make(Slot::Training)
}

/// The bookkeeping every environment shares: its random stream, the `TimeLimit` step counter and
/// whether the episode is still running.
#[derive(Debug, Clone)]
pub(crate) struct EpisodeClock {
    /// Gymnasium's `np_random`, reseeded on `reset(Some(seed))`.
    pub rng: seeding::NumpyRng,
    /// Steps in the current episode.
    pub elapsed: u32,
    /// The time limit.
    pub limit: u32,
    /// Steps are allowed (reset done, episode not over).
    pub running: bool,
}

impl EpisodeClock {
    /// A clock that needs a reset before the first step; the stream is Gymnasium's unseeded default
    /// replaced by seed 0 so runs are reproducible even without an explicit seed.
    pub fn new(limit: u32) -> Self {
        Self {
            rng: seeding::NumpyRng::from_seed(0),
            elapsed: 0,
            limit,
            running: false,
        }
    }

    /// Begins an episode, reseeding when asked.
    pub fn start(&mut self, seed: Option<u64>) {
        if let Some(seed) = seed {
            self.rng = seeding::NumpyRng::from_seed(seed);
        }
        self.elapsed = 0;
        self.running = true;
    }

    /// Checks that a step may be taken with this action.
    pub fn check_step(&self, spec: &'static EnvSpec, action: usize) -> Result<(), EnvError> {
        check_step(spec, self.running, action)
    }

    /// Counts a step and turns the physics' termination into a full outcome with truncation.
    pub fn finish_step(&mut self, reward: f64, terminated: bool) -> StepOutcome {
        self.elapsed += 1;
        let truncated = self.elapsed >= self.limit;
        self.running = !(terminated || truncated);
        StepOutcome {
            reward,
            terminated,
            truncated,
        }
    }
}

impl EpisodeClock {
    /// The snapshot of an environment with this clock and state.
    pub fn snapshot(&self, spec: &'static EnvSpec, state: &[f64]) -> EnvSnapshot {
        EnvSnapshot {
            env: spec.name.to_string(),
            state: state.to_vec(),
            elapsed: self.elapsed,
            running: self.running,
            rng: self.rng.clone(),
        }
    }

    /// Restores the clock from a snapshot after checking it belongs to `spec`; returns the state.
    pub fn restore<'a>(
        &mut self,
        spec: &'static EnvSpec,
        snapshot: &'a EnvSnapshot,
    ) -> Result<&'a [f64], EnvError> {
        if snapshot.env != spec.name {
            return Err(EnvError::InvalidState {
                env: spec.name,
                reason: format!("snapshot is of {}", snapshot.env),
            });
        }
        check_state(spec, &snapshot.state)?;
        self.elapsed = snapshot.elapsed;
        self.running = snapshot.running;
        self.rng = snapshot.rng.clone();
        Ok(&snapshot.state)
    }
}

/// Checks that an environment of `spec` may take `action` now (`running`: an episode is under way).
pub(crate) fn check_step(
    spec: &'static EnvSpec,
    running: bool,
    action: usize,
) -> Result<(), EnvError> {
    if action >= spec.n_actions() {
        return Err(EnvError::InvalidAction {
            env: spec.name,
            action,
            n_actions: spec.n_actions(),
        });
    }
    if !running {
        return Err(EnvError::NeedsReset { env: spec.name });
    }
    Ok(())
}

/// Whether `v` is a finite float32: finite and within float32's range (a larger double would round
/// to the largest float32 rather than fail, so it is refused as out of range).
pub fn fits_f32(v: f64) -> bool {
    v.is_finite() && v.abs() <= f64::from(f32::MAX)
}

/// Validates an explicit state: the right length and every component finite.
pub(crate) fn check_state(spec: &'static EnvSpec, state: &[f64]) -> Result<(), EnvError> {
    if state.len() != spec.state_dim() {
        return Err(EnvError::InvalidState {
            env: spec.name,
            reason: format!(
                "expected {} values ({}), got {}",
                spec.state_dim(),
                spec.state_names.join(", "),
                state.len()
            ),
        });
    }
    if let Some(i) = state.iter().position(|v| !v.is_finite()) {
        return Err(EnvError::InvalidState {
            env: spec.name,
            reason: format!("{} is not finite ({})", spec.state_names[i], state[i]),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_without_a_declared_reward_equals_itself_and_only_itself() {
        let mut a = spec("CartPole-v1").expect("embedded").clone();
        a.reward_per_step = f64::NAN;
        assert_eq!(a, a.clone());
        let mut b = a.clone();
        b.reward_per_step = -1.0;
        assert_ne!(a, b);
        assert_ne!(a, *spec("CartPole-v1").expect("embedded"));
    }
}
