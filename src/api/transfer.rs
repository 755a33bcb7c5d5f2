//! `GET …/export` and `POST /v1/agents/import`: the hub's export file over HTTP. The file format and
//! its checks live in [`crate::hub::transfer`]; these handlers only move bytes and map errors.

use axum::body::Bytes;
use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::{ApiError, AppState};
use crate::hub::transfer::{ImportError, export as export_file, parse_import};

pub(super) async fn export(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let agent = state.hub.get(&id)?;
    let body = state
        .blocking(move || export_file(&agent))
        .await?
        .ok_or_else(|| {
            ApiError::new(
                StatusCode::CONFLICT,
                "invalid_state",
                "the agent has no checkpoint yet",
            )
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
        ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "invalid_import",
            e.to_string(),
        )
    }
}

pub(super) async fn import(
    State(state): State<AppState>,
    body: Bytes,
) -> Result<(StatusCode, Response), ApiError> {
    let hub = state.hub.clone();
    let agent = state
        .blocking(move || -> Result<_, ApiError> { Ok(hub.import(parse_import(&body)?)?) })
        .await??;
    Ok((
        StatusCode::CREATED,
        super::agents::agent_json(&state.hub, &agent).into_response(),
    ))
}
