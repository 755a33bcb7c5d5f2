//! Acrobot (Sutton), as Gymnasium 1.x's `Acrobot-v1`.
//!
//! The "book" dynamics of `gymnasium/envs/classic_control/acrobot.py`, integrated by the module's own
//! single fourth-order Runge–Kutta step over [0, dt] with dt = 0.2 s and the torque appended to the
//! state, with the same constants and order of floating-point operations; angles wrapped to [−π, π],
//! velocities clipped to ±4π and ±9π. A reset draws the state from U(−0.1, 0.1) and casts it to
//! float32, so the first observation's sines and cosines are numpy's float32 ones ([`numpy_f32`]);
//! after the first step the state is float64, as numpy's arithmetic makes it. Reward −1 per step and 0
//! on the step that terminates, when the free end rises above the bar: −cos θ1 − cos(θ1 + θ2) > 1.

use std::f64::consts::PI;

use super::{
    EnvError, EnvKind, EnvSnapshot, EnvSpec, Environment, EpisodeClock, FeatureSpec, StepOutcome,
    WinRule, check_state, numpy_f32,
};

const DT: f64 = 0.2;
const LINK_LENGTH_1: f64 = 1.0;
const LINK_MASS_1: f64 = 1.0;
const LINK_MASS_2: f64 = 1.0;
const LINK_COM_POS_1: f64 = 0.5;
const LINK_COM_POS_2: f64 = 0.5;
const LINK_MOI: f64 = 1.0;
const GRAVITY: f64 = 9.8;
const MAX_VEL_1: f64 = 4.0 * PI;
const MAX_VEL_2: f64 = 9.0 * PI;
const TORQUES: [f64; 3] = [-1.0, 0.0, 1.0];
/// Gymnasium's reset draws every state component from U(-0.1, 0.1).
const RESET_BOUND: f64 = 0.1;

const FEATURES: &[FeatureSpec] = &[
    FeatureSpec {
        name: "cos_theta1",
        unit: "",
        low: Some(-1.0),
        high: Some(1.0),
    },
    FeatureSpec {
        name: "sin_theta1",
        unit: "",
        low: Some(-1.0),
        high: Some(1.0),
    },
    FeatureSpec {
        name: "cos_theta2",
        unit: "",
        low: Some(-1.0),
        high: Some(1.0),
    },
    FeatureSpec {
        name: "sin_theta2",
        unit: "",
        low: Some(-1.0),
        high: Some(1.0),
    },
    FeatureSpec {
        name: "theta1_velocity",
        unit: "rad/s",
        low: Some(-MAX_VEL_1),
        high: Some(MAX_VEL_1),
    },
    FeatureSpec {
        name: "theta2_velocity",
        unit: "rad/s",
        low: Some(-MAX_VEL_2),
        high: Some(MAX_VEL_2),
    },
];

/// `Acrobot-v1`: 500-step limit, solved at a mean return of −100.
pub(super) static ACROBOT_V1: EnvSpec = EnvSpec {
    name: "Acrobot-v1",
    family: "acrobot",
    kind: EnvKind::Acrobot,
    observations: FEATURES,
    state_names: &["theta1", "theta2", "theta1_velocity", "theta2_velocity"],
    actions: &["torque_negative", "torque_zero", "torque_positive"],
    max_episode_steps: 500,
    solved_threshold: -100.0,
    win: WinRule::ReachGoal,
    reward_per_step: -1.0,
};

/// Two links hanging from a pivot, with a motor at the joint between them.
#[derive(Debug, Clone)]
pub struct Acrobot {
    /// `[θ1, θ2, θ̇1, θ̇2]`; float32 values from a reset until the first step.
    state: [f64; 4],
    /// `[cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2]` in float32.
    obs: [f32; 6],
    clock: EpisodeClock,
}

impl Default for Acrobot {
    fn default() -> Self {
        Self::new()
    }
}

impl Acrobot {
    /// An `Acrobot-v1` that needs a reset before stepping.
    pub fn new() -> Self {
        Self {
            state: [0.0; 4],
            obs: [0.0; 6],
            clock: EpisodeClock::new(ACROBOT_V1.max_episode_steps),
        }
    }

    /// Starts from a state as a reset leaves it: rounded to float32, observed in float32.
    fn set_start_state(&mut self, state: [f64; 4]) {
        let s = state.map(|v| v as f32);
        self.state = s.map(f64::from);
        self.obs = [
            numpy_f32::cos(s[0]),
            numpy_f32::sin(s[0]),
            numpy_f32::cos(s[1]),
            numpy_f32::sin(s[1]),
            s[2],
            s[3],
        ];
    }

    /// A float64 state after a step, observed in float64 and rounded to float32.
    fn set_state(&mut self, state: [f64; 4]) {
        self.state = state;
        let [theta1, theta2, velocity1, velocity2] = state;
        self.obs = [
            theta1.cos(),
            theta1.sin(),
            theta2.cos(),
            theta2.sin(),
            velocity1,
            velocity2,
        ]
        .map(|v| v as f32);
    }

    /// Sets the state the clock says the episode is at (the start, or after a step).
    fn restore_state(&mut self, state: [f64; 4]) {
        if self.clock.elapsed == 0 {
            self.set_start_state(state);
        } else {
            self.set_state(state);
        }
    }
}

/// `x * x` as numpy's `x**2` computes it: through the C library's `pow`, which is not always the
/// correctly rounded square. `black_box` keeps the compiler from turning `pow(x, 2)` into `x * x`.
fn square(x: f64) -> f64 {
    x.powf(std::hint::black_box(2.0))
}

/// The time derivative of `[θ1, θ2, θ̇1, θ̇2, torque]` (the book's equations).
fn derivatives(s: [f64; 5]) -> [f64; 5] {
    let [theta1, theta2, dtheta1, dtheta2, torque] = s;
    let m1 = LINK_MASS_1;
    let m2 = LINK_MASS_2;
    let l1 = LINK_LENGTH_1;
    let lc1 = LINK_COM_POS_1;
    let lc2 = LINK_COM_POS_2;
    let i1 = LINK_MOI;
    let i2 = LINK_MOI;
    let g = GRAVITY;
    let d1 = m1 * square(lc1)
        + m2 * (square(l1) + square(lc2) + 2.0 * l1 * lc2 * theta2.cos())
        + i1
        + i2;
    let d2 = m2 * (square(lc2) + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * square(dtheta2) * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * g * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 =
        (torque + d2 / d1 * phi1 - m2 * l1 * lc2 * square(dtheta1) * theta2.sin() - phi2)
            / (m2 * square(lc2) + i2 - square(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0]
}

/// One Runge–Kutta step of length [`DT`], as Gymnasium's `rk4` over `[0, dt]`.
fn rk4(y0: [f64; 5]) -> [f64; 5] {
    let dt = DT - 0.0;
    let dt2 = dt / 2.0;
    let along = |k: [f64; 5], h: f64| std::array::from_fn(|i| y0[i] + h * k[i]);
    let k1 = derivatives(y0);
    let k2 = derivatives(along(k1, dt2));
    let k3 = derivatives(along(k2, dt2));
    let k4 = derivatives(along(k3, dt));
    std::array::from_fn(|i| y0[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Gymnasium's `wrap`: shifts `x` by whole turns into `[low, high]`.
fn wrap(mut x: f64, low: f64, high: f64) -> f64 {
    let turn = high - low;
    while x > high {
        x -= turn;
    }
    while x < low {
        x += turn;
    }
    x
}

/// Gymnasium's `bound`: `min(max(x, low), high)`.
fn bound(x: f64, low: f64, high: f64) -> f64 {
    let at_least = if x < low { low } else { x };
    if at_least > high { high } else { at_least }
}

impl Environment for Acrobot {
    fn spec(&self) -> &'static EnvSpec {
        &ACROBOT_V1
    }

    fn reset(&mut self, seed: Option<u64>) {
        self.clock.start(seed);
        let rng = &mut self.clock.rng;
        let state = std::array::from_fn(|_| rng.uniform(-RESET_BOUND, RESET_BOUND));
        self.set_start_state(state);
    }

    fn reset_to(&mut self, state: &[f64]) -> Result<(), EnvError> {
        check_state(&ACROBOT_V1, state)?;
        self.clock.start(None);
        self.set_start_state([state[0], state[1], state[2], state[3]]);
        Ok(())
    }

    fn step(&mut self, action: usize) -> Result<StepOutcome, EnvError> {
        self.clock.check_step(&ACROBOT_V1, action)?;
        let [theta1, theta2, dtheta1, dtheta2] = self.state;
        let next = rk4([theta1, theta2, dtheta1, dtheta2, TORQUES[action]]);
        let state = [
            wrap(next[0], -PI, PI),
            wrap(next[1], -PI, PI),
            bound(next[2], -MAX_VEL_1, MAX_VEL_1),
            bound(next[3], -MAX_VEL_2, MAX_VEL_2),
        ];
        self.set_state(state);
        let terminated = -state[0].cos() - (state[1] + state[0]).cos() > 1.0;
        let reward = if terminated { 0.0 } else { -1.0 };
        Ok(self.clock.finish_step(reward, terminated))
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
        self.clock.snapshot(&ACROBOT_V1, &self.state)
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        let state = self.clock.restore(&ACROBOT_V1, snapshot)?;
        self.restore_state([state[0], state[1], state[2], state[3]]);
        Ok(())
    }

    fn is_running(&self) -> bool {
        self.clock.running
    }
}
