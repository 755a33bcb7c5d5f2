//! One hosted agent: its configuration, lifecycle status, control channel to its worker, the latest
//! policy snapshot, and its training history.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Condvar, Mutex, RwLock};

use serde::{Deserialize, Serialize};

use crate::env::EnvSpec;
use crate::rl::{AgentConfig, Approximator, EpisodeReport, EvaluationReport, Trainer};

/// Seconds since the Unix epoch, for timestamps in records and files.
pub fn unix_time() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Where an agent is in its lifecycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Built, never trained.
    Created,
    /// Waiting for a training slot.
    Queued,
    /// A worker is stepping it.
    Training,
    /// Training is suspended at a step boundary.
    Paused,
    /// The last training request ran to its budget.
    Finished,
    /// The user stopped it.
    Stopped,
    /// Training failed; see the reason.
    Failed,
}

impl Status {
    /// The status as it is written in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Status::Created => "created",
            Status::Queued => "queued",
            Status::Training => "training",
            Status::Paused => "paused",
            Status::Finished => "finished",
            Status::Stopped => "stopped",
            Status::Failed => "failed",
        }
    }

    /// Every status, for metrics.
    pub const ALL: [Status; 7] = [
        Status::Created,
        Status::Queued,
        Status::Training,
        Status::Paused,
        Status::Finished,
        Status::Stopped,
        Status::Failed,
    ];
}

/// A training request: the budget and the evaluation cadence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainRequest {
    /// Train this many more episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<u64>,
    /// Or this many more environment steps (finishing the episode under way).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Greedy evaluation every this many episodes (0: only at the end).
    #[serde(default)]
    pub eval_every: u64,
    /// Episodes per evaluation.
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: u32,
}

fn default_eval_episodes() -> u32 {
    20
}

/// What the worker is told to do at the next step boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Command {
    /// Keep stepping.
    Run = 0,
    /// Suspend until resumed or stopped.
    Pause = 1,
    /// End the training request.
    Stop = 2,
}

/// The control channel from request handlers to an agent's worker: a cheap atomic for the worker to
/// poll every step, and a condition variable to sleep on while paused.
#[derive(Debug, Default)]
pub struct Control {
    command: AtomicU8,
    lock: Mutex<()>,
    changed: Condvar,
}

impl Control {
    /// The current command.
    pub fn get(&self) -> Command {
        match self.command.load(Ordering::Acquire) {
            1 => Command::Pause,
            2 => Command::Stop,
            _ => Command::Run,
        }
    }

    /// Sets the command and wakes a paused worker.
    pub fn set(&self, command: Command) {
        let _guard = self.lock.lock().expect("control lock");
        self.command.store(command as u8, Ordering::Release);
        self.changed.notify_all();
    }

    /// Blocks while the command is `Pause` and `interrupted()` is false, returning the command that
    /// ended the wait.
    pub fn wait_while_paused(&self, interrupted: impl Fn() -> bool) -> Command {
        let mut guard = self.lock.lock().expect("control lock");
        while self.get() == Command::Pause && !interrupted() {
            guard = self
                .changed
                .wait_timeout(guard, std::time::Duration::from_millis(200))
                .expect("control lock")
                .0;
        }
        self.get()
    }
}

/// The policy that serving reads: an immutable copy of the approximator published by the trainer.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The approximator at publication time.
    pub approximator: Approximator,
    /// Training episodes completed then.
    pub episodes: u64,
    /// Environment steps completed then.
    pub steps: u64,
    /// Recent observations, for clause firing counts.
    pub recent: Vec<Vec<f32>>,
}

impl Snapshot {
    /// A snapshot of a trainer's current state.
    pub fn of(trainer: &Trainer) -> Self {
        let replay = trainer.replay();
        let n = replay.len();
        let recent = (n.saturating_sub(256)..n)
            .map(|i| replay.obs(i).to_vec())
            .collect();
        Self {
            approximator: trainer.online().clone(),
            episodes: trainer.episodes(),
            steps: trainer.steps(),
            recent,
        }
    }
}

/// Counters and status, changed by the worker and by control requests.
#[derive(Debug, Clone, Serialize)]
pub struct AgentState {
    /// Lifecycle status.
    pub status: Status,
    /// Why it failed, or why it was paused by the server.
    pub reason: Option<String>,
    /// Training episodes completed.
    pub episodes: u64,
    /// Environment steps completed.
    pub steps: u64,
    /// Environment steps per second of the current or last training request.
    pub steps_per_s: f64,
    /// The latest greedy evaluation.
    pub last_evaluation: Option<EvaluationReport>,
    /// The training request in progress.
    pub job: Option<TrainRequest>,
}

/// Every episode and evaluation so far, in order.
#[derive(Debug, Default)]
pub struct History {
    /// Training episodes.
    pub episodes: Vec<EpisodeReport>,
    /// Greedy evaluations.
    pub evaluations: Vec<EvaluationReport>,
}

/// A hosted agent.
pub struct Agent {
    /// Short id.
    pub id: String,
    /// Optional human name.
    pub name: Option<String>,
    /// The preset it was made from, if any.
    pub preset: Option<String>,
    /// Its configuration.
    pub config: AgentConfig,
    /// Its environment.
    pub spec: &'static EnvSpec,
    /// Creation time, seconds since the Unix epoch.
    pub created_at: f64,
    /// Status and counters.
    pub state: Mutex<AgentState>,
    /// Commands to the worker.
    pub control: Control,
    /// The latest policy.
    pub snapshot: RwLock<Arc<Snapshot>>,
    /// The trainer, when no worker holds it.
    pub trainer: Mutex<Option<Trainer>>,
    /// Episodes and evaluations.
    pub history: Mutex<History>,
    /// The latest serialized checkpoint (for export).
    pub last_checkpoint: Mutex<Option<Arc<Vec<u8>>>>,
}

impl Agent {
    /// An agent with a known past: its trainer, status, pending training request and history.
    #[allow(clippy::too_many_arguments)]
    pub fn restored(
        id: String,
        name: Option<String>,
        preset: Option<String>,
        created_at: f64,
        trainer: Trainer,
        status: Status,
        reason: Option<String>,
        job: Option<TrainRequest>,
        episodes: Vec<EpisodeReport>,
        evaluations: Vec<EvaluationReport>,
    ) -> Self {
        let config = trainer.config().clone();
        let spec = trainer.spec();
        let snapshot = Arc::new(Snapshot::of(&trainer));
        Self {
            id,
            name,
            preset,
            config,
            spec,
            created_at,
            state: Mutex::new(AgentState {
                status,
                reason,
                episodes: trainer.episodes(),
                steps: trainer.steps(),
                steps_per_s: 0.0,
                last_evaluation: evaluations.last().cloned(),
                job,
            }),
            control: Control::default(),
            snapshot: RwLock::new(snapshot),
            trainer: Mutex::new(Some(trainer)),
            history: Mutex::new(History {
                episodes,
                evaluations,
            }),
            last_checkpoint: Mutex::new(None),
        }
    }

    /// The current status and counters.
    pub fn state(&self) -> AgentState {
        self.state.lock().expect("agent state lock").clone()
    }

    /// The latest published policy.
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.snapshot.read().expect("snapshot lock").clone()
    }

    /// Publishes a new policy.
    pub fn publish_snapshot(&self, snapshot: Snapshot) {
        *self.snapshot.write().expect("snapshot lock") = Arc::new(snapshot);
    }
}
