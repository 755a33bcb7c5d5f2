//! `POST /v1/agents/{id}/prune`: a trained Tsetlin-machine agent cut to a clause budget becomes a new
//! agent derived from it (on the blocking pool; 201 with the new agent when done).

use axum::extract::{Path, State};
use axum::response::Response;
use serde::Deserialize;

use super::AppState;
use super::agents::created;
use super::caller::Caller;
use super::errors::{ApiError, ApiJson};
use crate::hub::agent::AgentName;
use crate::hub::job::{Budget, DEFAULT_EVAL_EPISODES, TrainRequest, Whole};
use crate::hub::prune::PruneRequest;

/// Body of `POST …/prune`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PruneBody {
    max_clauses: Whole,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    seed: Option<Whole>,
    #[serde(default)]
    name: Option<AgentName>,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    fine_tune_steps: Option<Whole>,
}

pub(super) async fn prune(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
    ApiJson(body): ApiJson<PruneBody>,
) -> Result<Response, ApiError> {
    let fine_tune = body
        .fine_tune_steps
        .map(|Whole(steps)| {
            Budget::parse(None, Some(steps))
                .and_then(|budget| TrainRequest::new(budget, 0, DEFAULT_EVAL_EPISODES))
                .map_err(|e| ApiError::invalid(format!("fine_tune_steps: {e}")))
        })
        .transpose()?;
    caller.may_create(&state.hub, body.name.as_ref().map(AgentName::as_str))?;
    let request = PruneRequest {
        fine_tune,
        max_clauses: usize::try_from(body.max_clauses.0).unwrap_or(usize::MAX),
        seed: body.seed.map(|s| s.0),
        name: body.name,
    };
    let hub = state.hub.clone();
    let agent = state
        .cancellable(move |cancelled| hub.prune(&id, request, cancelled))
        .await??;
    caller.made(&state.hub, agent.id());
    Ok(created(&state.hub, &agent))
}
