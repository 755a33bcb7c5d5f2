//! Training requests, parsed at the edge into types that can only hold a valid request: a budget of
//! episodes or steps (never both, never zero), an evaluation cadence and size. A [`Job`] is a request
//! under way, anchored at the counters where it began, so its remaining budget and its evaluation
//! cadence survive pauses and restarts unchanged.

use std::num::NonZeroU64;

use serde::{Deserialize, Deserializer, Serialize};

/// Largest episode or step budget one request may ask for.
pub const MAX_BUDGET: u64 = 100_000_000;

/// How much a request trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Budget {
    /// This many more episodes.
    Episodes(NonZeroU64),
    /// This many more environment steps (the episode under way finishes).
    Steps(NonZeroU64),
}

impl Budget {
    /// A budget from the two optional fields of a request body.
    pub fn parse(episodes: Option<u64>, steps: Option<u64>) -> Result<Self, String> {
        let checked = |n: u64| {
            if n > MAX_BUDGET {
                return Err(format!("at most {MAX_BUDGET} episodes or steps"));
            }
            NonZeroU64::new(n).ok_or_else(|| "episodes and steps must be at least 1".to_string())
        };
        match (episodes, steps) {
            (Some(_), Some(_)) => Err("give episodes or steps, not both".into()),
            (None, None) => Err("give episodes or steps".into()),
            (Some(n), None) => checked(n).map(Budget::Episodes),
            (None, Some(n)) => checked(n).map(Budget::Steps),
        }
    }

    /// Whether `episodes` and `steps` done within the job spend this budget.
    pub fn spent(self, episodes: u64, steps: u64) -> bool {
        match self {
            Budget::Episodes(n) => episodes >= n.get(),
            Budget::Steps(n) => steps >= n.get(),
        }
    }

    /// What is left after `episodes` and `steps`; `None` when spent.
    pub fn left(self, episodes: u64, steps: u64) -> Option<Budget> {
        match self {
            Budget::Episodes(n) => {
                NonZeroU64::new(n.get().saturating_sub(episodes)).map(Budget::Episodes)
            }
            Budget::Steps(n) => NonZeroU64::new(n.get().saturating_sub(steps)).map(Budget::Steps),
        }
    }
}

/// For an optional request field that may be left out but not given as `null` (the API's schema
/// says which fields are optional; none is nullable): use with `#[serde(default, deserialize_with)]`.
pub fn not_null<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    deserializer: D,
) -> Result<Option<T>, D::Error> {
    match Option::<T>::deserialize(deserializer)? {
        None => Err(serde::de::Error::custom(
            "null is not a value here; leave the field out instead",
        )),
        some => Ok(some),
    }
}

/// A whole number from JSON: an unsigned integer, or a float with no fractional part (`133.0`), which
/// JSON Schema's `integer` also accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(transparent)]
pub struct Whole(pub u64);

impl<'de> Deserialize<'de> for Whole {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = Whole;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a non-negative whole number")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Whole, E> {
                Ok(Whole(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Whole, E> {
                u64::try_from(v).map(Whole).map_err(|_| {
                    E::custom(format!("expected a non-negative whole number, got {v}"))
                })
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Whole, E> {
                if v.fract() == 0.0 && (0.0..1.8e19).contains(&v) {
                    Ok(Whole(v as u64))
                } else {
                    Err(E::custom(format!(
                        "expected a non-negative whole number, got {v}"
                    )))
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// The JSON form of a training request, as clients send it.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrainRequestBody {
    #[serde(
        default,
        deserialize_with = "crate::hub::job::not_null",
        skip_serializing_if = "Option::is_none"
    )]
    episodes: Option<Whole>,
    #[serde(
        default,
        deserialize_with = "crate::hub::job::not_null",
        skip_serializing_if = "Option::is_none"
    )]
    steps: Option<Whole>,
    #[serde(default = "zero")]
    eval_every: Whole,
    #[serde(default = "default_eval_episodes")]
    eval_episodes: Whole,
}

fn zero() -> Whole {
    Whole(0)
}
/// Episodes per evaluation when a request does not say.
pub const DEFAULT_EVAL_EPISODES: u32 = 20;

fn default_eval_episodes() -> Whole {
    Whole(u64::from(DEFAULT_EVAL_EPISODES))
}

/// A valid training request: the budget and the evaluation cadence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "TrainRequestBody", into = "TrainRequestBody")]
pub struct TrainRequest {
    /// How much to train.
    pub budget: Budget,
    /// Greedy evaluation every this many episodes of the job (0: only at the end).
    pub eval_every: u64,
    /// Episodes per evaluation, in 1..=1000.
    pub eval_episodes: u32,
}

impl TrainRequest {
    /// A request for `budget` with evaluations of `eval_episodes` every `eval_every` episodes.
    pub fn new(budget: Budget, eval_every: u64, eval_episodes: u32) -> Result<Self, String> {
        crate::count::Count::parse("eval_episodes", eval_episodes.into())
            .map_err(|e| e.to_string())?;
        Ok(Self {
            budget,
            eval_every,
            eval_episodes,
        })
    }
}

impl TryFrom<TrainRequestBody> for TrainRequest {
    type Error = String;

    fn try_from(body: TrainRequestBody) -> Result<Self, String> {
        let budget = Budget::parse(body.episodes.map(|w| w.0), body.steps.map(|w| w.0))?;
        let eval_episodes = u32::try_from(body.eval_episodes.0).unwrap_or(u32::MAX);
        Self::new(budget, body.eval_every.0, eval_episodes)
    }
}

impl From<TrainRequest> for TrainRequestBody {
    fn from(request: TrainRequest) -> Self {
        let (episodes, steps) = match request.budget {
            Budget::Episodes(n) => (Some(Whole(n.get())), None),
            Budget::Steps(n) => (None, Some(Whole(n.get()))),
        };
        Self {
            episodes,
            steps,
            eval_every: Whole(request.eval_every),
            eval_episodes: Whole(u64::from(request.eval_episodes)),
        }
    }
}

/// A training request under way: the request and the trainer's counters when it began.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Job {
    /// The request as given.
    pub request: TrainRequest,
    /// Training episodes completed when the job began.
    pub start_episodes: u64,
    /// Environment steps completed when the job began.
    pub start_steps: u64,
}

impl Job {
    /// A job for `request` starting at the given counters.
    pub fn start(request: TrainRequest, episodes: u64, steps: u64) -> Self {
        Self {
            request,
            start_episodes: episodes,
            start_steps: steps,
        }
    }

    /// Whether the trainer at these counters has spent the budget.
    pub fn spent(&self, episodes: u64, steps: u64) -> bool {
        self.request.budget.spent(
            episodes.saturating_sub(self.start_episodes),
            steps.saturating_sub(self.start_steps),
        )
    }

    /// What remains of the request at these counters (`None` when spent): what a client sees.
    pub fn remaining(&self, episodes: u64, steps: u64) -> Option<TrainRequest> {
        let budget = self.request.budget.left(
            episodes.saturating_sub(self.start_episodes),
            steps.saturating_sub(self.start_steps),
        )?;
        Some(TrainRequest {
            budget,
            ..self.request
        })
    }

    /// Whether an evaluation is due after training episode `episode` (periodic ones only; the final
    /// evaluation runs when the budget is spent).
    pub fn evaluation_due(&self, episode: u64) -> bool {
        let every = self.request.eval_every;
        every > 0 && (episode.saturating_sub(self.start_episodes)).is_multiple_of(every)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(json: &str) -> Result<TrainRequest, String> {
        serde_json::from_str(json).map_err(|e| e.to_string())
    }

    #[test]
    fn a_request_has_exactly_one_positive_budget() {
        assert!(parse(r#"{"episodes": 0}"#).is_err());
        assert!(parse(r#"{"episodes": 5, "steps": 5}"#).is_err());
        assert!(parse(r#"{}"#).is_err());
        assert!(parse(r#"{"episodes": -3}"#).is_err());
        assert!(parse(r#"{"steps": 100000001}"#).is_err());
        assert!(parse(r#"{"episodes": 2.5}"#).is_err());
        assert!(parse(r#"{"episodes": 3, "eval_episodes": 0}"#).is_err());
        assert!(parse(r#"{"episodes": 3, "colour": 1}"#).is_err());
        let r = parse(r#"{"episodes": 133.0, "eval_every": 10}"#).unwrap();
        assert_eq!(r.budget, Budget::Episodes(NonZeroU64::new(133).unwrap()));
        assert_eq!((r.eval_every, r.eval_episodes), (10, 20));
    }

    #[test]
    fn a_request_serializes_as_clients_write_it() {
        let r = parse(r#"{"steps": 50}"#).unwrap();
        assert_eq!(
            serde_json::to_value(r).unwrap(),
            serde_json::json!({"steps": 50, "eval_every": 0, "eval_episodes": 20})
        );
    }

    #[test]
    fn a_job_counts_from_where_it_began() {
        let request = parse(r#"{"episodes": 10, "eval_every": 4}"#).unwrap();
        let job = Job::start(request, 100, 5000);
        assert!(!job.spent(109, 9000));
        assert!(job.spent(110, 9000));
        let left = job.remaining(103, 6000).unwrap();
        assert_eq!(left.budget, Budget::Episodes(NonZeroU64::new(7).unwrap()));
        assert!(job.remaining(110, 6000).is_none());
        assert!(job.evaluation_due(104) && job.evaluation_due(108) && !job.evaluation_due(105));
    }
}
