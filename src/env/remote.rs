//! The user's own environment, stepped by a client over the agent's WebSocket.
//!
//! A [`RemoteDecl`] is what an agent's configuration says of the environment (features, actions,
//! limits). A [`RemoteLink`] is the agent's end of the connection: at most one client is attached at a
//! time, and every `reset`/`step` of a [`RemoteEnv`] becomes a [`Request`] on the link's channel, which
//! the API's WebSocket handler forwards to the client, and blocks the calling (worker) thread until the
//! checked reply comes back or the timeout passes. Calls sent inside [`RemoteLink::together`] reach
//! the handler as one batch, which a client that speaks protocol 2 gets as one frame. The server,
//! never the client, decides resets and their seeds, so a remote Gymnasium environment reproduces the
//! embedded one step for step.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::sync::{Arc, Mutex, OnceLock, PoisonError};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tokio::sync::Notify;
use tokio::sync::mpsc::{UnboundedReceiver, UnboundedSender, unbounded_channel};

use super::{
    EnvError, EnvKind, EnvSnapshot, EnvSpec, Environment, FeatureSpec, Slot, StepOutcome, WinRule,
    seeding,
};

/// Most observation features a remote environment may declare.
pub const MAX_FEATURES: usize = 1024;
/// Most actions a remote environment may declare.
pub const MAX_ACTIONS: usize = 256;
/// Longest a name (of the environment, a feature or an action) may be.
pub const MAX_NAME: usize = 64;
/// The reply timeout when the declaration sets none.
pub const DEFAULT_TIMEOUT_MS: u64 = 30_000;
/// The longest reply timeout a declaration may set.
pub const MAX_TIMEOUT_MS: u64 = 600_000;
/// First seed of the resets a remote environment seeds itself (see [`RemoteEnv`]).
const FALLBACK_SEED: u64 = 3_000_000_000;

/// One observation feature of a remote environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RemoteFeature {
    /// The name rules print, e.g. `joint_velocity`.
    pub name: String,
    /// Physical unit, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    /// Lower bound of the observation space, absent when unbounded.
    #[serde(default)]
    pub low: Option<f64>,
    /// Upper bound of the observation space, absent when unbounded.
    #[serde(default)]
    pub high: Option<f64>,
}

/// What an agent's configuration declares of a remote environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RemoteDecl {
    /// Observation features, in observation order.
    pub observations: Vec<RemoteFeature>,
    /// Action names, indexed by action (a `Discrete(n)` space).
    pub actions: Vec<String>,
    /// Steps after which the server truncates an episode, if the environment has a limit.
    #[serde(default)]
    pub max_episode_steps: Option<u32>,
    /// Mean return that counts as solving the task, if known.
    #[serde(default)]
    pub solved_threshold: Option<f64>,
    /// What counts as a win; by default an episode returning at least the solved threshold.
    #[serde(default)]
    pub win: Option<WinRule>,
    /// Reward of every step, if constant (lets presets derive a Q range, as for embedded ones).
    #[serde(default)]
    pub reward_per_step: Option<f64>,
    /// How long the server waits for each reply before it pauses the agent, in milliseconds.
    #[serde(default = "default_timeout")]
    pub timeout_ms: u64,
}

fn default_timeout() -> u64 {
    DEFAULT_TIMEOUT_MS
}

/// A field of a declaration that is wrong, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct DeclError {
    /// The field's path below `remote`, e.g. `observations[2].low`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

fn decl_error(field: impl Into<String>, message: impl Into<String>) -> DeclError {
    DeclError {
        field: field.into(),
        message: message.into(),
    }
}

/// Checks a name: non-empty, at most [`MAX_NAME`] characters, letters, digits and `_-.` only.
fn check_name(field: &str, name: &str) -> Result<(), DeclError> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || "_-.".contains(c);
    if name.is_empty() || name.len() > MAX_NAME || !name.chars().all(allowed) {
        return Err(decl_error(
            field,
            format!("must be 1..={MAX_NAME} letters, digits or _-. characters, got {name:?}"),
        ));
    }
    Ok(())
}

impl RemoteDecl {
    /// Checks every field, naming the first that is wrong; `name` is the environment's name.
    pub fn validate(&self, name: &str) -> Result<(), DeclError> {
        // Gymnasium ids may have a namespace (`ALE/Pong-v5`).
        for part in name.split('/') {
            check_name("env", part).map_err(|_| {
                decl_error(
                    "env",
                    format!(
                        "must be a name of 1..={MAX_NAME} letters, digits or _-. characters, \
                         optionally namespaced with /, got {name:?}"
                    ),
                )
            })?;
        }
        let n = self.observations.len();
        if !(1..=MAX_FEATURES).contains(&n) {
            return Err(decl_error(
                "observations",
                format!("must list 1..={MAX_FEATURES} features, got {n}"),
            ));
        }
        let mut seen = std::collections::HashSet::new();
        for (i, f) in self.observations.iter().enumerate() {
            let field = |part: &str| format!("observations[{i}]{part}");
            check_name(&field(".name"), &f.name)?;
            if !seen.insert(f.name.as_str()) {
                return Err(decl_error(
                    field(".name"),
                    format!("{:?} is named twice", f.name),
                ));
            }
            if f.unit.as_ref().is_some_and(|u| u.len() > MAX_NAME) {
                return Err(decl_error(
                    field(".unit"),
                    format!("must be at most {MAX_NAME} bytes"),
                ));
            }
            for (part, bound) in [(".low", f.low), (".high", f.high)] {
                if bound.is_some_and(|b| !b.is_finite()) {
                    return Err(decl_error(
                        field(part),
                        "must be finite (omit it when unbounded)",
                    ));
                }
            }
            if let (Some(low), Some(high)) = (f.low, f.high)
                && low >= high
            {
                return Err(decl_error(
                    field(".high"),
                    format!("must exceed low ({low}), got {high}"),
                ));
            }
        }
        let k = self.actions.len();
        if !(2..=MAX_ACTIONS).contains(&k) {
            return Err(decl_error(
                "actions",
                format!("must list 2..={MAX_ACTIONS} action names, got {k}"),
            ));
        }
        let mut seen = std::collections::HashSet::new();
        for (i, a) in self.actions.iter().enumerate() {
            check_name(&format!("actions[{i}]"), a)?;
            if !seen.insert(a.as_str()) {
                return Err(decl_error(
                    format!("actions[{i}]"),
                    format!("{a:?} is named twice"),
                ));
            }
        }
        if self.max_episode_steps == Some(0) {
            return Err(decl_error("max_episode_steps", "must be at least 1"));
        }
        for (field, value) in [
            ("solved_threshold", self.solved_threshold),
            ("reward_per_step", self.reward_per_step),
        ] {
            if value.is_some_and(|v| !v.is_finite()) {
                return Err(decl_error(field, "must be a finite number"));
            }
        }
        if let (Some(threshold), Some(steps), Some(reward)) = (
            self.solved_threshold,
            self.max_episode_steps,
            self.reward_per_step,
        ) {
            let best = super::best_return(reward, steps);
            if threshold > best {
                return Err(decl_error(
                    "solved_threshold",
                    format!(
                        "{threshold} can never be reached: {steps} steps rewarded {reward} each \
                         return at most {best}"
                    ),
                ));
            }
        }
        if self.win == Some(WinRule::ReachThreshold) && self.solved_threshold.is_none() {
            return Err(decl_error(
                "win",
                "reach_threshold needs a solved_threshold",
            ));
        }
        if !(1..=MAX_TIMEOUT_MS).contains(&self.timeout_ms) {
            return Err(decl_error(
                "timeout_ms",
                format!("must be in 1..={MAX_TIMEOUT_MS}, got {}", self.timeout_ms),
            ));
        }
        Ok(())
    }

    /// The description of the declared environment named `name` (validated). Descriptions are
    /// interned: the process keeps one copy of each distinct declaration, a few hundred bytes, so the
    /// engine can treat remote environments as it treats embedded ones.
    pub fn spec(&self, name: &str) -> &'static EnvSpec {
        static INTERNED: OnceLock<Mutex<HashMap<String, &'static EnvSpec>>> = OnceLock::new();
        let key = format!(
            "{name}\u{0}{}",
            serde_json::to_string(self).expect("declarations serialize")
        );
        let mut interned = INTERNED
            .get_or_init(Default::default)
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        interned
            .entry(key)
            .or_insert_with(|| Box::leak(Box::new(self.build_spec(name))))
    }

    fn build_spec(&self, name: &str) -> EnvSpec {
        let leak = |s: &str| -> &'static str { Box::leak(s.to_owned().into_boxed_str()) };
        let observations: Vec<FeatureSpec> = self
            .observations
            .iter()
            .map(|f| FeatureSpec {
                name: leak(&f.name),
                unit: leak(f.unit.as_deref().unwrap_or("")),
                low: f.low,
                high: f.high,
            })
            .collect();
        let actions: Vec<&'static str> = self.actions.iter().map(|a| leak(a)).collect();
        EnvSpec {
            name: leak(name),
            family: "remote",
            kind: EnvKind::Remote,
            state_names: Box::leak(
                observations
                    .iter()
                    .map(|f| f.name)
                    .collect::<Vec<_>>()
                    .into_boxed_slice(),
            ),
            observations: Box::leak(observations.into_boxed_slice()),
            actions: Box::leak(actions.into_boxed_slice()),
            max_episode_steps: self.max_episode_steps.unwrap_or(u32::MAX),
            solved_threshold: self.solved_threshold.unwrap_or(f64::INFINITY),
            win: self.win.unwrap_or(WinRule::ReachThreshold),
            reward_per_step: self.reward_per_step.unwrap_or(f64::NAN),
        }
    }
}

/// Why a remote environment could not take a step.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RemoteFault {
    /// No client is attached.
    #[error("no environment client is connected")]
    NotConnected,
    /// The client left (or was replaced) before it answered.
    #[error("the environment client disconnected")]
    Disconnected,
    /// The client did not answer in time and was disconnected.
    #[error("the environment client did not answer within {ms} ms and was disconnected")]
    Timeout {
        /// The timeout.
        ms: u64,
    },
}

/// What the server asks of the client.
#[derive(Debug, Clone, PartialEq)]
pub enum Call {
    /// Start an episode, seeded or continuing the environment's own random stream.
    Reset {
        /// The seed, or `None` to continue the stream.
        seed: Option<u64>,
    },
    /// Apply an action.
    Step {
        /// The action index.
        action: usize,
    },
    /// Start an episode on the sub-environments of a vector that `mask` marks, sub-environment `i`
    /// with `seeds[i]` (`None` continues its stream); the others are left as they are.
    VectorReset {
        /// A seed per sub-environment.
        seeds: Vec<Option<u64>>,
        /// Which sub-environments reset.
        mask: Vec<bool>,
    },
    /// Apply one action to every sub-environment of a vector.
    VectorStep {
        /// The action of each sub-environment.
        actions: Vec<usize>,
    },
}

impl Call {
    /// What the call is, as its frame's `type` says.
    pub fn kind(&self) -> &'static str {
        match self {
            Call::Reset { .. } => "reset",
            Call::Step { .. } => "step",
            Call::VectorReset { .. } => "vector_reset",
            Call::VectorStep { .. } => "vector_step",
        }
    }

    /// How many sub-environments answer it (1 for a call on a single environment).
    pub fn width(&self) -> usize {
        match self {
            Call::Reset { .. } | Call::Step { .. } => 1,
            Call::VectorReset { mask, .. } => mask.len(),
            Call::VectorStep { actions } => actions.len(),
        }
    }

    fn steps(&self) -> bool {
        matches!(self, Call::Step { .. } | Call::VectorStep { .. })
    }
}

/// How a client's vector starts the next episode of a sub-environment whose episode ended (the
/// modes of Gymnasium's `AutoresetMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Autoreset {
    /// In the step that ended it (`SAME_STEP`): that step's `observations` hold the next episode's
    /// first observation and `final_observations` the ended episode's last.
    #[default]
    SameStep,
    /// At the next vector step (`NEXT_STEP`), which ignores the sub-environment's action and
    /// answers with the next episode's first observation, reward 0.
    NextStep,
}

impl Autoreset {
    /// The mode a handshake names (`same_step` or `next_step`).
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "same_step" => Some(Autoreset::SameStep),
            "next_step" => Some(Autoreset::NextStep),
            _ => None,
        }
    }
}

/// A checked answer of the client for one (sub-)environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// The observation after the call (after a step that ended the episode, its last one).
    pub observation: Vec<f32>,
    /// Reward of a step (0 after a reset).
    pub reward: f64,
    /// The step ended the episode in a terminal state.
    pub terminated: bool,
    /// The step was cut by the environment's own time limit.
    pub truncated: bool,
    /// The first observation of the next episode, when a vector's sub-environment reset itself in
    /// the step that ended its episode (`same_step` autoreset).
    pub next: Option<Vec<f32>>,
}

/// One call waiting for its answer.
#[derive(Debug)]
pub struct Request {
    /// Increasing per link; the client echoes it.
    pub id: u64,
    /// The client-side environment the call is for.
    pub slot: Slot,
    /// The call.
    pub call: Call,
    reply: SyncSender<Vec<Reply>>,
}

impl Request {
    /// Hands the checked replies (one per sub-environment the call is for) to the waiting
    /// environment (which may have given up already).
    pub fn answer(self, replies: Vec<Reply>) {
        let _ = self.reply.try_send(replies);
    }
}

/// A reply that does not fit the environment.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ReplyError(pub String);

/// Calls the handler forwards together (one frame where the client speaks protocol 2), in order.
pub type Batch = Vec<Request>;

/// The attached client, from the link's side.
#[derive(Debug)]
struct Attached {
    connection: u64,
    autoreset: Autoreset,
    requests: UnboundedSender<Batch>,
    dropped: Arc<Notify>,
}

/// The link's mutable part.
#[derive(Debug, Default)]
struct LinkState {
    attached: Option<Attached>,
    connections: u64,
    /// Calls held back by [`RemoteLink::together`], with the connection they are for.
    held: Option<(u64, Batch)>,
}

/// An agent's end of its remote environment.
#[derive(Debug)]
pub struct RemoteLink {
    spec: &'static EnvSpec,
    timeout: Duration,
    state: Mutex<LinkState>,
    requests: AtomicU64,
}

/// A client's attachment: the requests to forward. Dropping it detaches the client.
#[derive(Debug)]
pub struct Attachment {
    link: Arc<RemoteLink>,
    connection: u64,
    dropped: Arc<Notify>,
    /// Calls to forward to the client, in order, a batch at a time.
    pub requests: UnboundedReceiver<Batch>,
}

impl Attachment {
    /// Notified once the link has dropped this client (it did not answer in time).
    pub fn dropped(&self) -> Arc<Notify> {
        self.dropped.clone()
    }
}

impl Drop for Attachment {
    fn drop(&mut self) {
        self.link.detach(self.connection);
    }
}

impl RemoteLink {
    /// A link for a declared environment, with its reply timeout.
    pub fn new(spec: &'static EnvSpec, timeout: Duration) -> Arc<Self> {
        Arc::new(Self {
            spec,
            timeout,
            state: Mutex::default(),
            requests: AtomicU64::new(0),
        })
    }

    /// The environment's description.
    pub fn spec(&self) -> &'static EnvSpec {
        self.spec
    }

    /// How long each reply may take.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, LinkState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Whether a client is attached.
    pub fn connected(&self) -> bool {
        self.lock().attached.is_some()
    }

    /// The number of the attached client's connection, if one is attached.
    pub(super) fn attached_connection(&self) -> Option<u64> {
        self.lock().attached.as_ref().map(|a| a.connection)
    }

    /// How the attached client's vector resets its sub-environments, if one is attached.
    pub(super) fn autoreset(&self) -> Option<(u64, Autoreset)> {
        self.lock()
            .attached
            .as_ref()
            .map(|a| (a.connection, a.autoreset))
    }

    /// Attaches a client whose vector (if it serves one) resets as `autoreset` says, or `None` when
    /// a client is attached already.
    pub fn attach(self: &Arc<Self>, autoreset: Autoreset) -> Option<Attachment> {
        let mut state = self.lock();
        if state.attached.is_some() {
            return None;
        }
        state.connections += 1;
        let connection = state.connections;
        let (requests, receiver) = unbounded_channel();
        let dropped = Arc::new(Notify::new());
        state.attached = Some(Attached {
            connection,
            autoreset,
            requests,
            dropped: dropped.clone(),
        });
        Some(Attachment {
            link: self.clone(),
            connection,
            dropped,
            requests: receiver,
        })
    }

    /// Drops the client of `connection` if it is still the attached one.
    fn detach(&self, connection: u64) {
        let mut state = self.lock();
        if state
            .attached
            .as_ref()
            .is_some_and(|a| a.connection == connection)
            && let Some(attached) = state.attached.take()
        {
            attached.dropped.notify_one();
        }
    }

    /// Sends `call` to the attached client and waits for its reply; returns it with the connection
    /// that answered.
    fn call(&self, slot: Slot, call: Call) -> Result<(Reply, u64), RemoteFault> {
        self.send(slot, call)?.wait_one(self)
    }

    /// Sends `call` to the attached client (or holds it for the batch [`RemoteLink::together`] is
    /// making); its reply is awaited with [`PendingCall::wait`].
    pub(super) fn send(&self, slot: Slot, call: Call) -> Result<PendingCall, RemoteFault> {
        let (reply, answer) = sync_channel(1);
        let mut state = self.lock();
        let LinkState { attached, held, .. } = &mut *state;
        let attached = attached.as_ref().ok_or(RemoteFault::NotConnected)?;
        let connection = attached.connection;
        let request = Request {
            id: self.requests.fetch_add(1, Ordering::Relaxed) + 1,
            slot,
            call,
            reply,
        };
        match held {
            Some((held_for, held)) if *held_for == connection => held.push(request),
            _ => attached
                .requests
                .send(vec![request])
                .map_err(|_| RemoteFault::Disconnected)?,
        }
        Ok(PendingCall { connection, answer })
    }

    /// Runs `f`, holding back the calls it sends to deliver them to the client as one batch when it
    /// returns (a lane's step waits for its reply only after `f`, so `f` must not wait for one).
    /// Calls of other threads meanwhile join the batch; nesting is harmless (the outer call sends).
    pub fn together<R>(&self, f: impl FnOnce() -> R) -> R {
        /// Sends the held calls when dropped, so a panic in `f` cannot strand them.
        struct Release<'a>(&'a RemoteLink);
        impl Drop for Release<'_> {
            fn drop(&mut self) {
                let mut state = self.0.lock();
                let Some((connection, held)) = state.held.take() else {
                    return;
                };
                // A batch for a client that left is dropped: its calls then fail as disconnected.
                if let Some(attached) = &state.attached
                    && attached.connection == connection
                    && !held.is_empty()
                {
                    let _ = attached.requests.send(held);
                }
            }
        }
        let _release = {
            let mut state = self.lock();
            match (&state.held, &state.attached) {
                (None, Some(attached)) => {
                    state.held = Some((attached.connection, Vec::new()));
                    Some(Release(self))
                }
                _ => None,
            }
        };
        f()
    }

    /// Checks a client's answer to `call`: an observation of the declared length with every value a
    /// finite float32, and a finite reward. Values are converted to float32 as Gymnasium's are.
    pub fn check_reply(
        &self,
        call: &Call,
        observation: &[f64],
        reward: f64,
        terminated: bool,
        truncated: bool,
    ) -> Result<Reply, ReplyError> {
        let obs = self.check_observation(observation)?;
        let step = call.steps();
        if step && !reward.is_finite() {
            return Err(ReplyError(format!("reward must be finite, got {reward}")));
        }
        Ok(Reply {
            observation: obs,
            reward: if step { reward } else { 0.0 },
            terminated: step && terminated,
            truncated: step && truncated,
            next: None,
        })
    }

    /// Checks an observation: the declared length, every value a finite float32; converts it to
    /// float32 as Gymnasium does.
    pub(super) fn check_observation(&self, observation: &[f64]) -> Result<Vec<f32>, ReplyError> {
        let spec = self.spec;
        if observation.len() != spec.obs_dim() {
            return Err(ReplyError(format!(
                "observation must have {} values, got {}",
                spec.obs_dim(),
                observation.len()
            )));
        }
        if let Some(i) = observation.iter().position(|v| !super::fits_f32(*v)) {
            return Err(ReplyError(format!(
                "observation value {i} ({}) is not a finite float32: {}",
                spec.observations[i].name, observation[i]
            )));
        }
        Ok(observation.iter().map(|&v| v as f32).collect())
    }
}

/// A call sent to the client whose reply has not been taken yet.
#[derive(Debug)]
pub(super) struct PendingCall {
    connection: u64,
    answer: Receiver<Vec<Reply>>,
}

impl PendingCall {
    /// Waits for the replies on `link`, the link it was sent on (at most its timeout, after which
    /// the client is dropped); returns them with the connection that answered.
    pub(super) fn wait(self, link: &RemoteLink) -> Result<(Vec<Reply>, u64), RemoteFault> {
        match self.answer.recv_timeout(link.timeout) {
            Ok(reply) => Ok((reply, self.connection)),
            Err(RecvTimeoutError::Disconnected) => Err(RemoteFault::Disconnected),
            Err(RecvTimeoutError::Timeout) => {
                link.detach(self.connection);
                Err(RemoteFault::Timeout {
                    ms: link.timeout.as_millis() as u64,
                })
            }
        }
    }

    /// Waits for the reply to a call on one environment, as [`PendingCall::wait`] does.
    fn wait_one(self, link: &RemoteLink) -> Result<(Reply, u64), RemoteFault> {
        let (mut replies, connection) = self.wait(link)?;
        let reply = replies.pop().ok_or(RemoteFault::Disconnected)?;
        Ok((reply, connection))
    }
}

/// One client-side environment (a slot) seen as an [`Environment`]. A reset without a seed on a
/// connection other than the one of its previous reset (the client reconnected, so its environment's
/// random stream is not the one it was) is seeded from a counter of its own, so it stays reproducible.
pub struct RemoteEnv {
    link: Arc<RemoteLink>,
    slot: Slot,
    episode: RemoteEpisode,
    resets: u64,
    /// A step sent by `begin_step`, with its action, for `step` to complete.
    started: Option<(usize, Result<PendingCall, RemoteFault>)>,
}

impl RemoteEnv {
    /// The environment of `slot` behind `link`.
    pub fn new(link: Arc<RemoteLink>, slot: Slot) -> Self {
        let episode = RemoteEpisode::new(link.spec.obs_dim());
        Self {
            link,
            slot,
            episode,
            resets: 0,
            started: None,
        }
    }
}

/// The episode under way on an environment of the client's, as the server sees it: its last
/// observation (and as float64 the state), its steps so far, whether it runs, and which connection's
/// client reset it.
#[derive(Debug)]
pub(super) struct RemoteEpisode {
    pub(super) obs: Vec<f32>,
    pub(super) state: Vec<f64>,
    pub(super) elapsed: u32,
    pub(super) running: bool,
    /// The connection whose client reset the episode.
    pub(super) connection: Option<u64>,
}

impl RemoteEpisode {
    /// No episode, observations of `dim` values.
    pub(super) fn new(dim: usize) -> Self {
        Self {
            obs: vec![0.0; dim],
            state: vec![0.0; dim],
            elapsed: 0,
            running: false,
            connection: None,
        }
    }

    fn take(&mut self, observation: &[f32]) {
        self.obs.copy_from_slice(observation);
        for (s, &o) in self.state.iter_mut().zip(observation) {
            *s = f64::from(o);
        }
    }

    /// Starts an episode at `observation`, reset by the client on `connection`.
    pub(super) fn start(&mut self, observation: &[f32], connection: Option<u64>) {
        self.take(observation);
        self.elapsed = 0;
        self.running = true;
        self.connection = connection;
    }

    /// The reply to a step of this episode: a reply from another connection than the episode's
    /// reset is from a client that never saw it, and like a fault ends the episode.
    pub(super) fn accept(
        &mut self,
        answer: Result<(Reply, u64), EnvError>,
    ) -> Result<Reply, EnvError> {
        match answer {
            Ok((reply, connection)) if Some(connection) == self.connection => Ok(reply),
            Ok(_) => {
                self.running = false;
                Err(RemoteFault::Disconnected.into())
            }
            Err(e) => {
                self.running = false;
                Err(e)
            }
        }
    }

    /// Takes a step's reply; its outcome, truncated at the declared step limit.
    pub(super) fn advance(&mut self, reply: &Reply, spec: &EnvSpec) -> StepOutcome {
        self.take(&reply.observation);
        self.elapsed = self.elapsed.saturating_add(1);
        let truncated = reply.truncated || self.elapsed >= spec.max_episode_steps;
        self.running = !(reply.terminated || truncated);
        StepOutcome {
            reward: reply.reward,
            terminated: reply.terminated,
            truncated,
        }
    }

    /// Whether the episode's client is the one `link` has attached.
    pub(super) fn on_attached(&self, link: &RemoteLink) -> bool {
        self.connection.is_some() && self.connection == link.attached_connection()
    }

    /// Why an environment of the client's cannot start from a given state.
    pub(super) fn reset_to_refused(spec: &'static EnvSpec) -> EnvError {
        EnvError::InvalidState {
            env: spec.name,
            reason: "a remote environment cannot be reset to a given state".into(),
        }
    }

    /// A snapshot of an environment of `spec`'s: nothing of the client's can be kept.
    pub(super) fn snapshot(spec: &EnvSpec) -> EnvSnapshot {
        EnvSnapshot {
            env: spec.name.to_string(),
            state: Vec::new(),
            elapsed: 0,
            running: false,
            rng: seeding::NumpyRng::from_seed(0),
        }
    }

    /// Restores a snapshot of an environment of `spec`: the client's environment cannot be
    /// restored, so the episode under way is over.
    pub(super) fn restore(
        &mut self,
        spec: &'static EnvSpec,
        snapshot: &EnvSnapshot,
    ) -> Result<(), EnvError> {
        if snapshot.env != spec.name {
            return Err(EnvError::InvalidState {
                env: spec.name,
                reason: format!("snapshot is of {}", snapshot.env),
            });
        }
        self.running = false;
        self.connection = None;
        Ok(())
    }
}

impl Environment for RemoteEnv {
    fn spec(&self) -> &'static EnvSpec {
        self.link.spec
    }

    fn reset(&mut self, seed: Option<u64>) {
        // The trait's reset cannot fail; a fault leaves the episode not running and the next step
        // reports it.
        let _ = self.try_reset(seed);
    }

    fn try_reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        self.episode.running = false;
        let seed = match seed {
            None if !self.episode.on_attached(&self.link) => {
                Some(FALLBACK_SEED.wrapping_add(self.resets))
            }
            seed => seed,
        };
        self.resets += 1;
        let (reply, connection) = self.link.call(self.slot, Call::Reset { seed })?;
        self.episode.start(&reply.observation, Some(connection));
        Ok(())
    }

    fn reset_to(&mut self, _state: &[f64]) -> Result<(), EnvError> {
        Err(RemoteEpisode::reset_to_refused(self.link.spec))
    }

    fn begin_step(&mut self, action: usize) {
        if super::check_step(self.link.spec, self.episode.running, action).is_ok() {
            let sent = self.link.send(self.slot, Call::Step { action });
            self.started = Some((action, sent));
        }
    }

    fn step(&mut self, action: usize) -> Result<StepOutcome, EnvError> {
        let spec = self.link.spec;
        let started = self.started.take();
        super::check_step(spec, self.episode.running, action)?;
        let result = match started {
            Some((begun, sent)) if begun == action => sent.and_then(|p| p.wait_one(&self.link)),
            _ => self.link.call(self.slot, Call::Step { action }),
        };
        let reply = self.episode.accept(result.map_err(EnvError::from))?;
        Ok(self.episode.advance(&reply, spec))
    }

    fn state(&self) -> &[f64] {
        &self.episode.state
    }

    fn observation(&self) -> &[f32] {
        &self.episode.obs
    }

    fn elapsed_steps(&self) -> u32 {
        self.episode.elapsed
    }

    fn snapshot(&self) -> EnvSnapshot {
        RemoteEpisode::snapshot(self.link.spec)
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        self.episode.restore(self.link.spec, snapshot)
    }

    /// Running only while the client that reset the episode is still the attached one: a client
    /// that connects later never saw the episode, so it cannot be continued.
    fn is_running(&self) -> bool {
        self.episode.running && self.episode.on_attached(&self.link)
    }
}
