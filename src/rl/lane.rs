//! One sub-environment of a trainer's vector (`training.envs`): its environment, the episode under
//! way on it (the current observation, return, steps and pending n-step transitions), the seed of its
//! next reset, and the form a checkpoint keeps. With one sub-environment the trainer has one lane.

use serde::{Deserialize, Serialize};

use super::replay::NStep;
use crate::env::{EnvSnapshot, Environment};

/// A sub-environment and the episode under way on it.
pub(super) struct Lane {
    /// The environment.
    pub env: Box<dyn Environment>,
    /// The seed of the next reset, when the episode under way has ended (`None` continues the
    /// environment's random stream).
    pub next_reset: Option<Option<u64>>,
    /// The observation the next action answers.
    pub obs: Vec<f32>,
    /// Where a step's next observation is read into.
    pub next_obs: Vec<f32>,
    /// The episode's transitions still waiting for their n-step return.
    pub nstep: NStep,
    /// The episode's return so far.
    pub episode_return: f64,
    /// The episode's steps so far.
    pub episode_steps: u32,
    /// The lane's environment starts its next episode in the coming step, whose action it ignores
    /// (a remote vector with `next_step` autoreset).
    pub idle: bool,
}

/// A lane as a checkpoint keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneState {
    /// Pending n-step transitions.
    pub nstep: NStep,
    /// The episode's return so far.
    pub episode_return: f64,
    /// The episode's steps so far.
    pub episode_steps: u32,
    /// The current observation.
    pub obs: Vec<f32>,
    /// The environment's state.
    pub env: EnvSnapshot,
}

impl Lane {
    /// A lane over `env` in the state `state`; a stopped environment resets next, with `seed` when it
    /// has never run an episode (`first`).
    pub fn restore(state: LaneState, env: Box<dyn Environment>, first: bool, seed: u64) -> Self {
        let next_reset = (!env.is_running()).then_some(first.then_some(seed));
        Self {
            next_obs: vec![0.0; state.obs.len()],
            env,
            next_reset,
            obs: state.obs,
            nstep: state.nstep,
            episode_return: state.episode_return,
            episode_steps: state.episode_steps,
            idle: false,
        }
    }

    /// What a checkpoint keeps of it.
    pub fn state(&self) -> LaneState {
        LaneState {
            nstep: self.nstep.clone(),
            episode_return: self.episode_return,
            episode_steps: self.episode_steps,
            obs: self.obs.clone(),
            env: self.env.snapshot(),
        }
    }

    /// Ends the episode under way without a report: its return and pending n-step transitions are
    /// dropped (the transitions already in replay stay: they happened), and the next step resets.
    pub fn abandon(&mut self) {
        self.episode_return = 0.0;
        self.episode_steps = 0;
        self.nstep.clear();
        self.next_reset = Some(None);
        self.idle = false;
    }

    /// Starts the next episode if the last one ended (or marks the lane idle for the step in which
    /// its environment starts it, see [`Environment::resets_with_next_step`]).
    pub fn ensure_episode(&mut self) -> Result<(), crate::env::EnvError> {
        if self.next_reset == Some(None) && self.env.resets_with_next_step() {
            self.idle = true;
            self.next_reset = None;
            return Ok(());
        }
        if let Some(seed) = self.next_reset {
            self.env.try_reset(seed)?;
            self.obs.copy_from_slice(self.env.observation());
            self.next_reset = None;
        }
        Ok(())
    }
}
