//! Exploration schedules: ε as a function of the episode or step count.
//!
//! * Exponential decay (thesis eq. 3.5): ε = max(ε_min, ε_max · Δε^n).
//! * Stretched exponential decay (thesis eq. 3.6 in the form its code computes):
//!   ε = 1.1 − (1 / cosh(exp(−(n − α·N)/(β·N))) + n·δ/N), clipped to [ε_min, ε_max], N the horizon.
//! * Linear: from `start` to `end` over `duration`, then constant.

use serde::{Deserialize, Serialize};

use super::config_error::ConfigError;

/// What the schedule counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Per {
    /// Completed training episodes.
    #[default]
    Episode,
    /// Environment steps.
    Step,
}

/// An ε schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Schedule {
    /// ε never changes.
    Constant {
        /// The value.
        epsilon: f64,
    },
    /// Eq. 3.5.
    Exponential {
        /// ε at n = 0.
        eps_max: f64,
        /// Floor.
        eps_min: f64,
        /// Δε, the factor per unit.
        decay: f64,
        /// Episodes or steps.
        #[serde(default)]
        per: Per,
    },
    /// Eq. 3.6.
    StretchedExponential {
        /// α: where the transition from exploring to exploiting sits, as a fraction of the horizon.
        alpha: f64,
        /// β: the slope of the transition.
        beta: f64,
        /// δ: the steepness of the tails.
        delta: f64,
        /// Floor.
        eps_min: f64,
        /// Ceiling.
        eps_max: f64,
        /// N, the number of units the decay is stretched over.
        horizon: u64,
        /// Episodes or steps.
        #[serde(default)]
        per: Per,
    },
    /// Linear interpolation.
    Linear {
        /// ε at n = 0.
        start: f64,
        /// ε from n = duration on.
        end: f64,
        /// Units over which ε moves from start to end.
        duration: u64,
        /// Episodes or steps.
        #[serde(default)]
        per: Per,
    },
}

/// The error for exploration field `name`.
fn invalid(name: &str, message: String) -> ConfigError {
    ConfigError {
        field: format!("exploration.{name}"),
        message,
    }
}

fn check_probability(name: &str, v: f64) -> Result<(), ConfigError> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(invalid(name, format!("must be in [0, 1], got {v}")))
    }
}

impl Schedule {
    /// ε after `episodes` completed episodes and `steps` environment steps.
    pub fn epsilon(&self, episodes: u64, steps: u64) -> f64 {
        let unit = |per: &Per| match per {
            Per::Episode => episodes as f64,
            Per::Step => steps as f64,
        };
        match self {
            Schedule::Constant { epsilon } => *epsilon,
            Schedule::Exponential {
                eps_max,
                eps_min,
                decay,
                per,
            } => (eps_max * decay.powf(unit(per))).max(*eps_min),
            Schedule::StretchedExponential {
                alpha,
                beta,
                delta,
                eps_min,
                eps_max,
                horizon,
                per,
            } => {
                let n = unit(per);
                let big_n = *horizon as f64;
                let inner = (-(n - alpha * big_n) / (beta * big_n)).exp();
                let eps = 1.1 - (1.0 / inner.cosh() + n * delta / big_n);
                eps.clamp(*eps_min, *eps_max)
            }
            Schedule::Linear {
                start,
                end,
                duration,
                per,
            } => {
                let f = if *duration == 0 {
                    1.0
                } else {
                    (unit(per) / *duration as f64).min(1.0)
                };
                start + (end - start) * f
            }
        }
    }

    /// Checks every parameter, naming the field (`exploration.…`) that is wrong.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self {
            Schedule::Constant { epsilon } => check_probability("epsilon", *epsilon),
            Schedule::Exponential {
                eps_max,
                eps_min,
                decay,
                ..
            } => {
                check_probability("eps_max", *eps_max)?;
                check_probability("eps_min", *eps_min)?;
                check_probability("decay", *decay)
            }
            Schedule::StretchedExponential {
                alpha,
                beta,
                delta,
                eps_min,
                eps_max,
                horizon,
                ..
            } => {
                check_probability("alpha", *alpha)?;
                check_probability("delta", *delta)?;
                check_probability("eps_min", *eps_min)?;
                check_probability("eps_max", *eps_max)?;
                if !(*beta > 0.0 && *beta <= 1.0) {
                    return Err(invalid("beta", format!("must be in (0, 1], got {beta}")));
                }
                if *horizon == 0 {
                    return Err(invalid("horizon", "must be at least 1".into()));
                }
                Ok(())
            }
            Schedule::Linear { start, end, .. } => {
                check_probability("start", *start)?;
                check_probability("end", *end)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-3
    }

    #[test]
    fn exponential_decay_at_known_points() {
        let s = Schedule::Exponential {
            eps_max: 1.0,
            eps_min: 0.01,
            decay: 0.99,
            per: Per::Episode,
        };
        assert_eq!(s.epsilon(0, 0), 1.0);
        assert!(close(s.epsilon(100, 0), 0.366));
        assert!(close(s.epsilon(300, 0), 0.049));
        assert_eq!(s.epsilon(1000, 0), 0.01);
    }

    #[test]
    fn stretched_exponential_decay_matches_the_thesis_curve() {
        let s = Schedule::StretchedExponential {
            alpha: 0.4,
            beta: 0.3,
            delta: 0.3,
            eps_min: 0.01,
            eps_max: 1.0,
            horizon: 1000,
            per: Per::Episode,
        };
        // 1.1 − (1/cosh(e^{4/3}) + 0) = 1.055 before clipping.
        assert_eq!(s.epsilon(0, 0), 1.0);
        assert!(close(s.epsilon(100, 0), 0.939));
        assert!(close(s.epsilon(300, 0), 0.543));
        assert!(close(s.epsilon(500, 0), 0.161));
        assert_eq!(s.epsilon(700, 0), 0.01);
    }

    #[test]
    fn linear_schedule_by_step() {
        let s = Schedule::Linear {
            start: 1.0,
            end: 0.05,
            duration: 1000,
            per: Per::Step,
        };
        assert_eq!(s.epsilon(7, 0), 1.0);
        assert!(close(s.epsilon(0, 500), 0.525));
        assert!(close(s.epsilon(0, 5000), 0.05));
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        assert!(Schedule::Constant { epsilon: 1.5 }.validate().is_err());
        let s = Schedule::StretchedExponential {
            alpha: 0.4,
            beta: 0.0,
            delta: 0.3,
            eps_min: 0.0,
            eps_max: 1.0,
            horizon: 10,
            per: Per::Episode,
        };
        assert!(s.validate().is_err());
    }
}
