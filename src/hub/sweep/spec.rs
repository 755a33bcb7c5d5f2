//! The sweep spec and its expansion into trials. A *setting* is one explicit setting × one grid point
//! × one random sample (each part optional); a *trial* is a setting × a seed. Paths like
//! `approximator.tm.clauses` address the agent configuration (the base preset merged with the base
//! patch); every value of every axis is applied and validated before anything runs, and an error names
//! the path.
//!
//! ```json
//! {"name": "tm-clauses",
//!  "base": {"preset": "cartpole-tm", "config": {"training": {"batch_size": 16}}},
//!  "grid": {"approximator.tm.clauses": [250, 500, 1000], "approximator.tm.T": [1000, 5000]},
//!  "random": {"samples": 8, "params": {"approximator.tm.s": {"log_uniform": [1.5, 10]}}},
//!  "seeds": [1, 2, 3, 4, 5],
//!  "budget": {"steps": 50000}, "eval_episodes": 100}
//! ```

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::hub::job::{Budget, TrainRequest, Whole};
use crate::rl::presets;
use crate::rl::{AgentConfig, ValidConfig};
use crate::tm::random::TmRng;

/// Most trials one sweep may have.
pub const MAX_TRIALS: usize = 10_000;
/// Most seeds one sweep may list.
pub const MAX_SEEDS: usize = 1000;

/// A spec value that is wrong, with the JSON path of the spec field it is at.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct SpecError {
    /// Where in the spec, e.g. `grid.approximator.tm.clauses[2]`.
    pub path: String,
    /// What is wrong.
    pub message: String,
}

fn spec_error(path: impl Into<String>, message: impl Into<String>) -> SpecError {
    SpecError {
        path: path.into(),
        message: message.into(),
    }
}

/// What every trial starts from: a preset, a configuration patch over it, or a whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Base {
    /// A preset name.
    #[serde(
        default,
        deserialize_with = "crate::hub::job::not_null",
        skip_serializing_if = "Option::is_none"
    )]
    pub preset: Option<String>,
    /// A merge patch over the preset, or a whole configuration without one.
    #[serde(
        default,
        deserialize_with = "crate::hub::job::not_null",
        skip_serializing_if = "Option::is_none"
    )]
    pub config: Option<Value>,
}

/// How a random parameter is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform over [low, high).
    Uniform([f64; 2]),
    /// Log-uniform over [low, high), both positive.
    LogUniform([f64; 2]),
    /// A whole number uniform over low..=high.
    IntUniform([i64; 2]),
    /// One of the listed values, each equally likely.
    Choice(Vec<Value>),
}

impl Distribution {
    fn check(&self, path: &str) -> Result<(), SpecError> {
        match self {
            Distribution::Uniform([lo, hi]) if !(lo.is_finite() && hi.is_finite() && lo < hi) => {
                Err(spec_error(path, "uniform needs finite low < high"))
            }
            Distribution::LogUniform([lo, hi]) if !(*lo > 0.0 && hi.is_finite() && lo < hi) => {
                Err(spec_error(path, "log_uniform needs 0 < low < high"))
            }
            Distribution::IntUniform([lo, hi]) if lo > hi => {
                Err(spec_error(path, "int_uniform needs low ≤ high"))
            }
            Distribution::Choice(values) if values.is_empty() => {
                Err(spec_error(path, "choice needs at least one value"))
            }
            _ => Ok(()),
        }
    }

    /// The values at the ends of the range (every value of a choice), to validate before drawing.
    fn extremes(&self) -> Vec<Value> {
        match self {
            Distribution::Uniform([lo, hi]) | Distribution::LogUniform([lo, hi]) => {
                vec![Value::from(*lo), Value::from(*hi)]
            }
            Distribution::IntUniform([lo, hi]) => vec![Value::from(*lo), Value::from(*hi)],
            Distribution::Choice(values) => values.clone(),
        }
    }

    fn draw(&self, rng: &mut TmRng) -> Value {
        match self {
            Distribution::Uniform([lo, hi]) => Value::from(rng.random_range(*lo..*hi)),
            Distribution::LogUniform([lo, hi]) => {
                Value::from(rng.random_range(lo.ln()..hi.ln()).exp())
            }
            Distribution::IntUniform([lo, hi]) => Value::from(rng.random_range(*lo..=*hi)),
            Distribution::Choice(values) => values[rng.random_range(0..values.len())].clone(),
        }
    }
}

/// Random settings: `samples` draws of every parameter, from a stream seeded by `seed`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSearch {
    /// How many settings to draw.
    pub samples: usize,
    /// Path → distribution.
    pub params: BTreeMap<String, Distribution>,
    /// Seed of the draws (the same seed gives the same settings).
    #[serde(default)]
    pub seed: u64,
}

/// How much each trial trains: `{"steps": n}` or `{"episodes": n}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetSpec {
    /// Environment steps per trial.
    #[serde(
        default,
        deserialize_with = "crate::hub::job::not_null",
        skip_serializing_if = "Option::is_none"
    )]
    pub steps: Option<Whole>,
    /// Or episodes per trial.
    #[serde(
        default,
        deserialize_with = "crate::hub::job::not_null",
        skip_serializing_if = "Option::is_none"
    )]
    pub episodes: Option<Whole>,
}

/// A sweep as users write it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// A name for people.
    pub name: String,
    /// What every trial starts from.
    pub base: Base,
    /// Explicit settings (path → value each), crossed with the grid and the random samples.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub settings: Vec<BTreeMap<String, Value>>,
    /// Path → the values to try; every combination is a grid point.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub grid: BTreeMap<String, Vec<Value>>,
    /// Random settings.
    #[serde(
        default,
        deserialize_with = "crate::hub::job::not_null",
        skip_serializing_if = "Option::is_none"
    )]
    pub random: Option<RandomSearch>,
    /// The seeds every setting runs with (`config.seed`).
    pub seeds: Vec<u64>,
    /// How much each trial trains.
    pub budget: BudgetSpec,
    /// Greedy episodes of each trial's final evaluation.
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: u32,
    /// Greedy evaluation every this many episodes during a trial (0: only the final one).
    #[serde(default)]
    pub eval_every: u64,
    /// Keep each finished trial's agent (it counts toward the server's agent limit); by default a
    /// finished trial becomes a result row with its learning curve and its agent is removed.
    #[serde(default)]
    pub keep_agents: bool,
    /// Where the trials run: the server's own workers (the default) or a Slurm job array.
    #[serde(default, skip_serializing_if = "Executor::is_local")]
    pub executor: Executor,
}

/// Where a sweep's trials run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Executor {
    /// On the hub's worker slots, as ordinary agents.
    #[default]
    Local,
    /// As a Slurm job array over a plan directory every node shares (`clausal sweep trial` per
    /// task); needs a server started with a sweep directory, on a host where `sbatch` runs.
    Slurm,
}

impl Executor {
    /// Whether this is the default executor.
    pub fn is_local(&self) -> bool {
        *self == Executor::Local
    }
}

fn default_eval_episodes() -> u32 {
    100
}

/// One setting: the value of every swept path.
pub type Values = BTreeMap<String, Value>;

/// A trial: a setting with a seed, and its full configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// Position in the sweep, from 0.
    pub index: usize,
    /// The setting it belongs to.
    pub setting: usize,
    /// Its seed.
    pub seed: u64,
    /// The resolved configuration, seed included.
    pub config: ValidConfig,
}

/// A checked spec expanded into settings and trials.
#[derive(Debug, Clone, PartialEq)]
pub struct Expansion {
    /// Every setting's values, in order.
    pub settings: Vec<Values>,
    /// Every trial: settings in order, each with every seed in order.
    pub trials: Vec<Trial>,
    /// The training request of every trial.
    pub request: TrainRequest,
}

/// Why a trial's configuration could not be made.
#[derive(Debug, thiserror::Error)]
enum TrialConfigError {
    /// A path does not name a field of the configuration.
    #[error("{0}")]
    Path(String),
    /// The values do not deserialize into a configuration.
    #[error("{0}")]
    Shape(#[from] serde_json::Error),
    /// The configuration is invalid.
    #[error("{0}")]
    Invalid(#[from] crate::rl::ConfigError),
}

/// Sets the value at a dotted path in a configuration document; the parent object must exist.
fn set_path(document: &mut Value, path: &str, value: Value) -> Result<(), TrialConfigError> {
    let mut parts = path.split('.').peekable();
    let mut node = document;
    let refuse = |why: String| TrialConfigError::Path(why);
    while let Some(part) = parts.next() {
        if part.is_empty() {
            return Err(refuse("empty path segment".into()));
        }
        let Value::Object(map) = node else {
            return Err(refuse(format!(
                "{part:?} is inside a value that is not an object"
            )));
        };
        if parts.peek().is_none() {
            map.insert(part.to_string(), value);
            return Ok(());
        }
        node = map
            .get_mut(part)
            .ok_or_else(|| refuse(format!("unknown path: the configuration has no {part:?}")))?;
    }
    Err(refuse("empty path".into()))
}

/// The configuration `base` with `values` applied, checked.
fn configure(base: &Value, values: &Values, seed: u64) -> Result<ValidConfig, TrialConfigError> {
    let mut document = base.clone();
    for (path, value) in values {
        set_path(&mut document, path, value.clone())?;
    }
    set_path(&mut document, "seed", Value::from(seed))?;
    let config: AgentConfig = serde_json::from_value(document)?;
    Ok(ValidConfig::parse(config)?)
}

/// Checks one path's value alone on the base configuration.
fn check_one(base: &Value, path: &str, value: &Value, seed: u64) -> Result<(), TrialConfigError> {
    configure(
        base,
        &Values::from([(path.to_string(), value.clone())]),
        seed,
    )
    .map(|_| ())
}

impl SweepSpec {
    /// The training request of every trial.
    pub fn request(&self) -> Result<TrainRequest, SpecError> {
        let budget = Budget::parse(
            self.budget.episodes.map(|w| w.0),
            self.budget.steps.map(|w| w.0),
        )
        .map_err(|m| spec_error("budget", m.to_string()))?;
        TrainRequest::new(budget, self.eval_every, self.eval_episodes)
            .map_err(|m| spec_error("eval_episodes", m.to_string()))
    }

    /// Checks everything and expands the spec into settings and trials.
    pub fn expand(&self) -> Result<Expansion, SpecError> {
        if self.name.is_empty() || self.name.chars().count() > 128 {
            return Err(spec_error("name", "must be 1 to 128 characters"));
        }
        let request = self.request()?;
        if self.seeds.is_empty() || self.seeds.len() > MAX_SEEDS {
            return Err(spec_error("seeds", format!("give 1 to {MAX_SEEDS} seeds")));
        }
        let mut unique = self.seeds.clone();
        unique.sort_unstable();
        unique.dedup();
        if unique.len() != self.seeds.len() {
            return Err(spec_error("seeds", "seeds must be distinct"));
        }
        let base = presets::resolve(self.base.preset.as_deref(), self.base.config.as_ref())
            .map_err(|e| spec_error("base", e.to_string()))?;
        let base = serde_json::to_value(&*base).expect("configurations serialize");
        let first_seed = self.seeds[0];

        // Every axis value alone must give a valid configuration.
        for (i, setting) in self.settings.iter().enumerate() {
            if setting.is_empty() {
                return Err(spec_error(
                    format!("settings[{i}]"),
                    "a setting names at least one path",
                ));
            }
            for (path, value) in setting {
                check_one(&base, path, value, first_seed)
                    .map_err(|m| spec_error(format!("settings[{i}].{path}"), m.to_string()))?;
            }
            configure(&base, setting, first_seed)
                .map_err(|m| spec_error(format!("settings[{i}]"), m.to_string()))?;
        }
        for (path, values) in &self.grid {
            if values.is_empty() {
                return Err(spec_error(
                    format!("grid.{path}"),
                    "an axis needs at least one value",
                ));
            }
            for (i, value) in values.iter().enumerate() {
                check_one(&base, path, value, first_seed)
                    .map_err(|m| spec_error(format!("grid.{path}[{i}]"), m.to_string()))?;
            }
        }
        if let Some(random) = &self.random {
            if random.samples == 0 {
                return Err(spec_error("random.samples", "must be at least 1"));
            }
            if random.params.is_empty() {
                return Err(spec_error("random.params", "name at least one parameter"));
            }
            for (path, distribution) in &random.params {
                let at = format!("random.params.{path}");
                distribution.check(&at)?;
                for value in distribution.extremes() {
                    check_one(&base, path, &value, first_seed)
                        .map_err(|m| spec_error(&at, m.to_string()))?;
                }
            }
        }

        let parts = [
            self.settings.len().max(1),
            self.grid.values().map(Vec::len).product::<usize>(),
            self.random.as_ref().map_or(1, |r| r.samples),
        ];
        let n_settings = parts.iter().try_fold(1usize, |n, &k| n.checked_mul(k));
        let n_trials = n_settings.and_then(|n| n.checked_mul(self.seeds.len()));
        match n_trials {
            Some(n) if n <= MAX_TRIALS => {}
            _ => {
                return Err(spec_error(
                    "seeds",
                    format!("settings × seeds is more than {MAX_TRIALS} trials"),
                ));
            }
        }

        let settings = self.settings_in_order();
        let mut trials = Vec::with_capacity(settings.len() * self.seeds.len());
        for (s, values) in settings.iter().enumerate() {
            for &seed in &self.seeds {
                let config = configure(&base, values, seed).map_err(|m| {
                    let paths: Vec<&str> = values.keys().map(String::as_str).collect();
                    spec_error(format!("setting {s} ({})", paths.join(", ")), m.to_string())
                })?;
                trials.push(Trial {
                    index: trials.len(),
                    setting: s,
                    seed,
                    config,
                });
            }
        }
        Ok(Expansion {
            settings,
            trials,
            request,
        })
    }

    /// Every setting's values: explicit settings × grid points (last axis fastest) × random samples.
    fn settings_in_order(&self) -> Vec<Values> {
        let explicit = if self.settings.is_empty() {
            vec![Values::new()]
        } else {
            self.settings.clone()
        };
        let mut grid = vec![Values::new()];
        for (path, values) in &self.grid {
            grid = grid
                .into_iter()
                .flat_map(|point| {
                    values.iter().map(move |v| {
                        let mut next = point.clone();
                        next.insert(path.clone(), v.clone());
                        next
                    })
                })
                .collect();
        }
        let samples: Vec<Values> = match &self.random {
            None => vec![Values::new()],
            Some(random) => {
                let mut rng = TmRng::seed_from_u64(random.seed ^ 0x5eed_5eed);
                (0..random.samples)
                    .map(|_| {
                        random
                            .params
                            .iter()
                            .map(|(p, d)| (p.clone(), d.draw(&mut rng)))
                            .collect()
                    })
                    .collect()
            }
        };
        let mut out = Vec::new();
        for e in &explicit {
            for g in &grid {
                for r in &samples {
                    let mut values = e.clone();
                    values.extend(g.clone());
                    values.extend(r.clone());
                    out.push(values);
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn spec(extra: Value) -> Result<Expansion, SpecError> {
        let mut doc = json!({
            "name": "t",
            "base": {"preset": "cartpole-tm"},
            "seeds": [1, 2],
            "budget": {"steps": 1000}
        });
        crate::rl::presets::merge_patch(&mut doc, &extra);
        let spec: SweepSpec =
            serde_json::from_value(doc).map_err(|e| spec_error("", e.to_string()))?;
        spec.expand()
    }

    #[test]
    fn grid_times_random_times_seeds_is_deterministic() {
        let extra = json!({
            "grid": {"approximator.tm.clauses": [50, 100, 200], "approximator.tm.T": [100, 400]},
            "random": {"samples": 4, "seed": 9, "params": {
                "approximator.tm.s": {"log_uniform": [1.5, 10.0]},
                "training.n_step": {"int_uniform": [1, 8]}}}
        });
        let a = spec(extra.clone()).unwrap();
        assert_eq!(a.settings.len(), 3 * 2 * 4);
        assert_eq!(a.trials.len(), 3 * 2 * 4 * 2);
        assert_eq!(a, spec(extra).unwrap(), "same spec, same trials");
        let first = &a.trials[0];
        assert_eq!((first.index, first.setting, first.seed), (0, 0, 1));
        assert_eq!(a.trials[1].seed, 2);
        assert_eq!(a.trials[2].setting, 1);
        for t in &a.trials {
            let values = &a.settings[t.setting];
            let tm = t.config.approximator.tm_parts().unwrap().1;
            assert_eq!(Value::from(tm.clauses), values["approximator.tm.clauses"]);
            assert!((1.5..10.0).contains(&tm.s));
            assert!((1..=8).contains(&t.config.training.n_step));
            assert_eq!(t.config.seed, t.seed);
        }
        let other_seed = spec(json!({"random": {"samples": 4, "seed": 10, "params": {
            "approximator.tm.s": {"log_uniform": [1.5, 10.0]}}}}))
        .unwrap();
        let same_seed = spec(json!({"random": {"samples": 4, "seed": 9, "params": {
            "approximator.tm.s": {"log_uniform": [1.5, 10.0]}}}}))
        .unwrap();
        assert_ne!(other_seed.settings, same_seed.settings);
    }

    #[test]
    fn bad_specs_name_the_path() {
        let cases = [
            (
                json!({"grid": {"approximator.tm.nope": [1]}}),
                "grid.approximator.tm.nope[0]",
            ),
            (
                json!({"grid": {"approximator.tm.clauses": ["many"]}}),
                "grid.approximator.tm.clauses[0]",
            ),
            (
                json!({"grid": {"approximator.tm.clauses": [0]}}),
                "grid.approximator.tm.clauses[0]",
            ),
            (
                json!({"grid": {"approximator.tm.clauses": []}}),
                "grid.approximator.tm.clauses",
            ),
            (
                json!({"grid": {"nothing.here": [1]}}),
                "grid.nothing.here[0]",
            ),
            (
                json!({"random": {"samples": 2, "params": {"approximator.tm.s": {"log_uniform": [0.0, 3.0]}}}}),
                "random.params.approximator.tm.s",
            ),
            (
                json!({"random": {"samples": 2, "params": {"approximator.tm.s": {"uniform": [0.5, 3.0]}}}}),
                "random.params.approximator.tm.s",
            ),
            (
                json!({"random": {"samples": 0, "params": {"approximator.tm.s": {"uniform": [1.5, 3.0]}}}}),
                "random.samples",
            ),
            (json!({"budget": {"steps": 0}}), "budget"),
            (json!({"budget": {"steps": 10, "episodes": 10}}), "budget"),
            (json!({"budget": {"steps": 100_000_001u64}}), "budget"),
            (json!({"seeds": []}), "seeds"),
            (json!({"seeds": [1, 1]}), "seeds"),
            (json!({"eval_episodes": 0}), "eval_episodes"),
            (json!({"base": {"preset": "nope"}}), "base"),
            (
                json!({"grid": {"approximator.tm.clauses": (1..=101).collect::<Vec<_>>(), "approximator.tm.T": (1..=101).collect::<Vec<_>>()}}),
                "seeds",
            ),
            (
                json!({"settings": [{"approximator.tm.T": -1}]}),
                "settings[0].approximator.tm.T",
            ),
        ];
        for (extra, path) in cases {
            let err = spec(extra.clone()).expect_err(&extra.to_string());
            assert_eq!(err.path, path, "{extra}: {err}");
        }
    }
}
