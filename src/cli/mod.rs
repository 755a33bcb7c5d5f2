//! Command-line parsing (clap) and dispatch to one module per subcommand.

mod bench_cmd;
mod env_cmd;
mod health_cmd;
mod http;
mod learning_cmd;
mod serve_cmd;
mod ship_cmd;
mod sweep_cmd;
mod train_cmd;
mod train_output;
mod watch_cmd;

use clap::{Parser, Subcommand};

/// The error a subcommand reports: printed on stderr, exit code 1.
pub type CliError = Box<dyn std::error::Error>;

/// Clausal: interpretable reinforcement learning with Regression Tsetlin Machines.
#[derive(Debug, Parser)]
#[command(name = "clausal", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect and drive the embedded environments.
    #[command(subcommand)]
    Env(env_cmd::EnvCommand),
    /// Benchmarks that print JSON lines comparable with the peer libraries.
    #[command(subcommand)]
    Bench(bench_cmd::BenchCommand),
    /// Train an agent headless from a preset or a JSON configuration.
    Train(train_cmd::TrainArgs),
    /// Run a sweep (settings × seeds) here, or plan, run and collect it on an array scheduler.
    #[command(subcommand)]
    Sweep(sweep_cmd::SweepCommand),
    /// Run the HTTP server (REST API, WebSocket streams, dashboard).
    Serve(serve_cmd::ServeArgs),
    /// Print the OpenAPI contract.
    Openapi,
    /// Print a server's live events as JSON lines.
    Watch(watch_cmd::WatchArgs),
    /// Check that a server is up (exit 0) or not (exit 1).
    Health(health_cmd::HealthArgs),
    /// Write a server's agent policy as dependency-free C, Rust or Python source.
    ExportPolicy(ship_cmd::ExportArgs),
    /// Check a property of a server's agent policy over a box of observations, exactly (exit 0
    /// when it holds, 1 with the counterexample when it does not).
    Verify(ship_cmd::VerifyArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Env(cmd) => env_cmd::run(cmd),
        Command::Bench(cmd) => bench_cmd::run(cmd),
        Command::Train(args) => train_cmd::run(args),
        Command::Sweep(cmd) => sweep_cmd::run(cmd),
        Command::Serve(args) => serve_cmd::run(args),
        Command::Watch(args) => watch_cmd::run(args),
        Command::Health(args) => health_cmd::run(args),
        Command::ExportPolicy(args) => ship_cmd::export(args),
        Command::Verify(args) => ship_cmd::verify(args),
        Command::Openapi => {
            print!("{}", serve_cmd::OPENAPI);
            Ok(())
        }
    }
}
