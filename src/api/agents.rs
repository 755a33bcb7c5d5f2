//! REST handlers: environments, presets, agents and their lifecycle, history, evaluation, acting with
//! explanations, clause summaries and rollouts.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::AppState;
use super::caller::Caller;
use super::cursor::{PageParams, keyed_page, page};
use super::errors::{ApiError, ApiJson, from_value};
use super::extract::{ApiQuery, count};
use super::idempotent;
use crate::api::errors::ErrorCode;
use crate::env;
use crate::hub::idempotency::KeyScope;
use crate::hub::job::Whole;
use crate::hub::reason::{Reason, ReasonCode};
use crate::hub::serving::{AgentDecision, PolicyChoice};
use crate::hub::{Agent, AgentName, Hub, Once, StorageHealth, TrainRequest};
use crate::rl::AgentConfig;
use crate::rl::interpret::{ClauseOrder, DEFAULT_TOP};
use crate::rl::presets::{self as preset_list, ResolveError};

/// Query of `GET /v1/agents`: a page, optionally only one sweep's trial agents.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AgentListQuery {
    limit: Option<usize>,
    cursor: Option<String>,
    sweep: Option<String>,
    status: Option<crate::hub::Status>,
    env: Option<String>,
}

pub(super) async fn health(State(state): State<AppState>) -> Json<Value> {
    let storage = state.hub.storage_health();
    let mut body = json!({
        "status": if storage.is_ok() { "ok" } else { "degraded" },
        "version": env!("CARGO_PKG_VERSION"),
        "agents": state.hub.len(),
        "storage": {
            "failed_writes": storage.failed_writes,
            "unsaved_checkpoints": storage.unsaved_checkpoints.len(),
        },
    });
    if let Some(error) = storage.last_error {
        body["reason"] = json!(format!(
            "{} writes could not be stored; the last: {error}",
            storage.failed_writes
        ));
    }
    Json(body)
}

pub(super) async fn environments(
    ApiQuery(params): ApiQuery<PageParams>,
) -> Result<Json<Value>, ApiError> {
    page(&env::specs(), &params)
}

#[derive(Serialize)]
struct PresetView {
    name: String,
    description: String,
    config: AgentConfig,
}

pub(super) async fn presets(
    ApiQuery(params): ApiQuery<PageParams>,
) -> Result<Json<Value>, ApiError> {
    let items: Vec<PresetView> = preset_list::all()
        .into_iter()
        .map(|p| PresetView {
            name: p.name,
            description: p.description,
            config: p.config,
        })
        .collect();
    page(&items, &params)
}

/// Body of `POST /v1/agents`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CreateAgent {
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    name: Option<AgentName>,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    preset: Option<String>,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    config: Option<Value>,
}

impl From<ResolveError> for ApiError {
    fn from(e: ResolveError) -> Self {
        let field = match &e {
            ResolveError::UnknownPreset(_) => Some("preset".to_string()),
            ResolveError::NotAnObject => Some("config".to_string()),
            ResolveError::Mistyped { field, .. } => Some(format!("config.{field}")),
            ResolveError::Invalid(invalid) => Some(format!("config.{}", invalid.field)),
            ResolveError::Nothing | ResolveError::Shape(_) => None,
        };
        let code = match e {
            ResolveError::UnknownPreset(_) => ErrorCode::UnknownPreset,
            _ => ErrorCode::InvalidConfig,
        };
        let error = ApiError::new(code, e.to_string());
        match field {
            Some(field) => error.at(field),
            None => error,
        }
    }
}

#[derive(Serialize)]
pub(super) struct AgentView {
    id: String,
    name: Option<String>,
    preset: Option<String>,
    env: String,
    approximator: &'static str,
    status: crate::hub::Status,
    /// The status an accepted pause or stop leads to, until the agent reaches it.
    requested_status: Option<crate::hub::Status>,
    /// The lifecycle commands its status allows now.
    allowed: Vec<&'static str>,
    /// For a remote environment, what it declares and whether a client is connected to its WebSocket
    /// now.
    #[serde(skip_serializing_if = "Option::is_none")]
    remote: Option<Value>,
    reason: Option<String>,
    /// The reason's code, for programs.
    reason_code: Option<ReasonCode>,
    created_at: crate::timestamp::Timestamp,
    sweep: Option<crate::hub::sweep::SweepTag>,
    /// A summary of its compact policy, if one was built.
    policy: Option<Value>,
    /// The policy it acts with by default: `full` (its machine) or `compact` (`selection.distill`).
    serves: PolicyChoice,
    /// The agent it was pruned from, if it was.
    derived_from: Option<String>,
    /// The id of the scoped key that made it (absent when the master token, or anyone on a server
    /// without one, did).
    #[serde(skip_serializing_if = "Option::is_none")]
    created_by: Option<String>,
    /// What the pruning that made it did (pruned agents).
    #[serde(skip_serializing_if = "Option::is_none")]
    pruning: Option<crate::rl::prune::PruneReport>,
    progress: Value,
    #[serde(skip_serializing_if = "Option::is_none")]
    config: Option<AgentConfig>,
}

/// An agent's view; `storage` turns a checkpoint that could not be stored into its status reason.
fn view(agent: &Agent, with_config: bool, storage: &StorageHealth, hub: &Hub) -> AgentView {
    let state = agent.state();
    let reason = match storage.unsaved_checkpoints.get(agent.id()) {
        Some(error) => Some(match &state.reason {
            Some(reason) => Reason::new(
                reason.code,
                format!(
                    "{}; its latest checkpoint could not be stored: {error}",
                    reason.message
                ),
            ),
            None => Reason::new(
                ReasonCode::CheckpointUnsaved,
                format!("its latest checkpoint could not be stored: {error}"),
            ),
        }),
        None => state.reason.clone(),
    };
    AgentView {
        id: agent.id().to_string(),
        name: agent.name().map(String::from),
        preset: agent.preset().map(String::from),
        env: agent.config().env.clone(),
        approximator: agent.config().approximator.kind(),
        status: state.status,
        requested_status: agent.requested_status(),
        allowed: state.status.allowed_commands(),
        remote: agent.remote_link().map(|link| {
            let spec = link.spec();
            let limit = (spec.max_episode_steps != u32::MAX).then_some(spec.max_episode_steps);
            let threshold = spec.solved_threshold.is_finite().then_some(spec.solved_threshold);
            json!({
                "connected": link.connected(),
                "env": spec.name,
                "observations": spec.observations.iter().map(|f| f.name).collect::<Vec<_>>(),
                "actions": spec.actions,
                "max_episode_steps": limit,
                "solved_threshold": threshold,
            })
        }),
        reason_code: reason.as_ref().map(|r| r.code),
        reason: reason.map(|r| r.message),
        created_at: agent.created_at(),
        sweep: agent.sweep().cloned(),
        policy: agent.policy().map(|p| {
            json!({"built_at_episode": p.built_at_episode, "rules": p.rule_count(), "fidelity": p.fidelity})
        }),
        serves: agent.resolve(PolicyChoice::Served),
        derived_from: agent.derivation().map(|d| d.derived_from.clone()),
        created_by: hub.access().owner(agent.id()),
        pruning: agent.derivation().map(|d| d.pruning.clone()),
        progress: json!({
            "episodes": state.episodes,
            "steps": state.steps,
            "steps_per_s": state.steps_per_s,
            "last_evaluation": state.last_evaluation,
            "best_evaluation": state.best_evaluation,
            "job": state.remaining_job(),
        }),
        config: with_config.then(|| agent.config().clone().into_inner()),
    }
}

/// The answer to a request that made agent `agent`: 201 with its view (and configuration), and
/// `Location` naming it.
pub(super) fn created(hub: &Hub, agent: &Agent) -> Response {
    (
        StatusCode::CREATED,
        [(header::LOCATION, format!("/v1/agents/{}", agent.id()))],
        agent_json(hub, agent, true),
    )
        .into_response()
}

/// One agent's JSON view (with its configuration when `with_config`).
pub(super) fn agent_json(hub: &Hub, agent: &Agent, with_config: bool) -> Json<AgentView> {
    Json(view(agent, with_config, &hub.storage_health(), hub))
}

/// `POST /v1/agents`; with an `Idempotency-Key`, a retry of the same request answers with the agent
/// the first one made (its current view, and `Idempotent-Replayed: true`).
pub(super) async fn create(
    State(state): State<AppState>,
    caller: Caller,
    headers: header::HeaderMap,
    ApiJson(document): ApiJson<Value>,
) -> Result<Response, ApiError> {
    let key = idempotent::key(&headers)?;
    let body: CreateAgent = from_value(&document)?;
    let config = preset_list::resolve(body.preset.as_deref(), body.config.as_ref())?;
    caller.may_create(&state.hub, body.name.as_ref().map(AgentName::as_str))?;
    let hub = state.hub.clone();
    let made = state
        .blocking(move || {
            hub.create_once(
                KeyScope::Agents,
                key.as_deref(),
                &document,
                || hub.create(body.name, body.preset, config),
                |agent| agent.id(),
            )
        })
        .await??;
    match made {
        Once::Made(agent) => {
            caller.made(&state.hub, agent.id());
            Ok(created(&state.hub, &agent))
        }
        Once::Replay(id) => {
            let agent = state.hub.get(&id).map_err(|_| {
                ApiError::not_found(format!(
                    "agent {id}, which this Idempotency-Key created, has been deleted since"
                ))
            })?;
            Ok(idempotent::replayed(created(&state.hub, &agent)))
        }
    }
}

pub(super) async fn list(
    State(state): State<AppState>,
    caller: Caller,
    ApiQuery(query): ApiQuery<AgentListQuery>,
) -> Result<Json<Value>, ApiError> {
    let storage = state.hub.storage_health();
    let agents: Vec<_> = state
        .hub
        .list()
        .into_iter()
        .filter(|a| {
            caller.reaches(a)
                && query
                    .sweep
                    .as_ref()
                    .is_none_or(|s| a.sweep().is_some_and(|t| t.sweep == *s))
                && query.env.as_ref().is_none_or(|e| a.config().env == *e)
                && query.status.is_none_or(|s| a.state().status == s)
        })
        .collect();
    let views: Vec<AgentView> = agents
        .iter()
        .map(|a| view(a, false, &storage, &state.hub))
        .collect();
    let keys: Vec<(f64, &str)> = agents
        .iter()
        .map(|a| (a.created_at().unix_seconds(), a.id()))
        .collect();
    let params = PageParams {
        limit: query.limit,
        cursor: query.cursor,
    };
    keyed_page(&views, &keys, &params)
}

pub(super) async fn detail(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<AgentView>, ApiError> {
    Ok(agent_json(&state.hub, &*state.hub.get(&id)?, true))
}

pub(super) async fn delete(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    state.off_runtime(move |hub| hub.delete(&id)).await??;
    Ok(StatusCode::NO_CONTENT)
}

pub(super) async fn train(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
    ApiJson(job): ApiJson<TrainRequest>,
) -> Result<(StatusCode, Json<AgentView>), ApiError> {
    caller.may_start_job(&state.hub)?;
    let agent = state
        .off_runtime(move |hub| hub.train(&id, job).and_then(|()| hub.get(&id)))
        .await??;
    caller.started(&state.hub, agent.id());
    Ok((StatusCode::ACCEPTED, agent_json(&state.hub, &agent, false)))
}

/// A `POST` route that sends one lifecycle command (pause, resume, stop) and answers 202 with the
/// agent; a command that `starts_job` (resume) counts against the key's `max_training_jobs`.
pub(super) fn control(
    command: fn(&crate::hub::Hub, &str) -> Result<crate::hub::Applied, crate::hub::HubError>,
    starts_job: bool,
) -> axum::routing::MethodRouter<AppState> {
    axum::routing::post(
        move |State(state): State<AppState>, caller: Caller, Path(id): Path<String>| async move {
            if starts_job {
                caller.may_start_job(&state.hub)?;
            }
            let (applied, agent) = state
                .off_runtime(move |hub| {
                    let applied = command(hub, &id)?;
                    Ok::<_, crate::hub::HubError>((applied, hub.get(&id)?))
                })
                .await??;
            if starts_job {
                caller.started(&state.hub, agent.id());
            }
            // A repeated pause or stop changes nothing: 200, so a retry is safe to tell apart.
            let code = match applied {
                crate::hub::Applied::Accepted => StatusCode::ACCEPTED,
                crate::hub::Applied::Unchanged => StatusCode::OK,
            };
            Ok::<_, ApiError>((code, agent_json(&state.hub, &agent, false)))
        },
    )
}

/// One page of an agent's history, `select` picking the list.
fn history_page<T: Serialize>(
    state: &AppState,
    id: &str,
    params: &PageParams,
    select: impl Fn(&crate::hub::agent::History) -> &[T],
) -> Result<Json<Value>, ApiError> {
    let agent = state.hub.get(id)?;
    agent.read_history(|history| page(select(history), params))
}

pub(super) async fn episodes(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(params): ApiQuery<PageParams>,
) -> Result<Json<Value>, ApiError> {
    history_page(&state, &id, &params, |h| &h.episodes)
}

pub(super) async fn evaluations(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(params): ApiQuery<PageParams>,
) -> Result<Json<Value>, ApiError> {
    history_page(&state, &id, &params, |h| &h.evaluations)
}

/// Body of `POST …/evaluate`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EvaluateRequest {
    episodes: Whole,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    seed: Option<Whole>,
    #[serde(default)]
    policy: PolicyChoice,
}

pub(super) async fn evaluate(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(body): ApiJson<EvaluateRequest>,
) -> Result<Json<Value>, ApiError> {
    let episodes = count("episodes", body.episodes.0)? as u32;
    let agent = state.hub.get(&id)?;
    let seed = body.seed.map(|s| s.0);
    // Refused before a slot is taken when it cannot run.
    if body.policy == PolicyChoice::Compact {
        agent.compact_policy()?;
    }
    agent.check_environment()?;
    let evaluation = state
        .cancellable(move |cancelled| agent.evaluate(episodes, seed, body.policy, cancelled))
        .await??;
    Ok(Json(
        serde_json::to_value(&evaluation).expect("evaluations serialize"),
    ))
}

/// Body of `POST …/act`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ActRequest {
    observation: Vec<f64>,
    #[serde(default)]
    explain: bool,
    /// At most this many clauses per action in an explanation.
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    explain_top: Option<Whole>,
    #[serde(default)]
    policy: PolicyChoice,
}

/// Largest inference (clauses × outputs, or network weights) answered on the async runtime itself; a
/// larger one goes to the blocking pool so that it never stalls other requests.
const INLINE_INFERENCE: usize = 20_000;

pub(super) async fn act(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(body): ApiJson<ActRequest>,
) -> Result<Json<Value>, ApiError> {
    let agent = state.hub.get(&id)?;
    let top = match body.explain_top {
        None => DEFAULT_TOP,
        Some(Whole(k)) => count("explain_top", k)?,
    };
    let explain = body.explain.then_some(top);
    let policy = agent.resolve(body.policy);
    let inline = policy == PolicyChoice::Compact
        || (explain.is_none() && agent.inference_cost() <= INLINE_INFERENCE);
    let decision = if inline {
        agent.act(&body.observation, explain, policy)?
    } else {
        state
            .blocking(move || agent.act(&body.observation, explain, policy))
            .await??
    };
    Ok(Json(match decision {
        AgentDecision::Compact {
            decision,
            built_at_episode,
        } => {
            let mut value = serde_json::to_value(decision).expect("decisions serialize");
            value["agent"] = json!(id);
            value["policy"] = json!("compact");
            value["built_at_episode"] = json!(built_at_episode);
            value
        }
        AgentDecision::Full {
            decision,
            snapshot_episode,
        } => {
            let mut value = from_snapshot(&decision, &id, snapshot_episode);
            value["policy"] = json!("full");
            value
        }
    }))
}

/// A result computed on a policy snapshot, tagged with the agent and the snapshot's episode.
fn from_snapshot(result: &impl Serialize, id: &str, episode: u64) -> Value {
    let mut value = serde_json::to_value(result).expect("results serialize");
    value["agent"] = json!(id);
    value["snapshot_episode"] = json!(episode);
    value
}

/// Query of `GET …/clauses`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ClauseQuery {
    action: Option<String>,
    limit: Option<u64>,
    sort: Option<ClauseOrder>,
}

pub(super) async fn clauses(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<ClauseQuery>,
) -> Result<Json<Value>, ApiError> {
    let agent = state.hub.get(&id)?;
    let action = query
        .action
        .as_deref()
        .map(|a| agent.parse_action(a))
        .transpose()?;
    let limit = count("limit", query.limit.unwrap_or(20))?;
    let order = query.sort.unwrap_or_default();
    let (report, episode) = state
        .blocking(move || agent.clauses(action, limit, order))
        .await??;
    Ok(Json(from_snapshot(&report, &id, episode)))
}

/// Query of `GET …/rollout`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RolloutQuery {
    seed: Option<u64>,
}

pub(super) async fn rollout(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<RolloutQuery>,
) -> Result<Json<Value>, ApiError> {
    let agent = state.hub.get(&id)?;
    agent.check_environment()?;
    let env = agent.spec().name;
    let (rollout, seed) = state
        .cancellable(move |cancelled| agent.rollout(query.seed, cancelled))
        .await??;
    Ok(Json(
        json!({"agent": id, "env": env, "seed": seed, "frames": rollout.frames, "return": rollout.total,
               "votes_lower_q": rollout.votes_lower_q}),
    ))
}

pub(super) async fn unknown_route() -> ApiError {
    ApiError::not_found("no such route; see openapi.yaml")
}

pub(super) async fn method_not_allowed() -> ApiError {
    ApiError::new(
        ErrorCode::MethodNotAllowed,
        "method not allowed on this route",
    )
}
