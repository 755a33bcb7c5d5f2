//! `GET /v1/agents/{id}/env`: the WebSocket a remote environment's client attaches to.
//!
//! The handler only translates: it takes the agent's link (refusing a second client), forwards each
//! [`Request`] the engine makes as a JSON frame, checks the client's answer into a [`Reply`] and hands
//! it back; it never runs the engine. Frames (documented in `asyncapi.yaml` and
//! `docs/remote-environments.md`):
//!
//! * server → client: `hello {protocol, …}`, `reset {id, env, seed}`, `step {id, env, action}`,
//!   `batch {calls}` (protocol 2: the calls of one engine batch, each a `reset` or `step` frame),
//!   `status` (the agent's status events) and `error {code, message, id}`;
//! * client → server: `reset_result {id, env, observation}`, `step_result {id, env, observation,
//!   reward, terminated, truncated}` and `batch_result {results}` (any number of them at once).
//!
//! The client picks the protocol with `?protocol=` at the handshake: 1 (the default) sends every call
//! as a frame of its own, 2 sends a batch of several calls as one `batch` frame.
//!
//! Several calls may wait at once, each on its own slot (an evaluation steps its greedy episodes side
//! by side); a reply answers the waiting call of its id. A frame that is not JSON, of an unknown type,
//! malformed, not the answer of a waiting call, or with an observation that does not fit, gets an
//! `error` frame and changes nothing: the calls still wait for valid answers until their timeout (in a
//! `batch_result`, each refused result gets its `error` and the others are taken). A client that times
//! out is disconnected with an `error` frame of code `timeout`.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::extract::{Path, Query, State};
use axum::http::HeaderMap;
use axum::response::Response;
use serde::Deserialize;
use serde_json::{Value, json};
use tokio::sync::broadcast::error::RecvError;

use super::caller::Caller;
use super::stream::handshake;
use super::{ApiError, AppState};
use crate::api::errors::ErrorCode;
use crate::env::RemoteLink;
use crate::env::remote::{Attachment, Batch, Call, Request};

const PING_EVERY: Duration = Duration::from_secs(20);

/// The newest protocol version this server speaks.
pub const PROTOCOL: u8 = 2;

/// The handshake's query: the protocol the client speaks (the token, if any, is the auth layer's).
#[derive(Debug, Deserialize)]
pub(super) struct Handshake {
    #[serde(default)]
    protocol: Option<String>,
}

impl Handshake {
    /// The protocol asked for: 1 when absent.
    fn protocol(&self) -> Result<u8, ApiError> {
        let Some(asked) = &self.protocol else {
            return Ok(1);
        };
        asked
            .parse::<u8>()
            .ok()
            .filter(|v| (1..=PROTOCOL).contains(v))
            .ok_or_else(|| {
                ApiError::bad_request(format!("protocol must be 1..={PROTOCOL}, got {asked:?}"))
            })
    }
}

pub(super) async fn env_socket(
    State(state): State<AppState>,
    caller: Caller,
    Path(id): Path<String>,
    query: Result<Query<Handshake>, axum::extract::rejection::QueryRejection>,
    headers: HeaderMap,
    upgrade: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, ApiError> {
    let agent = state.hub.get(&id)?;
    let protocol = query
        .map_err(|e| ApiError::bad_request(e.body_text()))?
        .protocol()?;
    let upgrade = handshake(&headers, upgrade)?;
    let link = agent.remote_link().cloned().ok_or_else(|| {
        ApiError::new(
            ErrorCode::NotRemote,
            format!(
                "agent {id} steps the embedded {}; only agents whose configuration declares a \
                 remote environment take a client",
                agent.spec().name
            ),
        )
    })?;
    let attachment = link.attach().ok_or_else(|| {
        ApiError::new(
            ErrorCode::EnvironmentConnected,
            format!("agent {id} already has an environment client; one may be connected at a time"),
        )
    })?;
    let hello = json!({
        "type": "hello",
        "protocol": protocol,
        "agent": id,
        "spec": agent.config().remote,
        "timeout_ms": link.timeout().as_millis() as u64,
    });
    let limit = state.options.max_ws_message_bytes;
    Ok(upgrade
        .max_message_size(limit)
        .max_frame_size(limit)
        .on_upgrade(move |socket| async move {
            let bus = state.hub.bus().clone();
            announce_connection(&bus, &id, true);
            let connection = Connection {
                agent: id.clone(),
                link,
                protocol,
                caller,
            };
            serve(socket, state, connection, attachment, hello).await;
            // `serve` has dropped the attachment: the link is free again.
            announce_connection(&bus, &id, false);
        }))
}

/// Publishes that agent `id`'s client attached (`connected`) or left, for dashboards to follow.
fn announce_connection(bus: &crate::hub::EventBus, id: &str, connected: bool) {
    bus.publish(id, "remote", &json!({"connected": connected}));
}

/// The frame the engine's call becomes.
fn request_value(request: &Request) -> Value {
    let env = request.slot.number();
    match request.call {
        Call::Reset { seed } => {
            json!({"type": "reset", "id": request.id, "env": env, "seed": seed})
        }
        Call::Step { action } => {
            json!({"type": "step", "id": request.id, "env": env, "action": action})
        }
    }
}

/// The frames a batch of the engine's calls becomes: one `batch` frame for several calls on protocol
/// 2, else a frame for each.
fn request_frames(batch: &Batch, protocol: u8) -> Vec<Message> {
    let text = |value: Value| Message::Text(value.to_string().into());
    if protocol >= 2 && batch.len() > 1 {
        let calls: Vec<Value> = batch.iter().map(request_value).collect();
        return vec![text(json!({"type": "batch", "calls": calls}))];
    }
    batch.iter().map(|r| text(request_value(r))).collect()
}

/// A client's answer, as it arrives (other fields, such as Gymnasium's `info`, are ignored).
#[derive(Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum ClientFrame {
    /// The observation after a reset.
    ResetResult {
        id: u64,
        #[serde(default)]
        env: Option<u32>,
        observation: Vec<f64>,
    },
    /// The outcome of a step.
    StepResult {
        id: u64,
        #[serde(default)]
        env: Option<u32>,
        observation: Vec<f64>,
        reward: f64,
        terminated: bool,
        truncated: bool,
    },
}

/// Why a client frame was refused: its code and message.
type Refusal = (&'static str, String);

/// The calls sent to the client and not answered yet, by id.
type Waiting = BTreeMap<u64, Request>;

/// The id of the oldest waiting call, which an `error` frame names.
fn oldest(waiting: &Waiting) -> Option<u64> {
    waiting.keys().next().copied()
}

/// Answers the waiting calls that `text` replies to (one result, or a `batch_result` of several):
/// every valid answer is taken, and each refused one gives its refusal.
fn take_answers(link: &RemoteLink, waiting: &mut Waiting, text: &str) -> Vec<Refusal> {
    let mut value: Value = match serde_json::from_str(text) {
        Ok(value) => value,
        Err(e) => return vec![("invalid_json", format!("not JSON: {e}"))],
    };
    if value.get("type").and_then(Value::as_str) != Some("batch_result") {
        return take_answer(link, waiting, value)
            .err()
            .into_iter()
            .collect();
    }
    let Some(Value::Array(results)) = value.get_mut("results").map(Value::take) else {
        return vec![(
            "invalid_frame",
            "a batch_result has results, a list of reset_result and step_result frames".into(),
        )];
    };
    results
        .into_iter()
        .filter_map(|result| take_answer(link, waiting, result).err())
        .collect()
}

/// Answers the waiting call that `value` replies to, if it is its valid answer.
fn take_answer(link: &RemoteLink, waiting: &mut Waiting, value: Value) -> Result<(), Refusal> {
    let kind = value.get("type").and_then(Value::as_str).unwrap_or("");
    if !matches!(kind, "reset_result" | "step_result") {
        return Err((
            "unknown_message",
            format!(
                "unknown message type {kind:?}; a client sends reset_result, step_result or \
                 batch_result"
            ),
        ));
    }
    let frame: ClientFrame =
        serde_json::from_value(value).map_err(|e| ("invalid_frame", e.to_string()))?;
    let (id, env, call) = match &frame {
        ClientFrame::ResetResult { id, env, .. } => (*id, *env, "reset"),
        ClientFrame::StepResult { id, env, .. } => (*id, *env, "step"),
    };
    let Some(request) = waiting.get(&id) else {
        let message = match oldest(waiting) {
            None => "no call is waiting for an answer".to_string(),
            Some(first) => format!(
                "no call of id {id} is waiting; {} are, the oldest id {first}",
                waiting.len()
            ),
        };
        return Err(("unexpected_reply", message));
    };
    let waiting_call = match request.call {
        Call::Reset { .. } => "reset",
        Call::Step { .. } => "step",
    };
    if env.is_some_and(|e| e != request.slot.number()) || call != waiting_call {
        return Err((
            "unexpected_reply",
            format!(
                "call {id} is a {waiting_call} on env {}; got a {call}_result for env {}",
                request.slot.number(),
                env.map_or("(none)".to_string(), |e| e.to_string())
            ),
        ));
    }
    let reply = match frame {
        ClientFrame::ResetResult { observation, .. } => {
            link.check_reply(request.call, &observation, 0.0, false, false)
        }
        ClientFrame::StepResult {
            observation,
            reward,
            terminated,
            truncated,
            ..
        } => link.check_reply(request.call, &observation, reward, terminated, truncated),
    };
    let reply = reply.map_err(|e| ("invalid_observation", e.0))?;
    waiting.remove(&id).expect("checked above").answer(reply);
    Ok(())
}

async fn send_json(socket: &mut WebSocket, value: &Value) -> bool {
    socket
        .send(Message::Text(value.to_string().into()))
        .await
        .is_ok()
}

/// What a connection serves: the agent, its link, and the protocol the client speaks.
struct Connection {
    agent: String,
    link: Arc<RemoteLink>,
    protocol: u8,
    /// Who connected: the socket closes when their key lapses.
    caller: Caller,
}

/// An `error` frame refusing a client frame, naming the oldest waiting call.
fn refusal_frame((code, message): Refusal, waiting: &Waiting) -> Message {
    let id = oldest(waiting);
    Message::Text(
        json!({"type": "error", "code": code, "message": message, "id": id})
            .to_string()
            .into(),
    )
}

async fn serve(
    mut socket: WebSocket,
    state: AppState,
    connection: Connection,
    mut attachment: Attachment,
    hello: Value,
) {
    let Connection {
        agent,
        link,
        protocol,
        caller,
    } = connection;
    let lapsed = caller.lapsed(&state.hub);
    tokio::pin!(lapsed);
    let mut events = state.hub.bus().subscribe();
    if !send_json(&mut socket, &hello).await {
        return;
    }
    let mut ping = tokio::time::interval(PING_EVERY);
    ping.tick().await;
    let mut waiting = Waiting::new();
    let dropped = attachment.dropped();
    loop {
        let messages: Vec<Message> = tokio::select! {
            _ = state.shutdown.cancelled() => {
                let close = CloseFrame { code: 1001, reason: Utf8Bytes::from_static("server shutting down") };
                let _ = socket.send(Message::Close(Some(close))).await;
                return;
            }
            frame = &mut lapsed => {
                let _ = socket.send(Message::Close(Some(frame))).await;
                return;
            }
            _ = ping.tick() => vec![Message::Ping(Default::default())],
            _ = dropped.notified() => {
                // The link dropped this client: it did not answer in time.
                let id = oldest(&waiting);
                let error = json!({"type": "error", "code": "timeout", "id": id, "message": format!(
                    "no answer within {} ms; the agent was paused and this connection is closed",
                    link.timeout().as_millis())});
                let _ = send_json(&mut socket, &error).await;
                let _ = socket.send(Message::Close(None)).await;
                return;
            }
            Some(batch) = attachment.requests.recv() => {
                let frames = request_frames(&batch, protocol);
                waiting.extend(batch.into_iter().map(|r| (r.id, r)));
                frames
            }
            incoming = socket.recv() => match incoming {
                Some(Ok(Message::Text(text))) => take_answers(&link, &mut waiting, text.as_str())
                    .into_iter()
                    .map(|refusal| refusal_frame(refusal, &waiting))
                    .collect(),
                Some(Ok(Message::Binary(_))) => vec![refusal_frame(
                    ("invalid_frame", "frames are JSON text, not binary".into()),
                    &waiting,
                )],
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                Some(Ok(_)) => continue,
            },
            event = events.recv() => match event {
                Ok(event) if event.agent == agent && event.kind == "status" => vec![Message::Text(event.json.as_ref().into())],
                Ok(_) | Err(RecvError::Lagged(_)) => continue,
                Err(RecvError::Closed) => return,
            },
        };
        for message in messages {
            if socket.send(message).await.is_err() {
                return;
            }
        }
    }
}
