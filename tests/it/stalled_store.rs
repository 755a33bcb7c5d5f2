//! A store that stops answering (SQLite stalled, its bounded queue full) never stalls the runtime:
//! a control request waiting on it waits off the async runtime, and other requests are answered.

use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use clausal::api::{ApiOptions, AppState};
use clausal::hub::repository::{
    AgentRecord, Record, Recorder, Repository, RepositoryError, StorageError, StorageHealth,
};
use clausal::hub::sweep::SweepRecord;
use clausal::hub::{Hub, HubOptions};
use serde_json::json;

/// A repository whose status writes wait while its gate is closed, as a full store queue does.
#[derive(Default)]
struct GatedStore {
    closed: Mutex<bool>,
    opened: Condvar,
}

impl GatedStore {
    fn set_closed(&self, closed: bool) {
        *self.closed.lock().unwrap() = closed;
        self.opened.notify_all();
    }
}

impl Recorder for GatedStore {
    fn record(&self, record: Record) {
        if let Record::Status { .. } = record {
            let mut closed = self.closed.lock().unwrap();
            while *closed {
                closed = self.opened.wait(closed).unwrap();
            }
        }
    }
    fn flush(&self) -> Result<(), StorageError> {
        Ok(())
    }
    fn health(&self) -> StorageHealth {
        StorageHealth::default()
    }
}

impl Repository for GatedStore {
    fn load(&self) -> Result<Vec<AgentRecord>, RepositoryError> {
        Ok(Vec::new())
    }
    fn ids(&self) -> Result<Vec<String>, RepositoryError> {
        Ok(Vec::new())
    }
    fn load_sweeps(&self) -> Result<Vec<SweepRecord>, RepositoryError> {
        Ok(Vec::new())
    }
}

/// The server gets a runtime of one thread: a handler that blocked it would leave every other request
/// unanswered. The requests come from the test's own runtime, so their timeouts still fire then.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stalled_store_delays_only_the_requests_that_wait_on_it() {
    let store = Arc::new(GatedStore::default());
    let (hub, _) = Hub::open(HubOptions::default(), store.clone()).unwrap();
    let config = clausal::rl::presets::resolve(
        Some("cartpole-dqn"),
        Some(&json!({"approximator": {"hidden": [8]}})),
    )
    .unwrap();
    let agent = hub.create(None, None, config).unwrap();
    let id = agent.id().to_string();
    let shutdown = tokio_util::sync::CancellationToken::new();
    let state = AppState::new(hub, ApiOptions::default(), shutdown.clone());
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .unwrap();
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    listener.set_nonblocking(true).unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    let server = runtime.spawn(async move {
        let listener = tokio::net::TcpListener::from_std(listener).unwrap();
        clausal::api::serve(listener, state).await
    });
    let http = reqwest::Client::new();

    store.set_closed(true);
    let train = tokio::spawn({
        let (http, url) = (http.clone(), format!("{base}/v1/agents/{id}/train"));
        async move {
            http.post(url)
                .json(&json!({"steps": 10}))
                .send()
                .await
                .unwrap()
                .status()
                .as_u16()
        }
    });
    // The train request now waits on the store; health and reads are still answered.
    for path in ["/v1/health", &format!("/v1/agents/{id}"), "/v1/agents"] {
        let response = tokio::time::timeout(
            Duration::from_secs(20),
            http.get(format!("{base}{path}")).send(),
        )
        .await
        .unwrap_or_else(|_| {
            // Let the stalled request (and the runtime it blocks) go before failing.
            store.set_closed(false);
            panic!("{path} was not answered while the store stalled")
        })
        .unwrap();
        assert_eq!(response.status().as_u16(), 200, "{path}");
    }
    assert!(
        !train.is_finished(),
        "the train request waits for the store"
    );
    store.set_closed(false);
    assert_eq!(train.await.unwrap(), 202);
    shutdown.cancel();
    server.await.unwrap().unwrap();
    runtime.shutdown_background();
}
