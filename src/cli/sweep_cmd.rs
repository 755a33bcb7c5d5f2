//! `clausal sweep`: settings × seeds on this machine (`run`, on the same hub and worker loop as the
//! server), or on an array scheduler: `plan` writes every trial's configuration and a Slurm job-array
//! script, `trial` runs one trial of a plan (task index from the argument, `SLURM_ARRAY_TASK_ID` or
//! `JOB_COMPLETION_INDEX`) and writes its result atomically, `collect` prints the table from whatever
//! results exist and can import the finished trials into a running server.

use std::collections::BTreeSet;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};
use clausal::hub::sweep::plan::Plan;
use clausal::hub::sweep::plan_dir::{self, StoredResult};
use clausal::hub::sweep::{Row, SweepSpec, SweepStatus, Table, TrialOutcome, TrialResult, Values};
use clausal::hub::{AgentName, Hub, HubOptions, transfer};
use serde_json::{Value, json};

use super::CliError;
use super::http;

#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Run every trial of a spec on this machine.
    Run(RunArgs),
    /// Write a plan and a Slurm job-array script for a cluster.
    Plan(PlanArgs),
    /// Run one trial of a plan (an array task).
    Trial(TrialArgs),
    /// Print the results table of a plan's finished trials.
    Collect(CollectArgs),
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The sweep spec (JSON).
    spec: PathBuf,
    /// Trials training at once (default: the number of cores).
    #[arg(long)]
    workers: Option<usize>,
    /// One JSON line per finished trial and a final table line, on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The sweep spec (JSON).
    spec: PathBuf,
    /// The directory to write the plan into (on a filesystem every node shares).
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Args)]
pub struct TrialArgs {
    /// The plan's directory.
    dir: PathBuf,
    /// The trial to run; default `$SLURM_ARRAY_TASK_ID`, else `$JOB_COMPLETION_INDEX`.
    index: Option<usize>,
}

#[derive(Debug, Args)]
pub struct CollectArgs {
    /// The plan's directory.
    dir: PathBuf,
    /// The table as one JSON line.
    #[arg(long)]
    json: bool,
    /// Also import every finished trial into this server (`http://host:port`) as a finished agent.
    #[arg(long)]
    server: Option<String>,
    /// Bearer token of that server.
    #[arg(long, env = "CLAUSAL_TOKEN", hide_env_values = true)]
    token: Option<String>,
}

pub fn run(command: SweepCommand) -> Result<(), CliError> {
    match command {
        SweepCommand::Run(args) => run_local(args),
        SweepCommand::Plan(args) => plan(args),
        SweepCommand::Trial(args) => trial(args),
        SweepCommand::Collect(args) => collect(args),
    }
}

fn read_spec(path: &Path) -> Result<SweepSpec, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    Ok(serde_json::from_str(&text)
        .map_err(|e| format!("invalid sweep spec {}: {e}", path.display()))?)
}

/// Hub options for sweeps run without a server: nothing is kept, so no periodic checkpoints.
fn local_options(workers: usize, max_agents: usize) -> HubOptions {
    HubOptions {
        workers,
        max_agents,
        checkpoint_every: u64::MAX,
        checkpoint_interval: Duration::MAX,
        checkpoint_replay: false,
        ..HubOptions::default()
    }
}

/// A trial's JSON line: its result (without the curve) and its setting's values.
fn trial_line(result: &TrialResult, values: &Values) -> Value {
    let mut line = serde_json::to_value(result).expect("results serialize");
    if let Some(fields) = line.as_object_mut() {
        fields.remove("curve");
    }
    line["type"] = json!("trial");
    line["values"] = json!(values);
    line
}

fn run_local(args: RunArgs) -> Result<(), CliError> {
    let spec = read_spec(&args.spec)?;
    let workers = match args.workers {
        Some(0) => return Err("--workers must be at least 1".into()),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(2, |n| n.get()),
    };
    let started = Instant::now();
    let expansion = spec.expand()?;
    let max_agents = if spec.keep_agents {
        expansion.trials.len() + workers
    } else {
        workers + 1
    };
    let hub = Hub::new(local_options(workers, max_agents));
    let sweep = hub.start_sweep(spec)?;
    let terminal = !args.json && std::io::stderr().is_terminal();
    let mut printed = BTreeSet::new();
    let mut stdout = std::io::stdout().lock();
    loop {
        let progress = sweep.wait_past(printed.len(), Duration::from_secs(1));
        for result in sweep.results() {
            if printed.insert(result.index) && args.json {
                let values = &sweep.expansion().settings[result.setting];
                writeln!(stdout, "{}", trial_line(&result, values))?;
            }
        }
        if terminal {
            eprint!(
                "\r{}/{} trials done, {} running, {} failed  {:.0} s ",
                progress.done,
                progress.total,
                progress.running,
                progress.failed,
                started.elapsed().as_secs_f64()
            );
            let _ = std::io::stderr().flush();
        }
        if sweep.status() != SweepStatus::Running {
            break;
        }
    }
    if terminal {
        eprintln!();
    }
    hub.shutdown();
    let table = sweep.table();
    let wall_s = started.elapsed().as_secs_f64();
    if args.json {
        writeln!(
            stdout,
            "{}",
            json!({"type": "sweep", "name": sweep.spec().name, "status": sweep.status(),
                   "rows": table.rows, "best": table.best, "trials": sweep.progress().total,
                   "failed": sweep.progress().failed, "wall_s": wall_s})
        )?;
    } else {
        print_table(&mut stdout, &table)?;
        writeln!(stdout, "{} trials in {wall_s:.1} s", sweep.progress().total)?;
    }
    Ok(())
}

/// Prints the table for people: best first.
fn print_table(out: &mut impl Write, table: &Table) -> Result<(), CliError> {
    writeln!(
        out,
        "rank  setting  seeds  mean return ± std   win rate  steps     wall s  values"
    )?;
    for (rank, row) in table.rows.iter().enumerate() {
        let Row {
            setting,
            values,
            seeds_done,
            seeds_total,
            mean_return,
            std_return,
            win_rate,
            training_win_rate,
            steps,
            wall_s,
            ..
        } = row;
        let number = |x: &Option<f64>, digits: usize| {
            x.map_or_else(|| "–".to_string(), |v| format!("{v:.digits$}"))
        };
        writeln!(
            out,
            "{:>4}  {setting:>7}  {seeds_done:>2}/{seeds_total:<2}  {:>9} ± {:<7}  {:>8}  {:>9}  {:>8}  {:>6}  {}",
            rank + 1,
            number(mean_return, 1),
            number(std_return, 1),
            number(win_rate, 2),
            number(training_win_rate, 2),
            number(steps, 0),
            number(wall_s, 1),
            serde_json::to_string(values).expect("values serialize"),
        )?;
    }
    if let Some(best) = table.best {
        writeln!(out, "best setting: {best}")?;
    }
    Ok(())
}

fn plan(args: PlanArgs) -> Result<(), CliError> {
    let spec = read_spec(&args.spec)?;
    let expansion = spec.expand()?;
    let plan = Plan::new(spec, expansion);
    let dir = plan_dir::write(&args.out, &plan, &std::env::current_exe()?)?;
    println!(
        "{} trials planned in {}; submit with: sbatch {}",
        plan.trials.len(),
        dir.display(),
        plan_dir::script_path(&dir).display()
    );
    Ok(())
}

/// The task index: the argument, else the array scheduler's variable.
fn task_index(given: Option<usize>) -> Result<usize, CliError> {
    if let Some(i) = given {
        return Ok(i);
    }
    for variable in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"] {
        if let Ok(value) = std::env::var(variable) {
            return value
                .trim()
                .parse()
                .map_err(|e| format!("${variable} = {value:?} is not an index: {e}").into());
        }
    }
    Err("give the trial index, or run as an array task (SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX)".into())
}

fn trial(args: TrialArgs) -> Result<(), CliError> {
    let plan = plan_dir::read_plan(&args.dir)?;
    let index = task_index(args.index)?;
    let trial = plan.trials.get(index).ok_or_else(|| {
        format!(
            "the plan has {} trials; there is no trial {index}",
            plan.trials.len()
        )
    })?;
    let hub = Hub::new(local_options(1, 1));
    let name = AgentName::parse(
        format!("{} trial {index}", plan.spec.name)
            .chars()
            .take(64)
            .collect(),
    )
    .ok();
    let agent = hub.create(name, plan.spec.base.preset.clone(), trial.config.clone())?;
    hub.train(agent.id(), plan.request)?;
    agent.wait_for_job_end();
    hub.shutdown();
    let result = clausal::hub::sweep::result_of(&agent, trial).ok_or("the trial did not end")?;
    if result.outcome == TrialOutcome::Finished
        && let Ok(file) = transfer::export(&agent)
    {
        plan_dir::write_atomic(&plan_dir::agent_path(&args.dir, index), &file)?;
    }
    plan_dir::write_atomic(
        &plan_dir::result_path(&args.dir, index),
        &serde_json::to_vec(&result)?,
    )?;
    println!("{}", trial_line(&result, &plan.settings[trial.setting]));
    Ok(())
}

fn collect(args: CollectArgs) -> Result<(), CliError> {
    let plan = plan_dir::read_plan(&args.dir)?;
    let mut results = Vec::new();
    let mut missing = Vec::new();
    let mut unreadable = Vec::new();
    for trial in &plan.trials {
        match plan_dir::read_result(&args.dir, trial.index) {
            StoredResult::Missing => missing.push(trial.index),
            StoredResult::Unreadable => unreadable.push(trial.index),
            StoredResult::Found(result) => results.push(result),
        }
    }
    let failed: Vec<usize> = results
        .iter()
        .filter(|r| r.outcome == TrialOutcome::Failed)
        .map(|r| r.index)
        .collect();
    let table = clausal::hub::sweep::table::table(&plan.settings, plan.spec.seeds.len(), &results);
    let imported = match &args.server {
        Some(server) => import_all(server, args.token.as_deref(), &args.dir, &results)?,
        None => Vec::new(),
    };
    let mut stdout = std::io::stdout().lock();
    if args.json {
        writeln!(
            stdout,
            "{}",
            json!({"type": "sweep", "name": plan.spec.name, "rows": table.rows, "best": table.best,
                   "trials": plan.trials.len(), "done": results.len(), "missing": missing,
                   "failed": failed, "unreadable": unreadable, "imported": imported})
        )?;
    } else {
        print_table(&mut stdout, &table)?;
        writeln!(
            stdout,
            "{} of {} trials done; missing: {missing:?}; failed: {failed:?}; unreadable: {unreadable:?}",
            results.len(),
            plan.trials.len()
        )?;
        if !imported.is_empty() {
            writeln!(stdout, "imported {} agents: {imported:?}", imported.len())?;
        }
    }
    Ok(())
}

/// Imports every finished trial's agent file into a server; returns the new agents' ids.
fn import_all(
    server: &str,
    token: Option<&str>,
    dir: &Path,
    results: &[TrialResult],
) -> Result<Vec<String>, CliError> {
    let authority = http::authority(server)?;
    let mut ids = Vec::new();
    for result in results
        .iter()
        .filter(|r| r.outcome == TrialOutcome::Finished)
    {
        let Ok(file) = std::fs::read(plan_dir::agent_path(dir, result.index)) else {
            continue;
        };
        let response = http::request(
            &authority,
            "POST",
            "/v1/agents/import",
            token,
            Some(&file),
            Duration::from_secs(60),
        )?;
        if response.status != 201 {
            return Err(format!(
                "importing trial {} into {server}: {} {}",
                result.index, response.status, response.body
            )
            .into());
        }
        let agent: Value = serde_json::from_str(&response.body)?;
        ids.push(agent["id"].as_str().unwrap_or_default().to_string());
    }
    Ok(ids)
}
