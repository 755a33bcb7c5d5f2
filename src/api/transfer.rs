//! `GET …/export` and `POST /v1/agents/import`: the hub's export file over HTTP. The file format and
//! its checks live in [`crate::hub::transfer`]; these handlers only move bytes and map errors.

use super::caller::Caller;
use axum::body::Body;
use axum::extract::{Path, State};
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};

use super::{ApiError, AppState};
use crate::api::errors::ErrorCode;
use crate::hub::transfer::{ExportError, ImportError, export as export_file, parse_import};

pub(super) async fn export(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let agent = state.hub.get(&id)?;
    let body = state
        .blocking(move || export_file(&agent))
        .await?
        .map_err(|e| match e {
            ExportError::NoCheckpoint => ApiError::new(ErrorCode::InvalidState, e.to_string()),
            ExportError::Corrupt(_) => {
                tracing::error!(agent = %id, error = %e, "export failed");
                ApiError::new(ErrorCode::CorruptCheckpoint, e.to_string())
            }
        })?;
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

impl From<ImportError> for ApiError {
    fn from(e: ImportError) -> Self {
        ApiError::new(ErrorCode::InvalidImport, e.to_string())
    }
}

/// Takes a blocking slot before reading the (possibly large) file, so a burst of imports is refused
/// with 503 instead of holding many files in memory at once.
pub(super) async fn import(
    State(state): State<AppState>,
    caller: Caller,
    body: Body,
) -> Result<Response, ApiError> {
    let slot = state.blocking_slot().await?;
    let limit = state.options.max_import_bytes;
    let body = axum::body::to_bytes(body, limit).await.map_err(|_| {
        ApiError::new(
            ErrorCode::BodyTooLarge,
            format!(
                "an export file may be at most {limit} bytes (the server's --max-import-bytes)"
            ),
        )
    })?;
    let hub = state.hub.clone();
    let importer = caller.clone();
    let agent = super::run_in_slot(slot, move || -> Result<_, ApiError> {
        let imported = parse_import(&body)?;
        importer.may_create(&hub, imported.name.as_ref().map(|n| n.as_str()))?;
        Ok(hub.import(imported)?)
    })
    .await??;
    caller.made(&state.hub, agent.id());
    Ok(super::agents::created(&state.hub, &agent))
}
