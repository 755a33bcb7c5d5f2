//! WebSocket event streams: `/v1/stream` (every agent) and `/v1/agents/{id}/stream` (one agent).
//!
//! Each connection forwards bus events as text frames. A subscriber that falls behind the bus's buffer
//! gets `{"type":"lagged","skipped":n}` and carries on from the oldest event still buffered. The server
//! pings every 20 s to keep idle connections alive, and sends a close frame when it shuts down.

use std::time::Duration;

use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, State};
use axum::http::{HeaderMap, header};
use axum::response::Response;
use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use tokio::sync::broadcast::error::RecvError;

use super::caller::Caller;
use super::{ApiError, AppState};
use crate::api::errors::ErrorCode;

const PING_EVERY: Duration = Duration::from_secs(20);

/// What is wrong with a WebSocket handshake's headers where axum checks less than the API's schema
/// states (RFC 6455 §4.1): `Connection` must list `upgrade` as one of its tokens (axum takes any value
/// containing the word) and `Sec-WebSocket-Key` must be 16 bytes in base64 (axum takes any key).
/// `Upgrade: websocket` and `Sec-WebSocket-Version: 13` are axum's own checks, as the schema says them.
fn handshake_problem(headers: &HeaderMap) -> Option<&'static str> {
    let header = |name| headers.get(name).and_then(|v| v.to_str().ok());
    let is_upgrade = |token: &str| {
        token
            .trim_matches([' ', '\t'])
            .eq_ignore_ascii_case("upgrade")
    };
    if !header(header::CONNECTION).is_some_and(|v| v.split(',').any(is_upgrade)) {
        return Some("Connection must list upgrade");
    }
    let key = header(header::SEC_WEBSOCKET_KEY).map(|k| BASE64.decode(k));
    if !key.is_some_and(|k| k.is_ok_and(|bytes| bytes.len() == 16)) {
        return Some("Sec-WebSocket-Key must be 16 bytes in base64");
    }
    None
}

/// A request that is not a WebSocket handshake gets the API's error shape.
pub(super) fn handshake(
    headers: &HeaderMap,
    upgrade: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<WebSocketUpgrade, ApiError> {
    let refuse = |why: &str| {
        ApiError::new(
            ErrorCode::WebsocketRequired,
            format!("this route is a WebSocket stream: {why}"),
        )
    };
    if let Some(problem) = handshake_problem(headers) {
        return Err(refuse(problem));
    }
    upgrade.map_err(|e| refuse(&e.body_text()))
}

pub(super) async fn all_stream(
    State(state): State<AppState>,
    caller: Caller,
    headers: HeaderMap,
    upgrade: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let upgrade = handshake(&headers, upgrade)?;
    let limit = state.options.max_ws_message_bytes;
    Ok(upgrade
        .max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| forward(socket, state, caller, None)))
}

pub(super) async fn agent_stream(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
    headers: HeaderMap,
    upgrade: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    state.hub.get(&id)?;
    let upgrade = handshake(&headers, upgrade)?;
    let limit = state.options.max_ws_message_bytes;
    Ok(upgrade
        .max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| forward(socket, state, caller, Some(id))))
}

/// Forwards the events of `agent` (every agent the caller reaches, when `None`) until the client or
/// the server leaves, or the caller's key lapses (closed with 4401 or 4403).
async fn forward(mut socket: WebSocket, state: AppState, caller: Caller, agent: Option<String>) {
    let mut events = state.hub.bus().subscribe();
    let lapsed = caller.lapsed(&state.hub);
    tokio::pin!(lapsed);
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
            frame = &mut lapsed => {
                let _ = socket.send(Message::Close(Some(frame))).await;
                return;
            }
            _ = ping.tick() => Message::Ping(Default::default()),
            incoming = socket.recv() => match incoming {
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                Some(Ok(_)) => continue,
            },
            event = events.recv() => match event {
                Ok(event) if agent.as_ref().is_none_or(|a| *a == event.agent)
                    && caller.reaches_id(&state.hub, &event.agent) => Message::Text(event.json.as_ref().into()),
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
