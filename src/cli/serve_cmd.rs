//! `clausal serve`: the HTTP server with its embedded defaults, and `clausal openapi`.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use clausal::api::{self, ApiOptions, AppState};
use clausal::hub::{Hub, HubOptions};
use tokio_util::sync::CancellationToken;

use super::CliError;

/// The API contract, printed by `clausal openapi`.
pub const OPENAPI: &str = include_str!("../../openapi.yaml");

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:8080")]
    addr: SocketAddr,
    /// Agents training at once (default: the number of cores).
    #[arg(long)]
    workers: Option<usize>,
    /// Require `Authorization: Bearer <token>` on every /v1 route but health.
    #[arg(long, env = "CLAUSAL_TOKEN", hide_env_values = true)]
    token: Option<String>,
    /// Agents hosted at once.
    #[arg(long, default_value_t = 100)]
    max_agents: usize,
    /// Largest request body in bytes.
    #[arg(long, default_value_t = 1 << 20)]
    max_body_bytes: usize,
    /// Longest a request may take, in seconds.
    #[arg(long, default_value_t = 60)]
    request_timeout_s: u64,
    /// Folder with the dashboard's files.
    #[arg(long, default_value = "static")]
    static_dir: PathBuf,
}

pub fn run(args: ServeArgs) -> Result<(), CliError> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info")),
        )
        .with_writer(std::io::stderr)
        .init();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(serve(args))
}

async fn serve(args: ServeArgs) -> Result<(), CliError> {
    let mut hub_options = HubOptions {
        max_agents: args.max_agents,
        ..HubOptions::default()
    };
    if let Some(workers) = args.workers {
        if workers == 0 {
            return Err("--workers must be at least 1".into());
        }
        hub_options.workers = workers;
    }
    let hub = Hub::new(hub_options);
    let shutdown = CancellationToken::new();
    let options = ApiOptions {
        token: args.token.filter(|t| !t.is_empty()),
        max_body_bytes: args.max_body_bytes,
        request_timeout: Duration::from_secs(args.request_timeout_s.max(1)),
        static_dir: args.static_dir,
        ..ApiOptions::default()
    };
    let listener = tokio::net::TcpListener::bind(args.addr)
        .await
        .map_err(|e| format!("cannot listen on {}: {e}", args.addr))?;
    tracing::info!(addr = %listener.local_addr()?, "clausal listening; dashboard at http://{}/", listener.local_addr()?);
    let state = AppState::new(hub.clone(), options, shutdown.clone());
    tokio::spawn(wait_for_signal(shutdown.clone()));
    api::serve(listener, state).await?;
    tracing::info!("stopping trainers at their next step boundary");
    tokio::task::spawn_blocking(move || hub.shutdown()).await?;
    tracing::info!("shut down cleanly");
    Ok(())
}

/// Cancels `shutdown` on SIGINT or SIGTERM.
async fn wait_for_signal(shutdown: CancellationToken) {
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
    tracing::info!("shutdown requested");
    shutdown.cancel();
}
