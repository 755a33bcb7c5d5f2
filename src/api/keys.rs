//! `/v1/keys` (admin only): make a key (its token is in the answer once, and nowhere after), list and
//! read keys (never a secret), rename or describe one, revoke one. `/v1/audit`: the audit trail,
//! filtered, paged with an opaque cursor.

use std::sync::Arc;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::AppState;
use super::cursor::{PageParams, keyed_page};
use super::errors::{ApiError, ApiJson, from_value};
use super::extract::ApiQuery;
use crate::hub::HubError;
use crate::hub::access::audit::{AuditEntry, AuditFilter, Outcome};
use crate::hub::access::scope::{ActionGrant, AgentPattern};
use crate::hub::access::{ApiKey, KeyError, KeyLimits, NewKey};
use crate::hub::agent::AgentName;
use crate::timestamp::Timestamp;

/// Body of `POST /v1/keys`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CreateKey {
    name: AgentName,
    #[serde(default)]
    description: Option<String>,
    actions: Vec<ActionGrant>,
    agents: Vec<AgentPattern>,
    #[serde(default)]
    expires_at: Option<Timestamp>,
    #[serde(default)]
    max_agents: Option<u32>,
    #[serde(default)]
    max_training_jobs: Option<u32>,
    #[serde(default)]
    requests_per_minute: Option<u32>,
}

/// Body of `PATCH /v1/keys/{id}`: what changes (a `description` of null clears it).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct UpdateKey {
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    name: Option<AgentName>,
    #[serde(default, with = "serde_with_null")]
    description: Option<Option<String>>,
}

/// Tells an absent field (`None`) from a null one (`Some(None)`).
mod serde_with_null {
    use serde::{Deserialize, Deserializer};

    pub fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Option<Option<String>>, D::Error> {
        Option::<String>::deserialize(deserializer).map(Some)
    }
}

/// Longest description, in characters.
const MAX_DESCRIPTION_CHARS: usize = 1_000;

/// A key as the API shows it: never its secret.
#[derive(Debug, Serialize)]
pub(super) struct KeyView {
    id: String,
    name: String,
    description: Option<String>,
    actions: Vec<ActionGrant>,
    agents: Vec<AgentPattern>,
    expires_at: Option<Timestamp>,
    created_at: Timestamp,
    revoked_at: Option<Timestamp>,
    /// `active`, `expired` or `revoked`.
    status: &'static str,
    #[serde(flatten)]
    limits: KeyLimits,
}

fn view(key: &ApiKey) -> KeyView {
    let status = match key.lapse(Timestamp::now()) {
        None => "active",
        Some(crate::hub::access::Lapse::Expired) => "expired",
        Some(crate::hub::access::Lapse::Revoked) => "revoked",
    };
    KeyView {
        id: key.id.clone(),
        name: key.name.clone(),
        description: key.description.clone(),
        actions: key.actions.clone(),
        agents: key.agents.clone(),
        expires_at: key.expires_at,
        created_at: key.created_at,
        revoked_at: key.revoked_at,
        status,
        limits: key.limits,
    }
}

/// A new key's answer: its view and, this once, its token.
#[derive(Debug, Serialize)]
pub(super) struct CreatedKey {
    #[serde(flatten)]
    key: KeyView,
    /// The bearer token: `<id>.<secret>`.
    token: String,
}

fn check_description(description: Option<&String>) -> Result<(), ApiError> {
    match description {
        Some(text) if text.chars().count() > MAX_DESCRIPTION_CHARS => Err(ApiError::invalid(
            format!("description must be at most {MAX_DESCRIPTION_CHARS} characters"),
        )
        .at("description")),
        _ => Ok(()),
    }
}

fn positive(field: &str, value: Option<u32>) -> Result<(), ApiError> {
    match value {
        Some(0) => Err(ApiError::invalid(format!("{field} must be at least 1")).at(field)),
        _ => Ok(()),
    }
}

pub(super) async fn create(
    State(state): State<AppState>,
    ApiJson(document): ApiJson<Value>,
) -> Result<
    (
        StatusCode,
        [(header::HeaderName, String); 1],
        Json<CreatedKey>,
    ),
    ApiError,
> {
    let body: CreateKey = from_value(&document)?;
    if body.actions.is_empty() {
        return Err(ApiError::invalid("actions must name at least one action").at("actions"));
    }
    if body.agents.is_empty() {
        return Err(ApiError::invalid(
            "agents must have at least one pattern (\"*\" for every agent)",
        )
        .at("agents"));
    }
    if body.expires_at.is_some_and(|at| at <= Timestamp::now()) {
        return Err(ApiError::invalid("expires_at must be in the future").at("expires_at"));
    }
    check_description(body.description.as_ref())?;
    positive("max_agents", body.max_agents)?;
    positive("max_training_jobs", body.max_training_jobs)?;
    positive("requests_per_minute", body.requests_per_minute)?;
    let new = NewKey {
        name: body.name.as_str().to_string(),
        description: body.description,
        actions: body.actions,
        agents: body.agents,
        expires_at: body.expires_at,
        limits: KeyLimits {
            max_agents: body.max_agents,
            max_training_jobs: body.max_training_jobs,
            requests_per_minute: body.requests_per_minute,
        },
    };
    let (key, token) = state
        .off_runtime(move |hub| hub.access().create(new))
        .await?
        .map_err(key_error)?;
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, format!("/v1/keys/{}", key.id))],
        Json(CreatedKey {
            key: view(&key),
            token,
        }),
    ))
}

pub(super) async fn list(
    State(state): State<AppState>,
    ApiQuery(params): ApiQuery<PageParams>,
) -> Result<Json<Value>, ApiError> {
    let mut keys: Vec<Arc<ApiKey>> = state.hub.access().list();
    keys.sort_by(|a, b| a.created_at.cmp(&b.created_at).then(a.id.cmp(&b.id)));
    let views: Vec<KeyView> = keys.iter().map(|k| view(k)).collect();
    let order: Vec<(f64, &str)> = keys
        .iter()
        .map(|k| (k.created_at.unix_seconds(), k.id.as_str()))
        .collect();
    keyed_page(&views, &order, &params)
}

fn not_found(id: &str) -> ApiError {
    ApiError::not_found(format!("no key with id {id:?}"))
}

/// A key error as the API answers it: 503 when storage failed, 500 otherwise.
fn key_error(e: KeyError) -> ApiError {
    match e {
        KeyError::Storage(e) => HubError::Storage(e).into(),
        KeyError::Randomness(message) => {
            tracing::error!(error = %message, "could not make a key");
            ApiError::internal()
        }
    }
}

/// The key a change found (with the id asked for), or 404.
fn found(
    (key, id): (Result<Option<Arc<ApiKey>>, KeyError>, String),
) -> Result<Arc<ApiKey>, ApiError> {
    key.map_err(key_error)?.ok_or_else(|| not_found(&id))
}

pub(super) async fn get(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<KeyView>, ApiError> {
    let key = state.hub.access().get(&id).ok_or_else(|| not_found(&id))?;
    Ok(Json(view(&key)))
}

pub(super) async fn update(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(document): ApiJson<Value>,
) -> Result<Json<KeyView>, ApiError> {
    let body: UpdateKey = from_value(&document)?;
    check_description(body.description.as_ref().and_then(Option::as_ref))?;
    let name = body.name.map(|n| n.as_str().to_string());
    let key = state
        .off_runtime(move |hub| {
            let key = hub.access().update(&id, name, body.description);
            (key, id)
        })
        .await?;
    let key = found(key)?;
    Ok(Json(view(&key)))
}

pub(super) async fn revoke(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    let key = state
        .off_runtime(move |hub| (hub.access().revoke(&id), id))
        .await?;
    found(key)?;
    Ok(StatusCode::NO_CONTENT)
}

/// Query of `GET /v1/audit`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AuditQuery {
    key: Option<String>,
    resource: Option<String>,
    method: Option<String>,
    outcome: Option<Outcome>,
    since: Option<Timestamp>,
    until: Option<Timestamp>,
    limit: Option<usize>,
    cursor: Option<String>,
}

/// An audit entry as the API shows it: with its outcome.
#[derive(Serialize)]
struct AuditView<'a> {
    #[serde(flatten)]
    entry: &'a AuditEntry,
    outcome: Outcome,
}

pub(super) async fn audit(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<AuditQuery>,
) -> Result<Json<Value>, ApiError> {
    let filter = AuditFilter {
        key: query.key,
        resource: query.resource,
        method: query.method,
        outcome: query.outcome,
        since: query.since,
        until: query.until,
    };
    let entries = state.hub.access().audit_log().query(&filter);
    let order: Vec<(f64, &str)> = entries
        .iter()
        .map(|e| (e.at.unix_seconds(), e.id.as_str()))
        .collect();
    let views: Vec<AuditView> = entries
        .iter()
        .map(|entry| AuditView {
            entry,
            outcome: entry.outcome(),
        })
        .collect();
    let params = PageParams {
        limit: query.limit,
        cursor: query.cursor,
    };
    keyed_page(&views, &order, &params)
}
