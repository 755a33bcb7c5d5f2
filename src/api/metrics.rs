//! Prometheus metrics: requests by route and status, agents by status, environment steps, and each
//! training agent's steps per second.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::Mutex;

use axum::extract::{MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::AppState;
use crate::hub::Status;

/// Request counters keyed by (method, route template, status).
#[derive(Debug, Default)]
pub struct Metrics {
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
}

/// The middleware that counts every request by its route template.
pub async fn count(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let method = request.method().to_string();
    let response = next.run(request).await;
    let status = response.status().as_u16();
    *state
        .metrics
        .requests
        .lock()
        .expect("metrics lock")
        .entry((method, route, status))
        .or_default() += 1;
    response
}

/// `GET /metrics` in the Prometheus text format.
pub async fn render(State(state): State<AppState>) -> impl IntoResponse {
    let mut out = String::new();
    out.push_str("# HELP clausal_http_requests_total HTTP requests by method, route and status.\n");
    out.push_str("# TYPE clausal_http_requests_total counter\n");
    for ((method, route, status), n) in state.metrics.requests.lock().expect("metrics lock").iter()
    {
        let _ = writeln!(
            out,
            "clausal_http_requests_total{{method=\"{method}\",route=\"{route}\",status=\"{status}\"}} {n}"
        );
    }
    let agents = state.hub.list();
    out.push_str("# HELP clausal_agents Agents by status.\n# TYPE clausal_agents gauge\n");
    for status in Status::ALL {
        let n = agents.iter().filter(|a| a.state().status == status).count();
        let _ = writeln!(out, "clausal_agents{{status=\"{}\"}} {n}", status.name());
    }
    out.push_str("# HELP clausal_env_steps_total Environment steps taken by all agents.\n");
    out.push_str("# TYPE clausal_env_steps_total counter\n");
    let _ = writeln!(out, "clausal_env_steps_total {}", state.hub.env_steps());
    let storage = state.hub.storage_health();
    out.push_str("# HELP clausal_store_failed_writes_total Writes the store could not commit.\n");
    out.push_str("# TYPE clausal_store_failed_writes_total counter\n");
    let _ = writeln!(
        out,
        "clausal_store_failed_writes_total {}",
        storage.failed_writes
    );
    out.push_str("# HELP clausal_trainer_steps_per_second Environment steps per second of training agents.\n");
    out.push_str("# TYPE clausal_trainer_steps_per_second gauge\n");
    for agent in agents.iter() {
        let s = agent.state();
        if s.status == Status::Training {
            let _ = writeln!(
                out,
                "clausal_trainer_steps_per_second{{agent=\"{}\"}} {}",
                agent.id(),
                s.steps_per_s
            );
        }
    }
    ([("content-type", "text/plain; version=0.0.4")], out)
}
