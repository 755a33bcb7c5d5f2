//! `clausal train`: a headless training run from a preset or a JSON configuration, with a progress
//! bar and a short summary for a person at a terminal, or JSON lines for scripts. It runs on the same
//! hub and worker loop as the server (one worker, no HTTP), so `--data-dir` records exactly what a
//! server would. A greedy evaluation runs at the end (within `selection.eval_share`, if set).

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Instant;

use clap::{ArgGroup, Args};
use clausal::env;
use clausal::hub::prune::PruneRequest;
use clausal::hub::repository::RepositoryError;
use clausal::hub::serving::PolicyChoice;
use clausal::hub::sweep::SweepRecord;
use clausal::hub::{
    AgentName, AgentRecord, Budget, Hub, HubOptions, NullRecorder, Record, Recorder, Repository,
    Status, StorageError, StorageHealth, TrainRequest,
};
use clausal::rl::compact::Limits;
use clausal::rl::{AgentConfig, ValidConfig, presets};
use clausal::store::Store;
use serde_json::json;

use super::CliError;
use super::train_output::{Progress, human_pruning, human_summary};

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
    /// Distil the trained agent into a compact rule policy and print it with its evaluation.
    #[arg(long)]
    compact: bool,
    /// Rules per action of the compact policy.
    #[arg(long, default_value_t = 10)]
    max_rules: usize,
    /// Conditions per rule of the compact policy.
    #[arg(long, default_value_t = 4)]
    max_conditions: usize,
    /// The narrowest interval a compact rule may give a feature, as a share of its range in the
    /// agent's rollouts.
    #[arg(long, default_value_t = clausal::rl::compact::DEFAULT_MIN_INTERVAL_SHARE)]
    min_interval_share: f64,
    /// Prune the trained agent to at most this many clauses in all (a second, derived agent) and print
    /// the pruning's report.
    #[arg(long)]
    prune: Option<usize>,
}

/// Loads the configuration the arguments describe, with the overrides applied and validated.
fn load_config(args: &TrainArgs) -> Result<ValidConfig, CliError> {
    let mut config: AgentConfig = if let Some(name) = &args.preset {
        // auto-tm is derived for the environment asked for; other presets are made for theirs.
        let target = args
            .env
            .as_ref()
            .map(|env| serde_json::json!({ "env": env }));
        presets::preset_config(name, target.as_ref()).map_err(|e| match e {
            presets::ResolveError::UnknownPreset(_) => {
                format!("unknown preset {name:?}; see clausal train --list-presets")
            }
            other => other.to_string(),
        })?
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
    Ok(ValidConfig::parse(config)?)
}

/// What the run prints as it goes: JSON lines, or a progress bar on a terminal.
enum Output {
    Json,
    Progress(Mutex<Progress>),
    Quiet,
}

/// The run's recorder: prints every episode and evaluation, and passes everything on to the store
/// when the run is recorded.
struct Printer {
    output: Output,
    store: Option<Arc<Store>>,
}

impl Printer {
    fn line(kind: &str, report: &impl serde::Serialize) {
        let mut line = serde_json::to_value(report).expect("reports serialize");
        line["type"] = json!(kind);
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "{line}");
    }

    fn store(&self) -> &dyn Repository {
        match &self.store {
            Some(store) => store.as_ref(),
            None => &NullRecorder,
        }
    }
}

impl Recorder for Printer {
    fn record(&self, record: Record) {
        match &record {
            Record::Episode { report, .. } => match &self.output {
                Output::Json => Self::line("episode", report),
                Output::Progress(progress) => progress
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .update(report),
                Output::Quiet => {}
            },
            Record::Evaluation { report, .. } if matches!(self.output, Output::Json) => {
                Self::line("evaluation", report)
            }
            _ => {}
        }
        self.store().record(record);
    }

    fn flush(&self) -> Result<(), StorageError> {
        self.store().flush()
    }

    fn health(&self) -> StorageHealth {
        self.store().health()
    }
}

impl Repository for Printer {
    fn load(&self) -> Result<Vec<AgentRecord>, RepositoryError> {
        self.store().load()
    }

    fn ids(&self) -> Result<Vec<String>, RepositoryError> {
        self.store().ids()
    }

    fn load_sweeps(&self) -> Result<Vec<SweepRecord>, RepositoryError> {
        self.store().load_sweeps()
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
        println!("{}", serde_json::to_string_pretty(&*config)?);
        return Ok(());
    }
    clausal::count::Count::parse("--eval-episodes", args.eval_episodes.into())?;
    let budget = Budget::parse(
        args.episodes.or(args.steps.is_none().then_some(300)),
        args.steps,
    )?;
    let request = TrainRequest::new(budget, args.eval_every, args.eval_episodes)?;
    let name = args.name.clone().map(AgentName::parse).transpose()?;
    let terminal = !args.json && std::io::stderr().is_terminal();
    // A person reads the end of the run; a script or a pipe gets the JSON summary.
    let human = !args.json && std::io::stdout().is_terminal();
    let output = if args.json {
        Output::Json
    } else if terminal {
        Output::Progress(Mutex::new(Progress::new(budget)))
    } else {
        Output::Quiet
    };
    let store = args
        .data_dir
        .as_deref()
        .map(Store::open)
        .transpose()?
        .map(Arc::new);
    let recorded = store.is_some();
    let printer = Arc::new(Printer {
        output,
        store: store.clone(),
    });
    let options = HubOptions {
        workers: 1,
        max_agents: if args.prune.is_some() { 2 } else { 1 },
        ..HubOptions::default()
    };
    let hub = Hub::attach(options, printer.clone()).map_err(|e| e as CliError)?;
    let started = Instant::now();
    let agent = hub.create(name, args.preset.clone(), config)?;
    hub.train(agent.id(), request)?;
    let state = agent.wait_for_job_end();
    if let Output::Progress(progress) = &printer.output {
        progress
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .finish();
    }
    let policy = if args.compact && state.status == Status::Finished {
        let limits = Limits {
            max_rules_per_action: args.max_rules,
            max_conditions: args.max_conditions,
            min_interval_share: args.min_interval_share,
        };
        check_limits(limits)?;
        let building = Instant::now();
        let policy = hub.build_policy(agent.id(), limits, agent.config().seed, &|| false)?;
        Some((policy, building.elapsed().as_secs_f64()))
    } else {
        None
    };
    let pruned = match args.prune {
        Some(max_clauses) if state.status == Status::Finished => {
            let request = PruneRequest {
                max_clauses,
                seed: None,
                name: None,
                fine_tune: None,
            };
            let pruned = hub.prune(agent.id(), request, &|| false)?;
            Some(
                pruned
                    .derivation()
                    .cloned()
                    .expect("a pruned agent's derivation"),
            )
        }
        _ => None,
    };
    hub.shutdown();
    if let Some(store) = &store {
        store.close();
    }
    if state.status != Status::Finished {
        return Err(format!(
            "training ended {}: {}",
            state.status.name(),
            state.reason.map(|r| r.message).unwrap_or_default()
        )
        .into());
    }
    let (episodes, wins) = agent.read_history(|h| {
        (
            h.episodes.len() as u64,
            h.episodes.iter().filter(|e| e.win).count() as u64,
        )
    });
    let summary = json!({
        "type": "summary",
        "env": agent.config().env,
        "approximator": agent.config().approximator.kind(),
        "seed": agent.config().seed,
        "episodes": state.episodes,
        "total_steps": state.steps,
        "training_win_rate": wins as f64 / episodes.max(1) as f64,
        "wall_s": started.elapsed().as_secs_f64(),
        // The learner's last evaluation and, with keep-best, the evaluation of the policy the agent
        // serves (what a server would act with): they differ when the learner has since slipped.
        "final_evaluation": state.last_evaluation,
        "served_evaluation": state.best_evaluation.as_ref().or(state.last_evaluation.as_ref()),
        "serves_best": state.best_evaluation.is_some(),
        // `compact` when `selection.distill` has it act with its compact policy.
        "serves": agent.resolve(PolicyChoice::Served),
        "agent": recorded.then(|| agent.id().to_string()),
    });
    let mut stdout = std::io::stdout().lock();
    if let Some((policy, build_s)) = &policy {
        if args.json {
            let mut line = serde_json::to_value(&**policy)?;
            line["type"] = json!("policy");
            line["build_s"] = json!(build_s);
            writeln!(stdout, "{line}")?;
        } else {
            writeln!(stdout, "{}", clausal::rl::compact::text(policy))?;
            writeln!(stdout, "built in {build_s:.1} s")?;
        }
    }
    if let Some(derivation) = &pruned {
        let mut line = serde_json::to_value(&derivation.pruning)?;
        line["type"] = json!("pruned");
        if args.json {
            writeln!(stdout, "{line}")?;
        } else if human {
            write!(stdout, "{}", human_pruning(&derivation.pruning))?;
        } else {
            writeln!(stdout, "{}", serde_json::to_string_pretty(&line)?)?;
        }
    }
    if args.json {
        writeln!(stdout, "{summary}")?;
    } else if human {
        write!(stdout, "{}", human_summary(&summary))?;
    } else {
        writeln!(stdout, "{}", serde_json::to_string_pretty(&summary)?)?;
    }
    Ok(())
}

/// [`Limits::check`], naming the flag of the first limit that is wrong.
fn check_limits(limits: Limits) -> Result<(), CliError> {
    limits.check().map_err(|(field, message)| {
        let flag = match field {
            "max_rules_per_action" => "--max-rules",
            "max_conditions" => "--max-conditions",
            _ => "--min-interval-share",
        };
        format!("{flag}: {message}").into()
    })
}
