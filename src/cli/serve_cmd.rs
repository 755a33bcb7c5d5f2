//! `clausal serve`: the HTTP server with its embedded defaults, and `clausal openapi`.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use clausal::ServerConfig;
use clausal::api::ApiOptions;
use clausal::hub::HubOptions;

use super::CliError;

/// The API contract, printed by `clausal openapi`.
pub const OPENAPI: &str = include_str!("../../openapi.yaml");

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "CLAUSAL_ADDR", default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// Agents training at once (default: the number of cores less one, at least one, so that
    /// training leaves a core to requests).
    #[arg(long)]
    workers: Option<usize>,
    /// CPU-heavy requests (evaluate, act with explanations, rollouts, policy builds, create, import)
    /// running at once; more are answered 503 (default: the number of cores, at least 2).
    #[arg(long)]
    blocking_slots: Option<usize>,
    /// Largest export file `POST /v1/agents/import` takes, in bytes.
    #[arg(long, default_value_t = clausal::api::DEFAULT_MAX_IMPORT_BYTES)]
    max_import_bytes: usize,
    /// The master token: require `Authorization: Bearer <token>` on every /v1 route but health, and
    /// on /metrics. It is all-powerful and makes scoped keys (`POST /v1/keys`).
    #[arg(long, env = "CLAUSAL_TOKEN", hide_env_values = true)]
    token: Option<String>,
    /// A bearer token that opens /metrics only, for a Prometheus scraper (the API token opens it
    /// too).
    #[arg(long, env = "CLAUSAL_METRICS_TOKEN", hide_env_values = true)]
    metrics_token: Option<String>,
    /// Serve /metrics to anyone, without a token, even when the API has one.
    #[arg(long, conflicts_with = "metrics_token")]
    public_metrics: bool,
    /// Days the audit trail keeps an entry.
    #[arg(long, default_value_t = clausal::hub::access::DEFAULT_AUDIT_DAYS)]
    audit_days: u32,
    /// Agents hosted at once.
    #[arg(long, default_value_t = 100)]
    max_agents: usize,
    /// Largest request body in bytes.
    #[arg(long, default_value_t = 1 << 20)]
    max_body_bytes: usize,
    /// Longest a request may take, in seconds.
    #[arg(long, default_value_t = 60)]
    request_timeout_s: u64,
    /// Serve the dashboard from this folder, read live (for working on it); by default the files
    /// embedded in the binary are served.
    #[arg(long)]
    static_dir: Option<PathBuf>,
    /// Where the SQLite database (agents, history, checkpoints) lives.
    #[arg(long, env = "CLAUSAL_DATA_DIR", default_value = "data")]
    data_dir: PathBuf,
    /// A directory every cluster node shares, for sweeps run with `"executor": "slurm"` (a plan
    /// folder per sweep); without it the Slurm executor is refused.
    #[arg(long, env = "CLAUSAL_SWEEP_DIR")]
    sweep_dir: Option<PathBuf>,
    /// Restart the training of agents that were interrupted by the last shutdown or crash.
    #[arg(long)]
    resume: bool,
    /// Episodes between checkpoints while training (at most one every 2 s; also at pause, stop,
    /// finish and shutdown).
    #[arg(long, default_value_t = 10)]
    checkpoint_every: u64,
    /// Shortest time between two periodic checkpoints, in seconds.
    #[arg(long, default_value_t = 2.0)]
    checkpoint_interval_s: f64,
    /// Leave the replay memory out of checkpoints (smaller, but a resumed run then differs from an
    /// uninterrupted one).
    #[arg(long)]
    no_checkpoint_replay: bool,
}

pub fn run(args: ServeArgs) -> Result<(), CliError> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let slots = args
        .blocking_slots
        .unwrap_or_else(clausal::api::default_blocking_slots);
    if slots == 0 {
        return Err("--blocking-slots must be at least 1".into());
    }
    // The blocking pool holds the slots' work plus a few short file and store operations.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .max_blocking_threads(slots + 4)
        .build()?;
    runtime.block_on(serve(args, slots))
}

async fn serve(args: ServeArgs, blocking_slots: usize) -> Result<(), CliError> {
    let mut hub = HubOptions {
        max_agents: args.max_agents,
        audit_days: args.audit_days,
        ..HubOptions::default()
    };
    if let Some(workers) = args.workers {
        if workers == 0 {
            return Err("--workers must be at least 1".into());
        }
        hub.workers = workers;
    }
    hub.checkpoint_every = args.checkpoint_every.max(1);
    hub.checkpoint_replay = !args.no_checkpoint_replay;
    if !(args.checkpoint_interval_s.is_finite() && args.checkpoint_interval_s >= 0.0) {
        return Err("--checkpoint-interval-s must be a non-negative number".into());
    }
    hub.checkpoint_interval = Duration::from_secs_f64(args.checkpoint_interval_s);
    if let Some(dir) = &args.sweep_dir {
        std::fs::create_dir_all(dir)
            .and_then(|()| std::fs::canonicalize(dir))
            .map(|dir| hub.sweep_dir = Some(dir))
            .map_err(|e| format!("--sweep-dir {}: {e}", dir.display()))?;
    }
    let api = ApiOptions {
        token: args.token.filter(|t| !t.is_empty()),
        metrics_token: args.metrics_token.filter(|t| !t.is_empty()),
        public_metrics: args.public_metrics,
        max_body_bytes: args.max_body_bytes,
        request_timeout: Duration::from_secs(args.request_timeout_s.max(1)),
        static_dir: args.static_dir,
        blocking_slots,
        max_import_bytes: args.max_import_bytes,
        ..ApiOptions::default()
    };
    let config = ServerConfig {
        hub,
        api,
        data_dir: Some(args.data_dir.clone()),
        resume: args.resume,
    };
    let listener = tokio::net::TcpListener::bind(args.addr)
        .await
        .map_err(|e| format!("cannot listen on {}: {e}", args.addr))?;
    tracing::info!(database = %args.data_dir.join("clausal.db").display(), "opening the store");
    let addr = listener.local_addr()?;
    tracing::info!(%addr, "clausal listening; dashboard at http://{addr}/");
    // The one line on stdout: the bound address (with --addr …:0, the port the system chose), for
    // scripts and tests. Connections made now wait in the backlog until the store is open.
    println!("listening on http://{addr}");
    clausal::serve(listener, config, wait_for_signal()).await?;
    tracing::info!("shut down cleanly");
    Ok(())
}

/// Completes on SIGINT or SIGTERM.
async fn wait_for_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .expect("a SIGTERM handler");
        tokio::select! {
            _ = ctrl_c => {}
            _ = term.recv() => {}
        }
    }
    #[cfg(not(unix))]
    let _ = ctrl_c.await;
    tracing::info!("shutdown requested; stopping trainers at their next step boundary");
}
