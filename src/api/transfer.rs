//! Export and import: one self-contained JSON file per agent (its checkpoint, which holds the
//! configuration, plus its history), and a new agent from such a file. A corrupt, truncated or foreign
//! file is a 422 that names the problem, never a crash and never a half-imported agent.

use axum::body::Bytes;
use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;

use super::{ApiError, AppState};
use crate::rl::trainer::Checkpoint;
use crate::rl::{EpisodeReport, EvaluationReport, Trainer};

/// What identifies an export file.
const FORMAT: &str = "clausal-agent";
/// The file layout version this server writes and reads.
const VERSION: u32 = 1;

#[derive(Serialize)]
struct ExportOut<'a> {
    format: &'static str,
    version: u32,
    source_id: &'a str,
    name: Option<&'a str>,
    preset: Option<&'a str>,
    exported_at: f64,
    checkpoint: &'a RawValue,
    history: HistoryOut<'a>,
}

#[derive(Serialize)]
struct HistoryOut<'a> {
    episodes: &'a [EpisodeReport],
    evaluations: &'a [EvaluationReport],
}

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExportIn {
    #[allow(dead_code)]
    format: String,
    #[allow(dead_code)]
    version: u32,
    #[allow(dead_code)]
    source_id: String,
    name: Option<String>,
    preset: Option<String>,
    #[allow(dead_code)]
    exported_at: f64,
    checkpoint: Checkpoint,
    history: HistoryIn,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HistoryIn {
    episodes: Vec<EpisodeReport>,
    evaluations: Vec<EvaluationReport>,
}

pub(super) async fn export(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let agent = state.hub.get(&id)?;
    let checkpoint = agent
        .last_checkpoint
        .lock()
        .expect("checkpoint lock")
        .clone()
        .ok_or_else(|| {
            ApiError::new(
                StatusCode::CONFLICT,
                "invalid_state",
                "the agent has no checkpoint yet",
            )
        })?;
    let body = state
        .blocking(move || {
            let raw = RawValue::from_string(
                String::from_utf8(checkpoint.to_vec()).expect("checkpoints are JSON"),
            )
            .expect("checkpoints are JSON");
            let history = agent.history.lock().expect("history lock");
            let at = serde_json::from_str::<serde_json::Value>(raw.get())
                .ok()
                .and_then(|v| v["episodes"].as_u64())
                .unwrap_or(0);
            // The file holds the history up to the checkpoint it carries, so the two agree.
            let episodes: Vec<EpisodeReport> = history
                .episodes
                .iter()
                .filter(|e| e.episode <= at)
                .cloned()
                .collect();
            let evaluations: Vec<EvaluationReport> = history
                .evaluations
                .iter()
                .filter(|e| e.after_episode <= at)
                .cloned()
                .collect();
            serde_json::to_vec(&ExportOut {
                format: FORMAT,
                version: VERSION,
                source_id: &agent.id,
                name: agent.name.as_deref(),
                preset: agent.preset.as_deref(),
                exported_at: crate::hub::unix_time(),
                checkpoint: &raw,
                history: HistoryOut {
                    episodes: &episodes,
                    evaluations: &evaluations,
                },
            })
            .expect("exports serialize")
        })
        .await?;
    let mut response = ([(header::CONTENT_TYPE, "application/json")], body).into_response();
    if let Ok(value) =
        HeaderValue::from_str(&format!("attachment; filename=\"clausal-agent-{id}.json\""))
    {
        response
            .headers_mut()
            .insert(header::CONTENT_DISPOSITION, value);
    }
    Ok(response)
}

fn invalid_import(message: impl Into<String>) -> ApiError {
    ApiError::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_import", message)
}

/// Parses and checks an export file completely before anything is created.
fn parse_import(bytes: &[u8]) -> Result<(ExportIn, Trainer), ApiError> {
    let header: Header = serde_json::from_slice(bytes).map_err(|e| {
        invalid_import(format!(
            "not a JSON export file (truncated or corrupt?): {e}"
        ))
    })?;
    if header.format.as_deref() != Some(FORMAT) {
        return Err(invalid_import(format!(
            "not a Clausal agent export: format is {:?}, expected {FORMAT:?}",
            header.format
        )));
    }
    if header.version != Some(VERSION) {
        return Err(invalid_import(format!(
            "unsupported export version {:?}; this server reads {VERSION}",
            header.version
        )));
    }
    let file: ExportIn = serde_json::from_slice(bytes)
        .map_err(|e| invalid_import(format!("export file is corrupt: {e}")))?;
    let at = file.checkpoint.episodes;
    let numbered = file
        .history
        .episodes
        .iter()
        .enumerate()
        .all(|(i, e)| e.episode == i as u64 + 1);
    if !numbered || file.history.episodes.len() as u64 > at {
        return Err(invalid_import(
            "history episodes are not numbered 1, 2, … up to the checkpoint",
        ));
    }
    if let Some(name) = &file.name
        && (name.is_empty() || name.chars().count() > 64)
    {
        return Err(invalid_import("name must be 1 to 64 characters"));
    }
    let checkpoint = file.checkpoint.clone();
    let trainer = Trainer::from_checkpoint(checkpoint)
        .map_err(|e| invalid_import(format!("checkpoint: {e}")))?;
    Ok((file, trainer))
}

pub(super) async fn import(
    State(state): State<AppState>,
    body: Bytes,
) -> Result<(StatusCode, Response), ApiError> {
    let hub = state.hub.clone();
    let agent = state
        .blocking(move || -> Result<_, ApiError> {
            let (file, trainer) = parse_import(&body)?;
            Ok(hub.import(
                file.name,
                file.preset,
                trainer,
                file.history.episodes,
                file.history.evaluations,
            )?)
        })
        .await??;
    Ok((
        StatusCode::CREATED,
        super::agents::agent_json(&agent).into_response(),
    ))
}
