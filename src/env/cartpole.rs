//! CartPole (Barto, Sutton & Anderson), as Gymnasium 1.x's `CartPole-v1` and `CartPole-v0`.
//!
//! Euler integration with τ = 0.02 s, the same constants and the same order of floating-point
//! operations as `gymnasium/envs/classic_control/cartpole.py`, so states match Gymnasium's bit for bit.
//! Reward is 1 for every step, including the one that terminates.

use super::{
    EnvError, EnvKind, EnvSnapshot, EnvSpec, Environment, EpisodeClock, FeatureSpec, StepOutcome,
    WinRule, check_state,
};

const GRAVITY: f64 = 9.8;
const MASS_CART: f64 = 1.0;
const MASS_POLE: f64 = 0.1;
const TOTAL_MASS: f64 = MASS_POLE + MASS_CART;
/// Half the pole's length.
const LENGTH: f64 = 0.5;
const POLE_MASS_LENGTH: f64 = MASS_POLE * LENGTH;
const FORCE_MAG: f64 = 10.0;
const TAU: f64 = 0.02;
/// 12 degrees, computed as Gymnasium does: `12 * 2 * math.pi / 360`.
const THETA_THRESHOLD: f64 = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
const X_THRESHOLD: f64 = 2.4;
/// Gymnasium's reset draws every state component from U(-0.05, 0.05).
const RESET_BOUND: f64 = 0.05;

const FEATURES: &[FeatureSpec] = &[
    FeatureSpec {
        name: "cart_position",
        unit: "m",
        low: Some(-2.0 * X_THRESHOLD),
        high: Some(2.0 * X_THRESHOLD),
    },
    FeatureSpec {
        name: "cart_velocity",
        unit: "m/s",
        low: None,
        high: None,
    },
    FeatureSpec {
        name: "pole_angle",
        unit: "rad",
        low: Some(-2.0 * THETA_THRESHOLD),
        high: Some(2.0 * THETA_THRESHOLD),
    },
    FeatureSpec {
        name: "pole_angular_velocity",
        unit: "rad/s",
        low: None,
        high: None,
    },
];

const ACTIONS: &[&str] = &["push_left", "push_right"];

/// `CartPole-v1`: 500-step limit, solved at a mean return of 475.
pub(super) static CARTPOLE_V1: EnvSpec = EnvSpec {
    name: "CartPole-v1",
    family: "cartpole",
    kind: EnvKind::CartPole,
    observations: FEATURES,
    state_names: &[
        "cart_position",
        "cart_velocity",
        "pole_angle",
        "pole_angular_velocity",
    ],
    actions: ACTIONS,
    max_episode_steps: 500,
    solved_threshold: 475.0,
    win: WinRule::ReachTimeLimit,
    reward_per_step: 1.0,
};

/// `CartPole-v0`: 200-step limit, solved at a mean return of 195.
pub(super) static CARTPOLE_V0: EnvSpec = EnvSpec {
    name: "CartPole-v0",
    max_episode_steps: 200,
    solved_threshold: 195.0,
    ..CARTPOLE_V1
};

/// A cart on a track balancing a pole hinged on it.
#[derive(Debug, Clone)]
pub struct CartPole {
    spec: &'static EnvSpec,
    /// `[x, x_dot, theta, theta_dot]` in float64.
    state: [f64; 4],
    /// The float32 view of `state` handed to agents.
    obs: [f32; 4],
    clock: EpisodeClock,
}

impl CartPole {
    /// A CartPole with the given spec's time limit (`CartPole-v1` or `CartPole-v0`).
    pub fn new(spec: &'static EnvSpec) -> Self {
        Self {
            spec,
            state: [0.0; 4],
            obs: [0.0; 4],
            clock: EpisodeClock::new(spec.max_episode_steps),
        }
    }

    fn set_state(&mut self, state: [f64; 4]) {
        self.state = state;
        self.obs = state.map(|v| v as f32);
    }
}

impl Environment for CartPole {
    fn spec(&self) -> &'static EnvSpec {
        self.spec
    }

    fn reset(&mut self, seed: Option<u64>) {
        self.clock.start(seed);
        let rng = &mut self.clock.rng;
        let state = std::array::from_fn(|_| rng.uniform(-RESET_BOUND, RESET_BOUND));
        self.set_state(state);
    }

    fn reset_to(&mut self, state: &[f64]) -> Result<(), EnvError> {
        check_state(self.spec, state)?;
        self.clock.start(None);
        self.set_state([state[0], state[1], state[2], state[3]]);
        Ok(())
    }

    fn step(&mut self, action: usize) -> Result<StepOutcome, EnvError> {
        self.clock.check_step(self.spec, action)?;
        let [x, x_dot, theta, theta_dot] = self.state;
        let force = if action == 1 { FORCE_MAG } else { -FORCE_MAG };
        let costheta = theta.cos();
        let sintheta = theta.sin();
        let temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / TOTAL_MASS));
        let xacc = temp - POLE_MASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
        let next = [
            x + TAU * x_dot,
            x_dot + TAU * xacc,
            theta + TAU * theta_dot,
            theta_dot + TAU * thetaacc,
        ];
        self.set_state(next);
        let [x, _, theta, _] = next;
        // Gymnasium's comparisons, kept literally: a NaN state does not terminate there either.
        #[allow(clippy::manual_range_contains)]
        let terminated = x < -X_THRESHOLD
            || x > X_THRESHOLD
            || theta < -THETA_THRESHOLD
            || theta > THETA_THRESHOLD;
        Ok(self.clock.finish_step(1.0, terminated))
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
        self.clock.snapshot(self.spec, &self.state)
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let state = self.clock.restore(self.spec, snapshot)?;
        self.set_state([state[0], state[1], state[2], state[3]]);
        Ok(())
    }

    fn is_running(&self) -> bool {
        self.clock.running
    }
}
