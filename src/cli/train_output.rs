//! What `clausal train` shows a person at a terminal: a progress bar over the run's budget (share
//! done, rate, time left, the latest episode) while it trains, and a few sentences when it ends.
//! Scripts get JSON instead (`--json`, or a standard output that is not a terminal).

use std::collections::VecDeque;

use clausal::hub::Budget;
use clausal::rl::EpisodeReport;
use clausal::rl::prune::PruneReport;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::Value;

/// Episodes the progress bar's moving average covers.
const AVERAGE_OVER: usize = 100;

/// A progress bar on standard error over a run's budget of steps or episodes.
pub(super) struct Progress {
    bar: ProgressBar,
    counts_steps: bool,
    recent: VecDeque<f64>,
}

impl Progress {
    /// A bar for a run of `budget` (a fresh agent: it starts at zero).
    pub(super) fn new(budget: Budget) -> Self {
        let (total, unit, counts_steps) = match budget {
            Budget::Steps(n) => (n.get(), "steps", true),
            Budget::Episodes(n) => (n.get(), "episodes", false),
        };
        let template = format!(
            "{{bar:24}} {{percent:>3}}% {{human_pos}}/{{human_len}} {unit} · {{eta}} left · {{msg}}"
        );
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        bar.set_style(ProgressStyle::with_template(&template).expect("the template is valid"));
        Self {
            bar,
            counts_steps,
            recent: VecDeque::with_capacity(AVERAGE_OVER + 1),
        }
    }

    /// Moves the bar to the end of episode `report`.
    pub(super) fn update(&mut self, report: &EpisodeReport) {
        self.recent.push_back(report.episode_return);
        if self.recent.len() > AVERAGE_OVER {
            self.recent.pop_front();
        }
        let average = self.recent.iter().sum::<f64>() / self.recent.len() as f64;
        let done = if self.counts_steps {
            report.total_steps
        } else {
            report.episode
        };
        self.bar
            .set_position(done.min(self.bar.length().unwrap_or(u64::MAX)));
        let rate = report.total_steps as f64 / report.wall_s.max(1e-9);
        self.bar.set_message(format!(
            "episode {} return {:.1} avg{AVERAGE_OVER} {average:.1} ε {:.3} {rate:.0} steps/s",
            report.episode, report.episode_return, report.epsilon
        ));
    }

    /// Takes the bar off the terminal.
    pub(super) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// One evaluation as a phrase: "mean return 500.0 ± 0.0 over 100 greedy episodes after episode 280".
fn evaluation_phrase(evaluation: &Value) -> Option<String> {
    let mean = evaluation["mean_return"].as_f64()?;
    Some(format!(
        "mean return {mean:.1} ± {:.1} over {} greedy episodes after episode {} ({:.0} % won)",
        evaluation["std_return"].as_f64().unwrap_or(0.0),
        evaluation["episodes"],
        evaluation["after_episode"],
        100.0 * evaluation["win_rate"].as_f64().unwrap_or(0.0),
    ))
}

/// The run's summary (the JSON object `--json` prints) in a few sentences.
pub(super) fn human_summary(summary: &Value) -> String {
    let steps = summary["total_steps"].as_f64().unwrap_or(0.0);
    let wall_s = summary["wall_s"].as_f64().unwrap_or(0.0);
    let mut text = format!(
        "Trained {} ({}, seed {}): {} episodes, {} steps in {wall_s:.1} s ({:.0} steps/s); {:.0} % of \
         training episodes won.\n",
        summary["env"].as_str().unwrap_or("?"),
        summary["approximator"].as_str().unwrap_or("?"),
        summary["seed"],
        summary["episodes"],
        summary["total_steps"],
        steps / wall_s.max(1e-9),
        100.0 * summary["training_win_rate"].as_f64().unwrap_or(0.0),
    );
    let what = match (summary["serves"].as_str(), summary["serves_best"].as_bool()) {
        (Some("compact"), _) => "its compact policy, distilled from its best evaluated machine",
        (_, Some(true)) => "its best evaluated machine",
        _ => "its machine as trained",
    };
    if let Some(served) = evaluation_phrase(&summary["served_evaluation"]) {
        text.push_str(&format!("It serves {what}: {served}.\n"));
    }
    if summary["serves_best"].as_bool() == Some(true)
        && let Some(last) = evaluation_phrase(&summary["final_evaluation"])
    {
        text.push_str(&format!("Its last evaluation: {last}.\n"));
    }
    if let Some(agent) = summary["agent"].as_str() {
        text.push_str(&format!(
            "Recorded as agent {agent}: `clausal serve` with the same --data-dir lists it.\n"
        ));
    }
    text
}

/// A pruning's report in a sentence or two.
pub(super) fn human_pruning(report: &PruneReport) -> String {
    let evaluation = &report.evaluation;
    format!(
        "Pruned to {} of {} clauses (asked for at most {}) in {:.1} s: the same action as the full \
         agent on {:.1} % of states; mean return {:.1} pruned against {:.1} full over {} greedy \
         episodes.\n",
        report.clauses,
        report.full_clauses,
        report.max_clauses,
        report.seconds,
        100.0 * report.fidelity,
        evaluation.pruned.mean_return,
        evaluation.full.mean_return,
        evaluation.pruned.episodes,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn the_summary_says_what_the_agent_serves_and_how_it_scored() {
        let evaluation = |mean: f64, after: u64| {
            json!({"mean_return": mean, "std_return": 1.5, "episodes": 100, "after_episode": after,
                   "win_rate": 0.5, "total_steps": 900})
        };
        let summary = json!({
            "env": "CartPole-v1", "approximator": "dueling", "seed": 3, "episodes": 300,
            "total_steps": 42000, "wall_s": 10.0, "training_win_rate": 0.25,
            "served_evaluation": evaluation(480.0, 280), "final_evaluation": evaluation(450.0, 300),
            "serves_best": true, "serves": "full", "agent": null,
        });
        let text = human_summary(&summary);
        assert!(
            text.starts_with(
                "Trained CartPole-v1 (dueling, seed 3): 300 episodes, 42000 steps in 10.0 s \
                 (4200 steps/s); 25 % of training episodes won."
            ),
            "{text}"
        );
        assert!(text.contains("It serves its best evaluated machine: mean return 480.0 ± 1.5 over 100 greedy episodes after episode 280 (50 % won)."), "{text}");
        assert!(
            text.contains("Its last evaluation: mean return 450.0"),
            "{text}"
        );
        assert!(!text.contains("Recorded"), "{text}");
        assert_eq!(text.lines().count(), 3, "{text}");
    }
}
