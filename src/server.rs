//! The whole server wired together, the one startup path of `clausal serve` and of the tests: open the
//! store (or none), host every stored agent again through the hub's repository port, optionally resume
//! interrupted jobs, serve the API on a listener until a shutdown signal, then park every trainer and
//! close the store. `serve(listener, config, shutdown)` runs it all, testable on port 0.

use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;

use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;

use crate::api::{self, ApiOptions, AppState};
use crate::hub::{Hub, HubOptions, NullRecorder, Repository, RestoreFailure, Status};
use crate::store::{Store, StoreError};

/// Everything that shapes a server.
#[derive(Debug, Clone, Default)]
pub struct ServerConfig {
    /// Hub limits (workers, agents, checkpoints).
    pub hub: HubOptions,
    /// API limits and the dashboard.
    pub api: ApiOptions,
    /// Where the SQLite database lives; `None` keeps nothing.
    pub data_dir: Option<PathBuf>,
    /// Resume the jobs a restart interrupted.
    pub resume: bool,
}

/// Why a server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// The store could not be opened or read.
    #[error("{0}")]
    Store(#[from] StoreError),
    /// The repository could not be read.
    #[error("cannot read the stored agents: {0}")]
    Repository(crate::hub::repository::RepositoryError),
    /// Serving failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

/// A server ready to serve: its hub (with every stored agent hosted) and its store.
pub struct Server {
    hub: Hub,
    store: Option<Arc<Store>>,
    api: ApiOptions,
}

impl Server {
    /// Opens the store, restores every agent, and resumes interrupted jobs when asked. Blocking: call
    /// it off the async runtime. Agents that cannot be restored are returned (their data is untouched).
    pub fn open(config: ServerConfig) -> Result<(Self, Vec<RestoreFailure>), ServerError> {
        let store = config
            .data_dir
            .as_deref()
            .map(Store::open)
            .transpose()?
            .map(Arc::new);
        let repository: Arc<dyn Repository> = match &store {
            Some(store) => store.clone(),
            None => Arc::new(NullRecorder),
        };
        let (hub, failures) = Hub::open(config.hub, repository).map_err(ServerError::Repository)?;
        if config.resume {
            for agent in hub.list() {
                let state = agent.state();
                if state.status == Status::Paused
                    && state.job.is_some()
                    && let Err(e) = hub.resume(agent.id())
                {
                    tracing::error!(agent = agent.id(), error = %e, "could not resume");
                }
            }
        }
        Ok((
            Self {
                hub,
                store,
                api: config.api,
            },
            failures,
        ))
    }

    /// The hub.
    pub fn hub(&self) -> &Hub {
        &self.hub
    }

    /// The store, when the server keeps data.
    pub fn store(&self) -> Option<&Arc<Store>> {
        self.store.as_ref()
    }

    /// Serves the API on `listener` until `shutdown` completes, then stops accepting, closes
    /// WebSockets, waits for in-flight requests, parks every trainer and closes the store.
    pub async fn run(
        self,
        listener: TcpListener,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> std::io::Result<()> {
        let token = CancellationToken::new();
        tokio::spawn({
            let token = token.clone();
            async move {
                shutdown.await;
                token.cancel();
            }
        });
        let state = AppState::new(self.hub.clone(), self.api, token);
        let served = api::serve(listener, state).await;
        let hub = self.hub;
        let store = self.store;
        tokio::task::spawn_blocking(move || {
            hub.shutdown();
            if let Some(store) = store {
                store.close();
            }
        })
        .await
        .map_err(std::io::Error::other)?;
        served
    }
}

/// Opens a server with `config` and serves it on `listener` until `shutdown` completes.
pub async fn serve(
    listener: TcpListener,
    config: ServerConfig,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServerError> {
    let (server, failures) = tokio::task::spawn_blocking(move || Server::open(config))
        .await
        .map_err(std::io::Error::other)??;
    for failure in &failures {
        tracing::error!(agent = %failure.id, error = %failure.error, "could not restore an agent; its data is left untouched");
    }
    tracing::info!(agents = server.hub().len(), "agents restored");
    server.run(listener, shutdown).await?;
    Ok(())
}
