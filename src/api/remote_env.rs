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
use crate::env::remote::{Attachment, Autoreset, Batch, Call, Request};
use crate::env::remote_vector::VectorAnswer;

const PING_EVERY: Duration = Duration::from_secs(20);

/// The newest protocol version this server speaks.
pub const PROTOCOL: u8 = 3;

/// The first protocol version with vector calls.
const VECTOR_PROTOCOL: u8 = 3;

/// The handshake's query: the protocol the client speaks and how its vector resets (the token, if
/// any, is the auth layer's).
#[derive(Debug, Deserialize)]
pub(super) struct Handshake {
    #[serde(default)]
    protocol: Option<String>,
    #[serde(default)]
    autoreset: Option<String>,
}

impl Handshake {
    /// How the client's vector starts a sub-environment's next episode: `same_step` when absent.
    fn autoreset(&self) -> Result<Autoreset, ApiError> {
        let Some(asked) = &self.autoreset else {
            return Ok(Autoreset::SameStep);
        };
        Autoreset::parse(asked).ok_or_else(|| {
            ApiError::bad_request(format!(
                "autoreset must be same_step or next_step, got {asked:?}"
            ))
        })
    }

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
    let query = query.map_err(|e| ApiError::bad_request(e.body_text()))?;
    let protocol = query.protocol()?;
    let autoreset = query.autoreset()?;
    let upgrade = handshake(&headers, upgrade)?;
    let envs = agent.config().training.envs;
    if envs > 1 && protocol < VECTOR_PROTOCOL {
        return Err(ApiError::bad_request(format!(
            "agent {id} trains on a vector of {envs} environments (training.envs): connect with \
             ?protocol={VECTOR_PROTOCOL} and serve a vector of {envs}"
        )));
    }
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
    let attachment = link.attach(autoreset).ok_or_else(|| {
        ApiError::new(
            ErrorCode::EnvironmentConnected,
            format!("agent {id} already has an environment client; one may be connected at a time"),
        )
    })?;
    let hello = json!({
        "type": "hello",
        "protocol": protocol,
        "agent": id,
        "envs": envs,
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
                autoreset,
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
    let (id, env, kind) = (request.id, request.slot.number(), request.call.kind());
    match &request.call {
        Call::Reset { seed } => json!({"type": kind, "id": id, "env": env, "seed": seed}),
        Call::Step { action } => json!({"type": kind, "id": id, "env": env, "action": action}),
        Call::VectorReset { seeds, mask } => {
            json!({"type": kind, "id": id, "env": env, "seeds": seeds, "mask": mask})
        }
        Call::VectorStep { actions } => {
            json!({"type": kind, "id": id, "env": env, "actions": actions})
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

/// A client's answer, as it arrives (other fields, such as `id`, `env` or Gymnasium's `info`, are
/// ignored here).
#[derive(Debug, Deserialize)]
#[serde(tag = "type")]
enum ClientAnswer {
    /// The observation after a reset.
    #[serde(rename = "reset_result")]
    Reset { observation: Vec<f64> },
    /// The outcome of a step.
    #[serde(rename = "step_result")]
    Step {
        observation: Vec<f64>,
        reward: f64,
        terminated: bool,
        truncated: bool,
    },
    /// Every sub-environment's observation after a vector reset.
    #[serde(rename = "vector_reset_result")]
    VectorReset(VectorAnswer),
    /// Every sub-environment's outcome of a vector step.
    #[serde(rename = "vector_step_result")]
    VectorStep(VectorAnswer),
}

/// The fields every result frame has: the call it answers and, optionally, the slot.
#[derive(Debug, Deserialize)]
struct ResultHead {
    id: u64,
    #[serde(default)]
    env: Option<u32>,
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
fn take_answers(
    link: &RemoteLink,
    autoreset: Autoreset,
    waiting: &mut Waiting,
    text: &str,
) -> Vec<Refusal> {
    let mut value: Value = match serde_json::from_str(text) {
        Ok(value) => value,
        Err(e) => return vec![("invalid_json", format!("not JSON: {e}"))],
    };
    if value.get("type").and_then(Value::as_str) != Some("batch_result") {
        return take_answer(link, autoreset, waiting, value)
            .err()
            .into_iter()
            .collect();
    }
    let Some(Value::Array(results)) = value.get_mut("results").map(Value::take) else {
        return vec![(
            "invalid_frame",
            "a batch_result has results, a list of result frames".into(),
        )];
    };
    results
        .into_iter()
        .filter_map(|result| take_answer(link, autoreset, waiting, result).err())
        .collect()
}

/// The result frame types a client sends, each the answer to the call of the type it names.
const RESULTS: [&str; 4] = [
    "reset_result",
    "step_result",
    "vector_reset_result",
    "vector_step_result",
];

/// Answers the waiting call that `value` replies to, if it is its valid answer.
fn take_answer(
    link: &RemoteLink,
    autoreset: Autoreset,
    waiting: &mut Waiting,
    value: Value,
) -> Result<(), Refusal> {
    let kind = value.get("type").and_then(Value::as_str).unwrap_or("");
    let Some(answers) = RESULTS
        .contains(&kind)
        .then(|| kind.trim_end_matches("_result"))
    else {
        return Err((
            "unknown_message",
            format!(
                "unknown message type {kind:?}; a client sends {} or batch_result",
                RESULTS.join(", ")
            ),
        ));
    };
    let head = ResultHead::deserialize(&value).map_err(|e| ("invalid_frame", e.to_string()))?;
    let id = head.id;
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
    let waiting_call = request.call.kind();
    if head.env.is_some_and(|e| e != request.slot.number()) || answers != waiting_call {
        return Err((
            "unexpected_reply",
            format!(
                "call {id} is a {waiting_call} on env {}; got a {kind} for env {}",
                request.slot.number(),
                head.env.map_or("(none)".to_string(), |e| e.to_string())
            ),
        ));
    }
    let answer = ClientAnswer::deserialize(value).map_err(|e| ("invalid_frame", e.to_string()))?;
    let call = &request.call;
    let replies = match answer {
        ClientAnswer::Reset { observation } => link
            .check_reply(call, &observation, 0.0, false, false)
            .map(|reply| vec![reply]),
        ClientAnswer::Step {
            observation,
            reward,
            terminated,
            truncated,
        } => link
            .check_reply(call, &observation, reward, terminated, truncated)
            .map(|reply| vec![reply]),
        ClientAnswer::VectorReset(answer) | ClientAnswer::VectorStep(answer) => {
            link.check_vector_reply(call, autoreset, answer)
        }
    };
    let replies = replies.map_err(|e| ("invalid_observation", e.0))?;
    waiting.remove(&id).expect("checked above").answer(replies);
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
    /// How the client's vector resets its sub-environments.
    autoreset: Autoreset,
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
        autoreset,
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
                Some(Ok(Message::Text(text))) => take_answers(&link, autoreset, &mut waiting, text.as_str())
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
