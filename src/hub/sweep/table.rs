//! A sweep's results: one [`TrialResult`] per finished trial, and the table that summarises them per
//! setting (mean ± sample standard deviation over seeds of the final evaluation's mean return, mean win
//! rate, steps and wall time), sorted by mean return with the best setting named.

use serde::{Deserialize, Serialize};

use super::spec::Values;
use crate::rl::{EpisodeReport, EvaluationReport};

/// Points kept of a trial's learning curve.
pub const CURVE_POINTS: usize = 200;

/// How a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrialOutcome {
    /// It trained its budget and was evaluated.
    Finished,
    /// Training failed.
    Failed,
}

/// What one trial produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// The trial's index in the sweep.
    pub index: usize,
    /// Its setting.
    pub setting: usize,
    /// Its seed.
    pub seed: u64,
    /// How it ended.
    pub outcome: TrialOutcome,
    /// Why it failed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The final greedy evaluation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluation: Option<EvaluationReport>,
    /// Training episodes.
    pub episodes: u64,
    /// Environment steps.
    pub steps: u64,
    /// Seconds spent training.
    pub wall_s: f64,
    /// Share of (ε-greedy) training episodes won: the thesis's measure.
    #[serde(default)]
    pub training_win_rate: f64,
    /// The training curve: (environment steps, return), at most [`CURVE_POINTS`] points.
    #[serde(default)]
    pub curve: Vec<(u64, f64)>,
}

impl TrialResult {
    /// The result of a trial that could not run.
    pub fn failed(trial: &super::Trial, reason: String) -> Self {
        Self {
            index: trial.index,
            setting: trial.setting,
            seed: trial.seed,
            outcome: TrialOutcome::Failed,
            reason: Some(reason),
            evaluation: None,
            episodes: 0,
            steps: 0,
            wall_s: 0.0,
            training_win_rate: 0.0,
            curve: Vec::new(),
        }
    }
}

/// A learning curve thinned to at most [`CURVE_POINTS`] points, each the mean return of its stretch of
/// episodes at the steps where the stretch ends.
pub fn curve(episodes: &[EpisodeReport]) -> Vec<(u64, f64)> {
    let chunk = episodes.len().div_ceil(CURVE_POINTS).max(1);
    episodes
        .chunks(chunk)
        .map(|c| {
            let mean = c.iter().map(|e| e.episode_return).sum::<f64>() / c.len() as f64;
            (c.last().expect("chunks are not empty").total_steps, mean)
        })
        .collect()
}

/// One setting's summary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The setting's index.
    pub setting: usize,
    /// The value of every swept path.
    pub values: Values,
    /// Seeds whose trial finished.
    pub seeds_done: usize,
    /// Seeds in the sweep.
    pub seeds_total: usize,
    /// Mean over finished seeds of the final evaluation's mean return.
    pub mean_return: Option<f64>,
    /// Sample standard deviation of those means (0 with one seed).
    pub std_return: Option<f64>,
    /// Mean final win rate.
    pub win_rate: Option<f64>,
    /// Mean share of training episodes won.
    pub training_win_rate: Option<f64>,
    /// Mean environment steps trained.
    pub steps: Option<f64>,
    /// Mean seconds spent training.
    pub wall_s: Option<f64>,
    /// The final mean return of each finished seed, as (seed, return).
    pub returns: Vec<(u64, f64)>,
}

/// The results table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// What rows are sorted by (larger is better).
    pub metric: &'static str,
    /// One row per setting, best first; settings without a finished trial last, in order.
    pub rows: Vec<Row>,
    /// The best setting (the first row with a finished trial).
    pub best: Option<usize>,
}

fn mean(xs: impl Iterator<Item = f64> + Clone) -> Option<f64> {
    let n = xs.clone().count();
    (n > 0).then(|| xs.sum::<f64>() / n as f64)
}

/// Summarises `results` per setting.
pub fn table(settings: &[Values], seeds_total: usize, results: &[TrialResult]) -> Table {
    let mut rows: Vec<Row> = settings
        .iter()
        .enumerate()
        .map(|(s, values)| {
            let mut done: Vec<&TrialResult> = results
                .iter()
                .filter(|r| r.setting == s && r.outcome == TrialOutcome::Finished)
                .filter(|r| r.evaluation.is_some())
                .collect();
            done.sort_by_key(|r| r.index);
            let returns: Vec<(u64, f64)> = done
                .iter()
                .map(|r| (r.seed, r.evaluation.as_ref().expect("filtered").mean_return))
                .collect();
            let mean_return = mean(returns.iter().map(|r| r.1));
            let std_return = mean_return.map(|m| {
                let n = returns.len();
                if n < 2 {
                    0.0
                } else {
                    (returns.iter().map(|r| (r.1 - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
                }
            });
            Row {
                setting: s,
                values: values.clone(),
                seeds_done: done.len(),
                seeds_total,
                mean_return,
                std_return,
                win_rate: mean(
                    done.iter()
                        .map(|r| r.evaluation.as_ref().expect("filtered").win_rate),
                ),
                training_win_rate: mean(done.iter().map(|r| r.training_win_rate)),
                steps: mean(done.iter().map(|r| r.steps as f64)),
                wall_s: mean(done.iter().map(|r| r.wall_s)),
                returns,
            }
        })
        .collect();
    rows.sort_by(|a, b| match (a.mean_return, b.mean_return) {
        (Some(x), Some(y)) => y.total_cmp(&x).then(a.setting.cmp(&b.setting)),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => a.setting.cmp(&b.setting),
    });
    let best = rows
        .first()
        .filter(|r| r.mean_return.is_some())
        .map(|r| r.setting);
    Table {
        metric: "mean_return",
        rows,
        best,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(index: usize, setting: usize, seed: u64, ret: f64, win: f64) -> TrialResult {
        TrialResult {
            index,
            setting,
            seed,
            outcome: TrialOutcome::Finished,
            reason: None,
            evaluation: Some(EvaluationReport {
                after_episode: 10,
                total_steps: 1000,
                mean_return: ret,
                std_return: 1.0,
                win_rate: win,
                episodes: 100,
                time: None,
            }),
            episodes: 10,
            steps: 1000 + index as u64,
            wall_s: 2.0,
            training_win_rate: 0.5,
            curve: Vec::new(),
        }
    }

    #[test]
    fn rows_are_means_over_seeds_sorted_best_first() {
        let settings = vec![Values::new(), Values::new(), Values::new()];
        let results = vec![
            result(0, 0, 1, 100.0, 0.0),
            result(1, 0, 2, 200.0, 0.5),
            result(2, 1, 1, 400.0, 1.0),
            result(3, 1, 2, 500.0, 1.0),
            TrialResult {
                outcome: TrialOutcome::Failed,
                evaluation: None,
                ..result(4, 2, 1, 0.0, 0.0)
            },
        ];
        let t = table(&settings, 2, &results);
        assert_eq!(t.best, Some(1));
        assert_eq!(
            t.rows.iter().map(|r| r.setting).collect::<Vec<_>>(),
            [1, 0, 2]
        );
        let best = &t.rows[0];
        assert_eq!(best.mean_return, Some(450.0));
        assert!(
            (best.std_return.unwrap() - 70.710_678).abs() < 1e-5,
            "sample std"
        );
        assert_eq!(best.win_rate, Some(1.0));
        assert_eq!(best.steps, Some(1002.5));
        assert_eq!(best.seeds_done, 2);
        assert_eq!(t.rows[1].win_rate, Some(0.25));
        assert_eq!((t.rows[2].seeds_done, t.rows[2].mean_return), (0, None));
        let one = table(&settings[..1], 1, &results[..1]);
        assert_eq!(one.rows[0].std_return, Some(0.0));
    }

    #[test]
    fn curves_keep_at_most_their_points() {
        let episodes: Vec<EpisodeReport> = (1..=1000)
            .map(|i| EpisodeReport {
                episode: i,
                episode_return: i as f64,
                steps: 10,
                total_steps: 10 * i,
                epsilon: 0.1,
                win: false,
                wall_s: 0.0,
                time: None,
                sub_env: None,
                learning: Default::default(),
            })
            .collect();
        let c = curve(&episodes);
        assert_eq!(c.len(), 200);
        assert_eq!(c[0], (50, 3.0));
        assert_eq!(*c.last().unwrap(), (10_000, 998.0));
        assert_eq!(curve(&episodes[..3]).len(), 3);
    }
}
