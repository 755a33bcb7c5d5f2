//! Mountain Car (Moore), as Gymnasium 1.x's `MountainCar-v0`.
//!
//! The same constants, clipping and order of floating-point operations as
//! `gymnasium/envs/classic_control/mountain_car.py`; reward −1 per step, terminated on reaching the flag
//! at position 0.5, truncated after 200 steps.

use super::{
    EnvError, EnvKind, EnvSnapshot, EnvSpec, Environment, EpisodeClock, FeatureSpec, StepOutcome,
    WinRule, check_state,
};

const MIN_POSITION: f64 = -1.2;
const MAX_POSITION: f64 = 0.6;
const MAX_SPEED: f64 = 0.07;
const GOAL_POSITION: f64 = 0.5;
const GOAL_VELOCITY: f64 = 0.0;
const FORCE: f64 = 0.001;
const GRAVITY: f64 = 0.0025;
/// Gymnasium's reset draws the position from U(-0.6, -0.4) with zero velocity.
const RESET_LOW: f64 = -0.6;
const RESET_HIGH: f64 = -0.4;

const FEATURES: &[FeatureSpec] = &[
    FeatureSpec {
        name: "position",
        unit: "m",
        low: Some(MIN_POSITION),
        high: Some(MAX_POSITION),
    },
    FeatureSpec {
        name: "velocity",
        unit: "m/step",
        low: Some(-MAX_SPEED),
        high: Some(MAX_SPEED),
    },
];

/// `MountainCar-v0`: 200-step limit, solved at a mean return of −110.
pub(super) static MOUNTAIN_CAR_V0: EnvSpec = EnvSpec {
    name: "MountainCar-v0",
    family: "mountaincar",
    kind: EnvKind::MountainCar,
    observations: FEATURES,
    state_names: &["position", "velocity"],
    actions: &["accelerate_left", "none", "accelerate_right"],
    max_episode_steps: 200,
    solved_threshold: -110.0,
    win: WinRule::ReachGoal,
    reward_per_step: -1.0,
};

/// An under-powered car in a valley that must rock back and forth to reach the flag.
#[derive(Debug, Clone)]
pub struct MountainCar {
    /// `[position, velocity]` in float64.
    state: [f64; 2],
    /// The float32 view of `state` handed to agents.
    obs: [f32; 2],
    clock: EpisodeClock,
}

impl Default for MountainCar {
    fn default() -> Self {
        Self::new()
    }
}

impl MountainCar {
    /// A `MountainCar-v0` that needs a reset before stepping.
    pub fn new() -> Self {
        Self {
            state: [0.0; 2],
            obs: [0.0; 2],
            clock: EpisodeClock::new(MOUNTAIN_CAR_V0.max_episode_steps),
        }
    }

    fn set_state(&mut self, state: [f64; 2]) {
        self.state = state;
        self.obs = state.map(|v| v as f32);
    }
}

impl Environment for MountainCar {
    fn spec(&self) -> &'static EnvSpec {
        &MOUNTAIN_CAR_V0
    }

    fn reset(&mut self, seed: Option<u64>) {
        self.clock.start(seed);
        let position = self.clock.rng.uniform(RESET_LOW, RESET_HIGH);
        self.set_state([position, 0.0]);
    }

    fn reset_to(&mut self, state: &[f64]) -> Result<(), EnvError> {
        check_state(&MOUNTAIN_CAR_V0, state)?;
        self.clock.start(None);
        self.set_state([state[0], state[1]]);
        Ok(())
    }

    fn step(&mut self, action: usize) -> Result<StepOutcome, EnvError> {
        self.clock.check_step(&MOUNTAIN_CAR_V0, action)?;
        let [mut position, mut velocity] = self.state;
        velocity += (action as f64 - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = position.clamp(MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        self.set_state([position, velocity]);
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        Ok(self.clock.finish_step(-1.0, terminated))
    }

    fn state(&self) -> &[f64] {
        &self.state
    }

    fn observation(&self) -> &[f32] {
        &self.obs
    }

    fn elapsed_steps(&self) -> u32 {
        self.clock.elapsed
    }

    fn snapshot(&self) -> EnvSnapshot {
        self.clock.snapshot(&MOUNTAIN_CAR_V0, &self.state)
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let state = self.clock.restore(&MOUNTAIN_CAR_V0, snapshot)?;
        self.set_state([state[0], state[1]]);
        Ok(())
    }

    fn is_running(&self) -> bool {
        self.clock.running
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_is_clipped_to_max_speed() {
        let mut car = MountainCar::new();
        car.reset_to(&[-0.5, MAX_SPEED]).unwrap();
        car.step(2).unwrap();
        assert_eq!(car.state()[1], MAX_SPEED);
        assert_eq!(car.state()[0], -0.5 + MAX_SPEED);
    }

    #[test]
    fn hitting_the_left_wall_stops_the_car() {
        let mut car = MountainCar::new();
        car.reset_to(&[-1.19, -0.05]).unwrap();
        car.step(0).unwrap();
        assert_eq!(car.state(), [MIN_POSITION, 0.0]);
    }
}
