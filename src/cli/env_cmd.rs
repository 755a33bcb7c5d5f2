//! `clausal env list` and `clausal env rollout`: describe the environments and replay action sequences,
//! printing one JSON line per step so scripts and tests can compare against Gymnasium.

use std::io::{BufRead, Write};

use clap::{ArgGroup, Args, Subcommand};
use clausal::env::{self, Environment};
use serde::Serialize;

use super::CliError;

#[derive(Debug, Subcommand)]
pub enum EnvCommand {
    /// Print a JSON description of every environment.
    List,
    /// Reset an environment and apply a sequence of actions, one JSON line per step.
    Rollout(RolloutArgs),
}

#[derive(Debug, Args)]
#[command(group(ArgGroup::new("start").required(true).args(["seed", "state"])))]
pub struct RolloutArgs {
    /// Gymnasium environment id, e.g. CartPole-v1.
    #[arg(long)]
    env: String,
    /// Reset as Gymnasium's `reset(seed=N)`.
    #[arg(long)]
    seed: Option<u64>,
    /// Reset to an explicit float64 state, comma separated.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    state: Option<Vec<f64>>,
    /// Actions, comma separated, or `-` to read one action per line from stdin.
    #[arg(long)]
    actions: String,
}

/// One line of rollout output.
#[derive(Serialize)]
struct Frame<'a> {
    t: u32,
    #[serde(skip_serializing_if = "Option::is_none")]
    action: Option<usize>,
    observation: &'a [f32],
    state: &'a [f64],
    #[serde(skip_serializing_if = "Option::is_none")]
    reward: Option<f64>,
    terminated: bool,
    truncated: bool,
}

pub fn run(cmd: EnvCommand) -> Result<(), CliError> {
    match cmd {
        EnvCommand::List => {
            println!("{}", serde_json::to_string_pretty(&env::specs())?);
            Ok(())
        }
        EnvCommand::Rollout(args) => rollout(args),
    }
}

fn parse_actions(text: &str) -> Result<Vec<usize>, CliError> {
    let parse_one = |s: &str| -> Result<usize, CliError> {
        s.trim().parse().map_err(|_| {
            format!(
                "invalid action {:?}: expected a non-negative integer",
                s.trim()
            )
            .into()
        })
    };
    if text == "-" {
        let mut actions = Vec::new();
        for line in std::io::stdin().lock().lines() {
            let line = line?;
            if !line.trim().is_empty() {
                actions.push(parse_one(&line)?);
            }
        }
        Ok(actions)
    } else {
        text.split(',')
            .filter(|s| !s.trim().is_empty())
            .map(parse_one)
            .collect()
    }
}

fn rollout(args: RolloutArgs) -> Result<(), CliError> {
    let mut environment = env::make(&args.env)?;
    match &args.state {
        Some(state) => environment.reset_to(state)?,
        None => environment.reset(args.seed),
    }
    let actions = parse_actions(&args.actions)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let mut print = |frame: Frame| -> Result<(), CliError> {
        serde_json::to_writer(&mut out, &frame)?;
        writeln!(out)?;
        Ok(())
    };
    print(frame(environment.as_ref(), None, None))?;
    for (i, &action) in actions.iter().enumerate() {
        let outcome = environment.step(action)?;
        print(frame(environment.as_ref(), Some(action), Some(outcome)))?;
        if outcome.done() {
            let why = if outcome.terminated {
                "terminated"
            } else {
                "truncated"
            };
            let left = actions.len() - i - 1;
            eprintln!(
                "episode {why} after {} steps; {left} actions left unused",
                i + 1
            );
            break;
        }
    }
    Ok(())
}

fn frame(
    environment: &dyn Environment,
    action: Option<usize>,
    outcome: Option<env::StepOutcome>,
) -> Frame<'_> {
    Frame {
        t: environment.elapsed_steps(),
        action,
        observation: environment.observation(),
        state: environment.state(),
        reward: outcome.map(|o| o.reward),
        terminated: outcome.is_some_and(|o| o.terminated),
        truncated: outcome.is_some_and(|o| o.truncated),
    }
}
