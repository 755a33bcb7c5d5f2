//! Sweep routes: start a sweep (202 with its trials), list sweeps, one sweep with its progress and
//! results table, cancel, delete. The spec, the scheduling and the table maths live in the hub.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::AppState;
use super::caller::Caller;
use super::cursor::{PageParams, keyed_page};
use super::errors::{ApiError, ApiJson, from_value};
use super::extract::ApiQuery;
use super::idempotent;
use crate::api::errors::ErrorCode;
use crate::hub::Once;
use crate::hub::idempotency::KeyScope;
use crate::hub::sweep::{Progress, Sweep, SweepError, SweepSpec, SweepStatus};

impl From<SweepError> for ApiError {
    fn from(e: SweepError) -> Self {
        let message = e.to_string();
        match e {
            SweepError::Spec(spec) => ApiError::new(ErrorCode::InvalidSweep, message).at(spec.path),
            SweepError::NotFound(_) => ApiError::not_found(message),
            SweepError::NotRunning(_) => ApiError::new(ErrorCode::InvalidState, message),
            SweepError::Hub(e) => e.into(),
            SweepError::Executor(_) => ApiError::new(ErrorCode::ExecutorUnavailable, message),
        }
    }
}

#[derive(Serialize)]
struct SweepSummary<'a> {
    id: &'a str,
    name: &'a str,
    status: SweepStatus,
    /// `cancelled` while an accepted cancel is being carried out.
    requested_status: Option<SweepStatus>,
    created_at: crate::timestamp::Timestamp,
    progress: Progress,
    best: Option<usize>,
}

fn summary(sweep: &Sweep) -> SweepSummary<'_> {
    SweepSummary {
        id: sweep.id(),
        name: &sweep.spec().name,
        status: sweep.status(),
        requested_status: sweep.requested_status(),
        created_at: sweep.created_at(),
        progress: sweep.progress(),
        best: sweep.table().best,
    }
}

/// A sweep with its spec, trials (curves only when asked for) and results table.
fn detail(sweep: &Sweep, curves: bool) -> Value {
    let expansion = sweep.expansion();
    let trials: Vec<Value> = sweep
        .trials()
        .into_iter()
        .enumerate()
        .map(|(i, state)| {
            let trial = &expansion.trials[i];
            let mut value = json!({"index": i, "setting": trial.setting, "seed": trial.seed});
            let state = serde_json::to_value(state).expect("trial states serialize");
            if let Value::Object(fields) = state {
                for (k, v) in fields {
                    value[k] = v;
                }
            }
            if !curves && let Some(result) = value.get_mut("result") {
                result.as_object_mut().map(|r| r.remove("curve"));
            }
            value
        })
        .collect();
    let mut value = serde_json::to_value(summary(sweep)).expect("summaries serialize");
    value["spec"] = serde_json::to_value(sweep.spec()).expect("specs serialize");
    value["settings"] = json!(expansion.settings);
    value["table"] = serde_json::to_value(sweep.table()).expect("tables serialize");
    value["trials"] = json!(trials);
    if let Some(cluster) = sweep.cluster() {
        value["cluster"] = serde_json::to_value(cluster).expect("cluster jobs serialize");
    }
    value
}

/// `POST /v1/sweeps`; with an `Idempotency-Key`, a retry of the same request answers with the sweep
/// the first one started (as it is now, and `Idempotent-Replayed: true`).
pub(super) async fn create(
    State(state): State<AppState>,
    caller: Caller,
    headers: axum::http::HeaderMap,
    ApiJson(document): ApiJson<Value>,
) -> Result<Response, ApiError> {
    let key = idempotent::key(&headers)?;
    let spec: SweepSpec = from_value(&document)?;
    let hub = state.hub.clone();
    let made = state
        .blocking(move || {
            hub.create_once(
                KeyScope::Sweeps,
                key.as_deref(),
                &document,
                || hub.start_sweep(spec),
                |sweep| sweep.id(),
            )
        })
        .await??;
    Ok(match made {
        Once::Made(sweep) => {
            caller.made(&state.hub, sweep.id());
            accepted(&sweep)
        }
        Once::Replay(id) => {
            let sweep = state.hub.sweep(&id).map_err(|_| {
                ApiError::not_found(format!(
                    "sweep {id}, which this Idempotency-Key started, has been deleted since"
                ))
            })?;
            idempotent::replayed(accepted(&sweep))
        }
    })
}

/// 202 with the sweep's detail and `Location` naming it.
fn accepted(sweep: &Sweep) -> Response {
    let location = format!("/v1/sweeps/{}", sweep.id());
    (
        StatusCode::ACCEPTED,
        [(axum::http::header::LOCATION, location)],
        Json(detail(sweep, false)),
    )
        .into_response()
}

pub(super) async fn list(
    State(state): State<AppState>,
    caller: Caller,
    ApiQuery(params): ApiQuery<PageParams>,
) -> Result<Json<Value>, ApiError> {
    let mut sweeps = state.hub.sweeps();
    sweeps.retain(|s| caller.sees_sweep(&state.hub, s.id()));
    let summaries: Vec<SweepSummary> = sweeps.iter().map(|s| summary(s)).collect();
    let keys: Vec<(f64, &str)> = sweeps
        .iter()
        .map(|s| (s.created_at().unix_seconds(), s.id()))
        .collect();
    keyed_page(&summaries, &keys, &params)
}

/// Query of `GET /v1/sweeps/{id}`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DetailQuery {
    #[serde(default)]
    curves: bool,
}

pub(super) async fn get(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<DetailQuery>,
) -> Result<Json<Value>, ApiError> {
    let sweep = state.hub.sweep(&id)?;
    Ok(Json(detail(&sweep, query.curves)))
}

pub(super) async fn cancel(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<(StatusCode, Json<Value>), ApiError> {
    let sweep = state
        .off_runtime(move |hub| hub.cancel_sweep(&id))
        .await??;
    Ok((StatusCode::ACCEPTED, Json(detail(&sweep, false))))
}

pub(super) async fn delete(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    state
        .off_runtime(move |hub| hub.delete_sweep(&id))
        .await??;
    Ok(StatusCode::NO_CONTENT)
}
