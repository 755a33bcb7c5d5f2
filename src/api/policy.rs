//! Compact-policy routes: `POST …/policy` distils the agent's served policy into a few interval rules
//! (on the blocking pool, answering 200 with the policy when done), `GET …/policy` returns it as JSON
//! or, with `?format=c|python|rust`, as dependency-free source code (what `…/policy/export` writes
//! for `policy=compact`).

use axum::Json;
use axum::extract::{Path, State};
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::json;

use super::AppState;
use super::errors::{ApiError, json_or_default};
use super::extract::ApiQuery;
use super::ship::{Language, source_file};
use crate::hub::job::Whole;
use crate::hub::serving::PolicyChoice;
use crate::rl::compact::Limits;

/// Body of `POST …/policy` (every field optional).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BuildRequest {
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    max_rules_per_action: Option<Whole>,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    max_conditions: Option<Whole>,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    seed: Option<Whole>,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    min_interval_share: Option<f64>,
}

fn limit(value: Option<Whole>, default: usize, name: &str) -> Result<usize, ApiError> {
    value.map_or(Ok(default), |Whole(n)| super::extract::count(name, n))
}

pub(super) async fn build(
    State(state): State<AppState>,
    Path(id): Path<String>,
    body: axum::body::Bytes,
) -> Result<Json<serde_json::Value>, ApiError> {
    let body: BuildRequest = json_or_default(&body)?;
    let defaults = Limits::default();
    let limits = Limits {
        max_rules_per_action: limit(
            body.max_rules_per_action,
            defaults.max_rules_per_action,
            "max_rules_per_action",
        )?,
        max_conditions: limit(
            body.max_conditions,
            defaults.max_conditions,
            "max_conditions",
        )?,
        min_interval_share: body
            .min_interval_share
            .unwrap_or(defaults.min_interval_share),
    };
    limits
        .check()
        .map_err(|(field, message)| ApiError::invalid(format!("{field}: {message}")))?;
    let agent = state.hub.get(&id)?;
    let seed = body.seed.map_or(agent.config().seed, |s| s.0);
    let hub = state.hub.clone();
    let policy = state
        .cancellable(move |cancelled| hub.build_policy(&id, limits, seed, cancelled))
        .await??;
    Ok(Json(json!(*policy)))
}

/// Query of `GET …/policy`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GetQuery {
    format: Option<Format>,
}

/// How `GET …/policy` writes the policy.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum Format {
    Json,
    C,
    Python,
    Rust,
}

pub(super) async fn get(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<GetQuery>,
) -> Result<Response, ApiError> {
    let agent = state.hub.get(&id)?;
    // The same answer as every other route that needs the compact policy (409 no_policy).
    let policy = agent.compact_policy()?;
    let language = match query.format.unwrap_or(Format::Json) {
        Format::Json => return Ok(Json(json!(*policy)).into_response()),
        Format::C => Language::C,
        Format::Python => Language::Python,
        Format::Rust => Language::Rust,
    };
    source_file(&agent, PolicyChoice::Compact, language)
}
