//! `clausal bench learning`: trains a preset (optionally patched) on each of a list of seeds through the
//! same hub and worker loop as the server, evaluates the policy each agent serves on evaluation seeds
//! no training or selection used, optionally trains again as a second `train` request would and
//! evaluates again, and prints one row per seed and a summary (solved k/n, mean, min). Stability is
//! read from the agent's periodic evaluations: the share of evaluations after the first one at the
//! solved threshold that stay at it, the worst of them, and the environment steps before that first
//! one. With a second request it also reports the share of the served policy's automata and clause
//! weights that the second request changed (with `selection.keep_best` off, the learner's). When the
//! agent may serve a compact policy (`selection.distill`), each row also says which policy it served
//! and what its machine alone scores on the same episodes.

use std::io::Write;
use std::num::NonZeroU64;
use std::time::Instant;

use clap::Args;
use clausal::hub::serving::PolicyChoice;
use clausal::hub::{Budget, Hub, HubOptions, TrainRequest};
use clausal::rl::drift::{Drift, drift};
use clausal::rl::{AgentConfig, ValidConfig, presets};
use serde_json::{Value, json};

use super::CliError;

#[derive(Debug, Args)]
pub struct LearningArgs {
    /// The preset to train.
    preset: String,
    /// A JSON merge patch over the preset's configuration.
    #[arg(long)]
    patch: Option<String>,
    /// Training seeds: `101-110` or `101,102,105`.
    #[arg(long, default_value = "101-110")]
    seeds: String,
    /// Environment steps of the first training request.
    #[arg(long)]
    steps: u64,
    /// Environment steps of a second request on the finished agent (0: none).
    #[arg(long, default_value_t = 0)]
    again: u64,
    /// Periodic greedy evaluations during training, every this many episodes (0: the agent's own
    /// `selection` cadence, as a training request to the server without `eval_every` gets).
    #[arg(long, default_value_t = 0)]
    eval_every: u64,
    /// Episodes per periodic evaluation (with `--eval-every` above 0).
    #[arg(long, default_value_t = 20)]
    eval_episodes: u32,
    /// Episodes of each reported evaluation of the served policy.
    #[arg(long, default_value_t = 100)]
    final_episodes: u32,
    /// First seed of the reported evaluations (apart from training seeds and from the agent's own
    /// evaluation seeds).
    #[arg(long, default_value_t = 5_000_000)]
    eval_seed: u64,
    /// Agents training at once.
    #[arg(long, default_value_t = 1)]
    workers: usize,
    /// JSON lines instead of a table.
    #[arg(long)]
    json: bool,
}

/// `101-110` or `1,2,5` as a list.
fn parse_seeds(text: &str) -> Result<Vec<u64>, CliError> {
    let mut seeds = Vec::new();
    for part in text.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b): (u64, u64) = (a.trim().parse()?, b.trim().parse()?);
                if a > b {
                    return Err(format!("empty seed range {part}").into());
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(part.trim().parse()?),
        }
    }
    Ok(seeds)
}

/// What one seed's run measured.
struct SeedRow {
    seed: u64,
    after: f64,
    /// With `selection.distill`: the policy served after the first request, and its machine's return.
    distilled: Option<(PolicyChoice, f64)>,
    after_again: Option<f64>,
    wall_s: f64,
    stay_share: Option<f64>,
    worst_after_solved: Option<f64>,
    first_solved_steps: Option<u64>,
    changed_again: Option<Drift>,
}

pub fn run(args: LearningArgs) -> Result<(), CliError> {
    let seeds = parse_seeds(&args.seeds)?;
    let patch: Option<Value> = args
        .patch
        .as_deref()
        .map(serde_json::from_str)
        .transpose()
        .map_err(|e| format!("--patch: {e}"))?;
    let base: AgentConfig = presets::resolve(Some(&args.preset), patch.as_ref())
        .map_err(|e| format!("{}: {e}", args.preset))?
        .into_inner();
    let steps = NonZeroU64::new(args.steps).ok_or("--steps must be at least 1")?;
    let request = TrainRequest::new(Budget::Steps(steps), args.eval_every, args.eval_episodes)?;
    let again = NonZeroU64::new(args.again)
        .map(|n| TrainRequest::new(Budget::Steps(n), args.eval_every, args.eval_episodes))
        .transpose()?;
    let hub = Hub::new(HubOptions {
        workers: args.workers.max(1),
        max_agents: seeds.len(),
        checkpoint_every: u64::MAX,
        checkpoint_interval: std::time::Duration::MAX,
        checkpoint_replay: false,
        ..HubOptions::default()
    });
    let mut agents = Vec::new();
    for &seed in &seeds {
        let config = ValidConfig::parse(AgentConfig {
            seed,
            ..base.clone()
        })?;
        let agent = hub.create(None, Some(args.preset.clone()), config)?;
        hub.train(agent.id(), request)?;
        agents.push((seed, agent));
    }
    let spec = agents
        .first()
        .map(|(_, a)| a.spec())
        .ok_or("give at least one seed")?;
    let threshold = spec.solved_threshold;
    let started = Instant::now();
    let final_evaluation = |agent: &clausal::hub::Agent, policy| {
        agent.evaluate(args.final_episodes, Some(args.eval_seed), policy, &|| false)
    };
    let served_return =
        |agent| final_evaluation(agent, PolicyChoice::Served).map(|e| e.report.mean_return);
    let distills = base.selection.distill.is_some();
    let mut firsts = Vec::new();
    for (_, agent) in &agents {
        let state = agent.wait_for_job_end();
        if state.status != clausal::hub::Status::Finished {
            return Err(format!("agent {} ended {}", agent.id(), state.status.name()).into());
        }
        // The served policy before a second request, to compare with after it (a shared handle).
        let before_again = again.map(|_| agent.snapshot());
        let served = final_evaluation(agent, PolicyChoice::Served)?;
        let distilled = if distills {
            let machine = final_evaluation(agent, PolicyChoice::Full)?;
            Some((served.policy, machine.report.mean_return))
        } else {
            None
        };
        let after = served.report.mean_return;
        firsts.push((after, distilled, state.train_s, before_again));
        if let Some(again) = again {
            hub.train(agent.id(), again)?;
        }
    }
    let mut rows = Vec::new();
    for ((seed, agent), (after, distilled, first_s, before_again)) in agents.iter().zip(firsts) {
        let (after_again, wall_s, changed_again) = match before_again {
            Some(before) => {
                let state = agent.wait_for_job_end();
                let changed = drift(&before.approximator, &agent.snapshot().approximator);
                (
                    Some(served_return(agent)?),
                    first_s + state.train_s,
                    changed,
                )
            }
            None => (None, first_s, None),
        };
        let (evaluations, eval_steps): (Vec<f64>, Vec<u64>) = agent.read_history(|h| {
            h.evaluations
                .iter()
                .map(|e| (e.mean_return, e.total_steps))
                .unzip()
        });
        let solved_at = evaluations.iter().position(|&r| r >= threshold);
        let later = solved_at.map(|i| &evaluations[i + 1..]);
        rows.push(SeedRow {
            seed: *seed,
            after,
            distilled,
            after_again,
            wall_s,
            stay_share: later
                .filter(|l| !l.is_empty())
                .map(|l| l.iter().filter(|&&r| r >= threshold).count() as f64 / l.len() as f64),
            worst_after_solved: later.and_then(|l| l.iter().copied().reduce(f64::min)),
            first_solved_steps: solved_at.map(|i| eval_steps[i]),
            changed_again,
        });
    }
    hub.shutdown();
    print_rows(&args, threshold, &rows, started.elapsed().as_secs_f64())
}

/// The median and the worst of the seeds' steps to their first evaluation at the threshold, and how
/// many seeds never got there.
fn first_solve_summary(rows: &[SeedRow]) -> Value {
    let mut steps: Vec<u64> = rows.iter().filter_map(|r| r.first_solved_steps).collect();
    steps.sort_unstable();
    let median = match steps.len() {
        0 => None,
        n if n % 2 == 1 => Some(steps[n / 2] as f64),
        n => Some((steps[n / 2 - 1] + steps[n / 2]) as f64 / 2.0),
    };
    json!({"median": median, "worst": steps.last(), "never": rows.len() - steps.len()})
}

/// [`first_solve_summary`] as the table's summary cell.
fn first_solve_cell(first: &Value) -> String {
    let never = first["never"].as_u64().unwrap_or(0);
    let unreached = if never > 0 {
        format!(", {never} never")
    } else {
        String::new()
    };
    match (first["median"].as_f64(), first["worst"].as_u64()) {
        (Some(median), Some(worst)) => format!("median {median:.0}, worst {worst}{unreached}"),
        _ => "never".to_string(),
    }
}

fn summary(values: impl Iterator<Item = f64> + Clone, threshold: f64) -> Value {
    let n = values.clone().count();
    let solved = values.clone().filter(|&r| r >= threshold).count();
    let mean = values.clone().sum::<f64>() / n.max(1) as f64;
    let min = values.reduce(f64::min);
    json!({"solved": solved, "of": n, "mean": mean, "min": min})
}

fn print_rows(
    args: &LearningArgs,
    threshold: f64,
    rows: &[SeedRow],
    wall_s: f64,
) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    let first = summary(rows.iter().map(|r| r.after), threshold);
    let second = rows
        .iter()
        .all(|r| r.after_again.is_some())
        .then(|| summary(rows.iter().filter_map(|r| r.after_again), threshold));
    let first_solved = first_solve_summary(rows);
    let machine = rows.iter().all(|r| r.distilled.is_some()).then(|| {
        summary(
            rows.iter().filter_map(|r| r.distilled.map(|d| d.1)),
            threshold,
        )
    });
    if args.json {
        for r in rows {
            writeln!(
                out,
                "{}",
                json!({"type": "seed", "seed": r.seed, "after": r.after, "after_again": r.after_again,
                       "served": r.distilled.map(|d| d.0), "machine": r.distilled.map(|d| d.1),
                       "wall_s": r.wall_s, "stay_share": r.stay_share, "worst_after_solved": r.worst_after_solved,
                       "first_solved_steps": r.first_solved_steps,
                       "changed_again": r.changed_again.map(|d| json!({"automata": d.automata, "weights": d.weights}))})
            )?;
        }
        writeln!(
            out,
            "{}",
            json!({"type": "summary", "preset": args.preset, "patch": args.patch, "steps": args.steps,
                   "again": args.again, "threshold": threshold, "after": first, "after_again": second,
                   "machine": machine,
                   "first_solved_steps": first_solved, "wall_s": wall_s})
        )?;
        return Ok(());
    }
    let again = args.again > 0;
    let distilled = machine.is_some();
    writeln!(
        out,
        "| seed | after {} steps | {}{}wall s | first evaluation ≥ {threshold} at step | evaluations staying ≥ {threshold} after it | worst after it |",
        args.steps,
        if distilled {
            "served | machine alone | "
        } else {
            ""
        },
        if again {
            format!(
                "after {} more | automata, weights changed by it | ",
                args.again
            )
        } else {
            String::new()
        },
    )?;
    writeln!(
        out,
        "|---|---|{}{}---|---|---|---|",
        if distilled { "---|---|" } else { "" },
        if again { "---|---|" } else { "" }
    )?;
    let fmt = |x: Option<f64>, d: usize| x.map_or("–".to_string(), |v| format!("{v:.d$}"));
    for r in rows {
        writeln!(
            out,
            "| {} | {:.1} | {}{}{:.1} | {} | {} | {} |",
            r.seed,
            r.after,
            r.distilled.map_or(String::new(), |(served, machine)| {
                format!("{} | {machine:.1} | ", served.name())
            }),
            if again {
                format!(
                    "{} | {} | ",
                    fmt(r.after_again, 1),
                    r.changed_again.map_or("–".to_string(), |d| format!(
                        "{:.1} %, {:.1} %",
                        100.0 * d.automata,
                        100.0 * d.weights
                    ))
                )
            } else {
                String::new()
            },
            r.wall_s,
            r.first_solved_steps
                .map_or("–".to_string(), |s| s.to_string()),
            r.stay_share
                .map_or("–".to_string(), |s| format!("{:.0} %", 100.0 * s)),
            fmt(r.worst_after_solved, 1),
        )?;
    }
    let line = |s: &Value| {
        format!(
            "solved {}/{}, mean {:.1}, min {:.1}",
            s["solved"],
            s["of"],
            s["mean"].as_f64().unwrap_or(0.0),
            s["min"].as_f64().unwrap_or(0.0)
        )
    };
    writeln!(
        out,
        "| **summary** | {} | {}{}{:.1} total | {} | | |",
        line(&first),
        machine
            .as_ref()
            .map_or(String::new(), |s| format!(" | {} | ", line(s))),
        second
            .as_ref()
            .map_or(String::new(), |s| format!("{} | | ", line(s))),
        wall_s,
        first_solve_cell(&first_solved),
    )?;
    Ok(())
}
