//! `clausal train`: a headless training run from a preset or a JSON configuration, with a progress
//! line on a terminal or JSON lines for scripts. A greedy evaluation always runs at the end.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::time::Instant;

use clap::{ArgGroup, Args};
use clausal::env;
use clausal::hub::{Recorder, Status};
use clausal::rl::{AgentConfig, EpisodeReport, EvaluationReport, Trainer, presets};
use clausal::store::Store;
use clausal::tm::random::TmRng;
use rand::{Rng, SeedableRng};
use serde_json::json;

use super::CliError;

#[derive(Debug, Args)]
#[command(group(ArgGroup::new("source").args(["preset", "config", "list_presets"]).required(true)))]
#[command(group(ArgGroup::new("budget").args(["episodes", "steps"])))]
pub struct TrainArgs {
    /// A named preset (see --list-presets).
    #[arg(long)]
    preset: Option<String>,
    /// A JSON agent configuration file.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print every preset (name, tab, description) and exit.
    #[arg(long)]
    list_presets: bool,
    /// Another version of the configuration's environment family, e.g. CartPole-v0.
    #[arg(long)]
    env: Option<String>,
    /// Overrides the configuration's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Train for this many episodes (default 300).
    #[arg(long)]
    episodes: Option<u64>,
    /// Train for this many environment steps (finishing the episode under way).
    #[arg(long)]
    steps: Option<u64>,
    /// Evaluate greedily every N training episodes (0: only at the end).
    #[arg(long, default_value_t = 0)]
    eval_every: u64,
    /// Greedy episodes per evaluation.
    #[arg(long, default_value_t = 100)]
    eval_episodes: u32,
    /// One JSON line per episode and evaluation, and a summary, on stdout.
    #[arg(long)]
    json: bool,
    /// Print the resolved configuration as JSON (for editing into a --config file) and exit.
    #[arg(long)]
    print_config: bool,
    /// Also record the run (agent, episodes, evaluations, final checkpoint) in this data directory,
    /// so it shows up in `clausal serve --data-dir` as a finished agent.
    #[arg(long)]
    data_dir: Option<PathBuf>,
    /// Name of the recorded agent (with --data-dir).
    #[arg(long)]
    name: Option<String>,
}

/// Loads the configuration the arguments describe, with the overrides applied and validated.
fn load_config(args: &TrainArgs) -> Result<AgentConfig, CliError> {
    let mut config = if let Some(name) = &args.preset {
        presets::get(name)
            .ok_or_else(|| format!("unknown preset {name:?}; see clausal train --list-presets"))?
            .config
    } else {
        let path = args.config.as_ref().expect("clap requires a source");
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        serde_json::from_str(&text)
            .map_err(|e| format!("invalid configuration {}: {e}", path.display()))?
    };
    if let Some(name) = &args.env {
        let wanted = env::spec(name)?;
        let current = env::spec(&config.env)?;
        if wanted.family != current.family {
            return Err(format!(
                "--env {name} is not a version of {}; the configuration is for the {} family",
                config.env, current.family
            )
            .into());
        }
        config.env = name.clone();
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    config.validate()?;
    Ok(config)
}

/// Prints a progress line on a terminal.
struct Progress {
    last: Instant,
    recent: std::collections::VecDeque<f64>,
}

impl Progress {
    fn update(&mut self, report: &EpisodeReport) {
        self.recent.push_back(report.episode_return);
        if self.recent.len() > 100 {
            self.recent.pop_front();
        }
        if self.last.elapsed().as_millis() < 100 {
            return;
        }
        self.last = Instant::now();
        let avg = self.recent.iter().sum::<f64>() / self.recent.len() as f64;
        let rate = report.total_steps as f64 / report.wall_s.max(1e-9);
        eprint!(
            "\repisode {:>6}  return {:>8.1}  avg100 {:>8.1}  ε {:.3}  {:>9.0} steps/s ",
            report.episode, report.episode_return, avg, report.epsilon, rate
        );
        let _ = std::io::stderr().flush();
    }
}

pub fn run(args: TrainArgs) -> Result<(), CliError> {
    if args.list_presets {
        for p in presets::all() {
            println!("{}\t{}", p.name, p.description);
        }
        return Ok(());
    }
    let config = load_config(&args)?;
    if args.print_config {
        println!("{}", serde_json::to_string_pretty(&config)?);
        return Ok(());
    }
    if args.eval_episodes == 0 || args.eval_episodes > 10_000 {
        return Err("--eval-episodes must be in 1..=10000".into());
    }
    let mut trainer = Trainer::new(config)?;
    let record = match &args.data_dir {
        Some(dir) => Some(Recording::start(dir, &args, &trainer)?),
        None => None,
    };
    let (max_episodes, max_steps) = match (args.episodes, args.steps) {
        (None, None) => (Some(300), None),
        budget => budget,
    };
    let terminal = !args.json && std::io::stderr().is_terminal();
    let mut progress = Progress {
        last: Instant::now(),
        recent: Default::default(),
    };
    let started = Instant::now();
    let mut stdout = std::io::stdout().lock();
    let emit_evaluation =
        |report: &EvaluationReport, out: &mut dyn Write| -> Result<(), CliError> {
            if args.json {
                let mut line = serde_json::to_value(report)?;
                line["type"] = json!("evaluation");
                writeln!(out, "{line}")?;
            }
            if let Some(r) = &record {
                r.store.evaluation(&r.id, report);
            }
            Ok(())
        };
    let mut wins = 0u64;
    let mut last_eval = None;
    loop {
        let done_episodes = max_episodes.is_some_and(|n| trainer.episodes() >= n);
        let done_steps = max_steps.is_some_and(|n| trainer.steps() >= n);
        if done_episodes || done_steps {
            break;
        }
        let report = trainer.run_episode();
        wins += u64::from(report.win);
        if let Some(r) = &record {
            r.store.episode(&r.id, &report);
        }
        if args.json {
            let mut line = serde_json::to_value(&report)?;
            line["type"] = json!("episode");
            writeln!(stdout, "{line}")?;
        } else if terminal {
            progress.update(&report);
        }
        if args.eval_every > 0 && report.episode % args.eval_every == 0 {
            let evaluation = trainer.evaluate(args.eval_episodes);
            emit_evaluation(&evaluation, &mut stdout)?;
            last_eval = Some(evaluation);
        }
    }
    let final_eval = match last_eval {
        Some(e) if e.after_episode == trainer.episodes() => e,
        _ => {
            let e = trainer.evaluate(args.eval_episodes);
            emit_evaluation(&e, &mut stdout)?;
            e
        }
    };
    if let Some(r) = &record {
        r.finish(&trainer);
    }
    let summary = json!({
        "type": "summary",
        "env": trainer.config().env,
        "approximator": trainer.config().approximator.kind(),
        "seed": trainer.config().seed,
        "episodes": trainer.episodes(),
        "total_steps": trainer.steps(),
        "training_win_rate": wins as f64 / trainer.episodes().max(1) as f64,
        "wall_s": started.elapsed().as_secs_f64(),
        "final_evaluation": final_eval,
        "agent": record.as_ref().map(|r| r.id.clone()),
    });
    if terminal {
        eprintln!();
    }
    if args.json {
        writeln!(stdout, "{summary}")?;
    } else {
        writeln!(stdout, "{}", serde_json::to_string_pretty(&summary)?)?;
    }
    Ok(())
}

/// A headless run recorded in a data directory as an agent.
struct Recording {
    store: Store,
    id: String,
}

impl Recording {
    fn start(dir: &std::path::Path, args: &TrainArgs, trainer: &Trainer) -> Result<Self, CliError> {
        let store = Store::open(dir)?;
        let taken: Vec<String> = store.load()?.into_iter().map(|a| a.id).collect();
        let seed = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        let mut rng = TmRng::seed_from_u64(seed);
        let id = loop {
            let id = format!("{:08x}", rng.random::<u32>());
            if !taken.contains(&id) {
                break id;
            }
        };
        let created_at = seed as f64 / 1e9;
        store.agent_created(
            &id,
            args.name.as_deref(),
            args.preset.as_deref(),
            trainer.config(),
            created_at,
        );
        store.status(
            &id,
            Status::Training,
            Some("headless clausal train"),
            None,
            0,
            0,
        );
        Ok(Self { store, id })
    }

    fn finish(&self, trainer: &Trainer) {
        let data = std::sync::Arc::new(
            serde_json::to_vec(&trainer.checkpoint(true)).expect("checkpoints serialize"),
        );
        self.store
            .checkpoint(&self.id, trainer.episodes(), trainer.steps(), None, data);
        self.store.status(
            &self.id,
            Status::Finished,
            None,
            None,
            trainer.episodes(),
            trainer.steps(),
        );
        self.store.close();
    }
}
