//! The HTTP API: an axum router over the hub, with bearer-token auth, body-size and time limits,
//! request metrics, WebSocket event streams and the static dashboard.
//!
//! Handlers are thin: they validate the request into domain types (bad input never reaches the hub),
//! call the hub, and render JSON. CPU-heavy work runs on tokio's blocking pool behind a semaphore, so
//! a burst of evaluations is answered with 503 rather than starving the runtime.

mod agents;
mod auth;
mod caller;
mod cursor;
pub mod dashboard;
mod error_codes;
pub mod errors;
mod extract;
mod idempotent;
mod keys;
mod metrics;
mod policy;
mod policy_map;
mod prometheus_text;
mod prune;
mod remote_env;
pub mod scopes;
mod ship;
mod stream;
mod sweeps;
mod transfer;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{MethodRouter, get, post};
use tokio::net::TcpListener;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio_util::sync::CancellationToken;

use crate::api::errors::ErrorCode;
use crate::hub::Hub;
pub use errors::{ApiError, RETRY_AFTER_SECONDS};

/// Server settings that shape the API.
#[derive(Debug, Clone)]
pub struct ApiOptions {
    /// Bearer token every `/v1` route but health requires, when set; `/metrics` too, unless it is
    /// public or has its own token.
    pub token: Option<String>,
    /// A token that opens `/metrics` only (for a scraper), besides the API token.
    pub metrics_token: Option<String>,
    /// Serve `/metrics` without any token, on purpose, even when the API has one.
    pub public_metrics: bool,
    /// Largest request body.
    pub max_body_bytes: usize,
    /// Longest a request may take.
    pub request_timeout: Duration,
    /// Largest WebSocket message a client may send.
    pub max_ws_message_bytes: usize,
    /// CPU-heavy requests (evaluate, rollout, explain, create) running at once.
    pub blocking_slots: usize,
    /// A folder to serve the dashboard from, read live (development); `None` serves the files
    /// embedded in the binary.
    pub static_dir: Option<PathBuf>,
    /// Largest export file `POST /v1/agents/import` takes (read only once a blocking slot is held).
    pub max_import_bytes: usize,
}

impl Default for ApiOptions {
    fn default() -> Self {
        Self {
            token: None,
            metrics_token: None,
            public_metrics: false,
            max_body_bytes: 1 << 20,
            request_timeout: Duration::from_secs(60),
            max_ws_message_bytes: 64 << 10,
            blocking_slots: default_blocking_slots(),
            static_dir: None,
            max_import_bytes: DEFAULT_MAX_IMPORT_BYTES,
        }
    }
}

/// The import route, which has its own body limit.
const IMPORT_PATH: &str = "/v1/agents/import";

/// Largest export file import takes by default (a checkpoint with a large replay memory).
pub const DEFAULT_MAX_IMPORT_BYTES: usize = 512 << 20;

/// Longest a CPU-heavy request waits for a blocking slot before it is answered 503: a short burst
/// queues, a sustained overload is refused.
pub const SLOT_WAIT: Duration = Duration::from_secs(2);

/// Blocking slots by default: one per core, at least two, so requests keep a core while agents train.
pub fn default_blocking_slots() -> usize {
    std::thread::available_parallelism().map_or(2, |n| n.get().max(2))
}

/// What every handler can reach.
#[derive(Clone)]
pub struct AppState {
    /// The agents.
    pub hub: Hub,
    /// API settings.
    pub options: Arc<ApiOptions>,
    /// Request counters and the metrics registry.
    pub metrics: Arc<metrics::Metrics>,
    /// Admission control for CPU-heavy requests.
    pub blocking: Arc<Semaphore>,
    /// Cancelled when the server shuts down (closes WebSockets).
    pub shutdown: CancellationToken,
}

impl AppState {
    /// State for a hub and options.
    pub fn new(hub: Hub, options: ApiOptions, shutdown: CancellationToken) -> Self {
        let slots = options.blocking_slots.max(1);
        let blocking = Arc::new(Semaphore::new(slots));
        Self {
            metrics: Arc::new(metrics::Metrics::new(hub.clone(), blocking.clone(), slots)),
            blocking,
            hub,
            options: Arc::new(options),
            shutdown,
        }
    }

    /// A blocking slot, waiting up to [`SLOT_WAIT`] for one to free; 503 after that.
    pub async fn blocking_slot(&self) -> Result<OwnedSemaphorePermit, ApiError> {
        match tokio::time::timeout(SLOT_WAIT, self.blocking.clone().acquire_owned()).await {
            Ok(Ok(slot)) => Ok(slot),
            _ => Err(ApiError::unavailable(
                "too many CPU-heavy requests at once; retry shortly",
            )),
        }
    }

    /// Runs a hub call that can wait on storage (the store's bounded queue, when SQLite stalls) on the
    /// blocking pool without taking a CPU slot, so that no runtime thread ever waits with it.
    pub async fn off_runtime<T: Send + 'static>(
        &self,
        work: impl FnOnce(&Hub) -> T + Send + 'static,
    ) -> Result<T, ApiError> {
        let hub = self.hub.clone();
        tokio::task::spawn_blocking(move || work(&hub))
            .await
            .map_err(|e| {
                tracing::error!(error = %e, "a hub call failed");
                ApiError::internal()
            })
    }

    /// Runs CPU-heavy `work` on the blocking pool, or answers 503 when no slot frees in time.
    pub async fn blocking<T: Send + 'static>(
        &self,
        work: impl FnOnce() -> T + Send + 'static,
    ) -> Result<T, ApiError> {
        run_in_slot(self.blocking_slot().await?, work).await
    }

    /// [`Self::blocking`] for work that can stop early: `work` gets a function that turns true once
    /// the request is gone (it timed out with 408, or the client left), so it stops and frees its
    /// slot instead of running on for nobody.
    pub async fn cancellable<T: Send + 'static>(
        &self,
        work: impl FnOnce(&dyn Fn() -> bool) -> T + Send + 'static,
    ) -> Result<T, ApiError> {
        /// Sets the flag when the request's future is dropped, finished or not.
        struct CancelOnDrop(Arc<AtomicBool>);
        impl Drop for CancelOnDrop {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Relaxed);
            }
        }
        let flag = Arc::new(AtomicBool::new(false));
        let _guard = CancelOnDrop(flag.clone());
        self.blocking(move || work(&|| flag.load(Ordering::Relaxed)))
            .await
    }
}

/// Runs `work` on the blocking pool holding `slot` until it ends.
pub async fn run_in_slot<T: Send + 'static>(
    slot: OwnedSemaphorePermit,
    work: impl FnOnce() -> T + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(move || {
        let _slot = slot;
        work()
    })
    .await
    .map_err(|e| {
        // A panic's text is for the log, not for clients.
        tracing::error!(error = %e, "a blocking task failed");
        ApiError::internal()
    })
}

/// Every API route: its path and method router. The OpenAPI parity test reads this list.
pub fn routes() -> Vec<(&'static str, MethodRouter<AppState>)> {
    vec![
        ("/v1/health", get(agents::health)),
        ("/v1/environments", get(agents::environments)),
        ("/v1/presets", get(agents::presets)),
        ("/v1/agents", post(agents::create).get(agents::list)),
        (
            "/v1/agents/{id}",
            get(agents::detail).delete(agents::delete),
        ),
        ("/v1/agents/{id}/train", post(agents::train)),
        ("/v1/agents/{id}/pause", agents::control(Hub::pause, false)),
        ("/v1/agents/{id}/resume", agents::control(Hub::resume, true)),
        ("/v1/agents/{id}/stop", agents::control(Hub::stop, false)),
        ("/v1/agents/{id}/episodes", get(agents::episodes)),
        ("/v1/agents/{id}/evaluations", get(agents::evaluations)),
        ("/v1/agents/{id}/evaluate", post(agents::evaluate)),
        ("/v1/agents/{id}/act", post(agents::act)),
        ("/v1/agents/{id}/clauses", get(agents::clauses)),
        ("/v1/agents/{id}/rollout", get(agents::rollout)),
        ("/v1/agents/{id}/policy-map.svg", get(policy_map::svg)),
        ("/v1/agents/{id}/prune", post(prune::prune)),
        (
            "/v1/agents/{id}/policy",
            post(policy::build).get(policy::get),
        ),
        ("/v1/agents/{id}/policy/export", get(ship::export)),
        ("/v1/agents/{id}/verify", post(ship::verify)),
        ("/v1/agents/{id}/stream", get(stream::agent_stream)),
        ("/v1/agents/{id}/env", get(remote_env::env_socket)),
        ("/v1/agents/{id}/export", get(transfer::export)),
        (
            IMPORT_PATH,
            post(transfer::import).layer(DefaultBodyLimit::disable()),
        ),
        ("/v1/sweeps", post(sweeps::create).get(sweeps::list)),
        ("/v1/sweeps/{id}", get(sweeps::get).delete(sweeps::delete)),
        ("/v1/sweeps/{id}/cancel", post(sweeps::cancel)),
        ("/v1/stream", get(stream::all_stream)),
        ("/v1/keys", post(keys::create).get(keys::list)),
        (
            "/v1/keys/{id}",
            get(keys::get).patch(keys::update).delete(keys::revoke),
        ),
        ("/v1/audit", get(keys::audit)),
        ("/metrics", get(metrics::render)),
    ]
}

/// The full application: routes, limits, auth, metrics and the dashboard.
pub fn router(state: AppState) -> Router {
    let mut api = Router::new();
    for (path, route) in routes() {
        api = api.route(path, route);
    }
    let api = api
        .route("/v1/{*rest}", axum::routing::any(agents::unknown_route))
        .method_not_allowed_fallback(agents::method_not_allowed);
    let api = match &state.options.static_dir {
        Some(dir) => api.fallback_service(tower_http::services::ServeDir::new(dir)),
        None => api.fallback(dashboard::embedded),
    };
    with_layers(api, state)
}

/// Wraps routes in the server's layers: auth, body limit, deadline, a panic guard that answers 500 in
/// the error shape (the panic's text goes to the log, never to the client), and outermost the request
/// metrics, so that 408s and those 500s are counted and timed too.
fn with_layers(api: Router<AppState>, state: AppState) -> Router {
    api.layer(axum::middleware::from_fn_with_state(
        state.clone(),
        refuse_oversized,
    ))
    .layer(axum::middleware::from_fn_with_state(
        state.clone(),
        auth::authorize,
    ))
    .layer(DefaultBodyLimit::max(state.options.max_body_bytes))
    .layer(axum::middleware::from_fn_with_state(
        state.clone(),
        deadline,
    ))
    .layer(tower_http::catch_panic::CatchPanicLayer::custom(
        panic_response,
    ))
    .layer(axum::middleware::from_fn_with_state(
        state.clone(),
        metrics::count,
    ))
    .with_state(state)
}

/// Largest oversized body read and discarded so that its 413 reaches the client.
const DRAIN_MAX: u64 = 64 << 20;
/// Longest spent discarding an oversized body.
const DRAIN_TIMEOUT: Duration = Duration::from_secs(10);

/// Answers 413 to a body declared larger than the route takes. It first reads and discards the body
/// (up to [`DRAIN_MAX`]): a client that writes its whole body before reading (Python's urllib and
/// requests do) would otherwise see the connection reset instead of the answer.
async fn refuse_oversized(
    axum::extract::State(state): axum::extract::State<AppState>,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    use axum::response::IntoResponse;
    use futures_util::StreamExt;
    let limit = if request.uri().path() == IMPORT_PATH {
        state.options.max_import_bytes
    } else {
        state.options.max_body_bytes
    };
    let declared = request
        .headers()
        .get(axum::http::header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok()?.parse::<u64>().ok());
    let Some(declared) = declared.filter(|&n| n > limit as u64) else {
        return next.run(request).await;
    };
    if declared <= DRAIN_MAX {
        let mut body = request.into_body().into_data_stream();
        let drain = async { while let Some(Ok(_)) = body.next().await {} };
        let _ = tokio::time::timeout(DRAIN_TIMEOUT, drain).await;
    }
    let mut response = ApiError::new(
        ErrorCode::BodyTooLarge,
        format!("the body is {declared} bytes; this route takes at most {limit}"),
    )
    .into_response();
    response.headers_mut().insert(
        axum::http::header::CONNECTION,
        axum::http::HeaderValue::from_static("close"),
    );
    response
}

/// The answer to a request whose handler panicked.
fn panic_response(panic: Box<dyn std::any::Any + Send>) -> axum::response::Response {
    use axum::response::IntoResponse;
    let text = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("(no message)");
    tracing::error!(panic = text, "a request handler panicked");
    ApiError::internal().into_response()
}

/// Answers 408 in the API's error shape when a request takes longer than the configured timeout.
async fn deadline(
    axum::extract::State(state): axum::extract::State<AppState>,
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    use axum::response::IntoResponse;
    match tokio::time::timeout(state.options.request_timeout, next.run(request)).await {
        Ok(response) => response,
        Err(_) => ApiError::new(
            ErrorCode::Timeout,
            format!(
                "the request took longer than {:?}",
                state.options.request_timeout
            ),
        )
        .into_response(),
    }
}

/// Serves `state`'s API on `listener` until `shutdown` is cancelled, then stops accepting, closes
/// WebSockets and waits for in-flight requests.
pub async fn serve(listener: TcpListener, state: AppState) -> std::io::Result<()> {
    use axum::serve::ListenerExt;
    let shutdown = state.shutdown.clone();
    let app = router(state).into_make_service_with_connect_info::<SocketAddr>();
    // Small frames go out at once: a remote environment's request-and-reply steps would otherwise
    // wait on Nagle's algorithm and the peer's delayed acknowledgement.
    let listener = listener.tap_io(|tcp| {
        let _ = tcp.set_nodelay(true);
    });
    axum::serve(listener, app)
        .with_graceful_shutdown(async move { shutdown.cancelled().await })
        .await
}

#[cfg(test)]
mod tests {
    use super::*;
    use tower::ServiceExt;

    #[tokio::test]
    async fn a_panicking_handler_answers_500_in_the_error_shape_without_its_text() {
        let state = AppState::new(
            Hub::new(Default::default()),
            ApiOptions::default(),
            CancellationToken::new(),
        );
        async fn boom() -> &'static str {
            panic!("secret internals")
        }
        let api = Router::new().route("/v1/boom", get(boom));
        let response = with_layers(api, state)
            .oneshot(
                axum::http::Request::get("/v1/boom")
                    .body(axum::body::Body::empty())
                    .unwrap(),
            )
            .await
            .expect("an answer, not a dropped connection");
        assert_eq!(response.status(), 500);
        let body = axum::body::to_bytes(response.into_body(), 1 << 16)
            .await
            .unwrap();
        let body: serde_json::Value = serde_json::from_slice(&body).unwrap();
        assert_eq!(body["error"]["code"], "internal");
        assert!(!body.to_string().contains("secret"));
    }

    #[tokio::test]
    async fn timed_out_and_panicked_requests_are_counted_and_timed() {
        let state = AppState::new(
            Hub::new(Default::default()),
            ApiOptions {
                request_timeout: Duration::from_millis(20),
                ..ApiOptions::default()
            },
            CancellationToken::new(),
        );
        async fn never() -> &'static str {
            std::future::pending().await
        }
        async fn boom() -> &'static str {
            panic!("boom")
        }
        let api = Router::new()
            .route("/v1/never", get(never))
            .route("/v1/boom", get(boom))
            .route("/metrics", get(metrics::render));
        let app = with_layers(api, state);
        let call = |path: &'static str| {
            let app = app.clone();
            async move {
                let request = axum::http::Request::get(path)
                    .body(axum::body::Body::empty())
                    .unwrap();
                app.oneshot(request).await.unwrap()
            }
        };
        assert_eq!(call("/v1/never").await.status(), 408);
        assert_eq!(call("/v1/boom").await.status(), 500);
        let response = call("/metrics").await;
        let body = axum::body::to_bytes(response.into_body(), 1 << 20)
            .await
            .unwrap();
        let text = String::from_utf8(body.to_vec()).unwrap();
        for (route, status) in [("/v1/never", 408), ("/v1/boom", 500)] {
            let labels = format!("method=\"GET\",route=\"{route}\",status=\"{status}\"");
            assert!(
                text.contains(&format!("clausal_http_requests_total{{{labels}}} 1")),
                "{text}"
            );
            assert!(
                text.contains(&format!(
                    "clausal_http_request_duration_seconds_count{{{labels}}} 1"
                )),
                "{text}"
            );
        }
        // The request that timed out took at least the deadline: it is not in the 10 ms bucket.
        let labels = "method=\"GET\",route=\"/v1/never\",status=\"408\"";
        assert!(
            text.contains(&format!(
                "clausal_http_request_duration_seconds_bucket{{le=\"0.01\",{labels}}} 0"
            )),
            "{text}"
        );
    }
}
