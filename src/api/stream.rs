//! WebSocket event streams: `/v1/stream` (every agent) and `/v1/agents/{id}/stream` (one agent).
//!
//! Each connection forwards bus events as text frames. A subscriber that falls behind the bus's buffer
//! gets `{"type":"lagged","skipped":n}` and carries on from the oldest event still buffered. The server
//! pings every 20 s to keep idle connections alive, and sends a close frame when it shuts down.

use std::time::Duration;

use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::StatusCode;
use axum::response::Response;
use tokio::sync::broadcast::error::RecvError;

use super::{ApiError, AppState};

const PING_EVERY: Duration = Duration::from_secs(20);

/// A request that is not a WebSocket handshake gets the API's error shape.
fn handshake(
    upgrade: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<WebSocketUpgrade, ApiError> {
    upgrade.map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            "websocket_required",
            format!("this route is a WebSocket stream: {}", e.body_text()),
        )
    })
}

pub(super) async fn all_stream(
    State(state): State<AppState>,
    upgrade: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let upgrade = handshake(upgrade)?;
    let limit = state.options.max_ws_message_bytes;
    Ok(upgrade
        .max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| forward(socket, state, None)))
}

pub(super) async fn agent_stream(
    State(state): State<AppState>,
    Path(id): Path<String>,
    upgrade: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    state.hub.get(&id)?;
    let upgrade = handshake(upgrade)?;
    let limit = state.options.max_ws_message_bytes;
    Ok(upgrade
        .max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| forward(socket, state, Some(id))))
}

async fn forward(mut socket: WebSocket, state: AppState, agent: Option<String>) {
    let mut events = state.hub.bus().subscribe();
    let mut ping = tokio::time::interval(PING_EVERY);
    ping.tick().await;
    loop {
        let message = tokio::select! {
            _ = state.shutdown.cancelled() => {
                let _ = socket
                    .send(Message::Close(Some(CloseFrame { code: 1001, reason: Utf8Bytes::from_static("server shutting down") })))
                    .await;
                return;
            }
            _ = ping.tick() => Message::Ping(Default::default()),
            incoming = socket.recv() => match incoming {
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                Some(Ok(_)) => continue,
            },
            event = events.recv() => match event {
                Ok(event) if agent.as_ref().is_none_or(|a| *a == event.agent) => Message::Text(event.json.as_ref().into()),
                Ok(_) => continue,
                Err(RecvError::Lagged(skipped)) => {
                    Message::Text(format!("{{\"type\":\"lagged\",\"skipped\":{skipped}}}").into())
                }
                Err(RecvError::Closed) => return,
            },
        };
        if socket.send(message).await.is_err() {
            return;
        }
    }
}
