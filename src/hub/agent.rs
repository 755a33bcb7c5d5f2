//! One hosted agent: its identity and configuration, its lifecycle state, the control word its worker
//! reads, the latest policy snapshot, its parked trainer and its history. Every lock is private; the
//! methods say what they do.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError, RwLock};

use serde::{Deserialize, Serialize};

use super::job::{Job, TrainRequest};
use super::lifecycle::{Command, Effect, Refusal, Status, Trigger, transition};
use super::reason::Reason;
use super::sweep::record::SweepTag;
use crate::env::{EnvSource, EnvSpec, RemoteLink};
use crate::rl::compact::CompactPolicy;
use crate::rl::{
    Approximator, EpisodeReport, EvaluationReport, LearningStats, Trainer, ValidConfig,
};
use crate::timestamp::Timestamp;

/// Observations a snapshot keeps for clause firing counts.
const RECENT_OBSERVATIONS: usize = 256;

/// An agent's human name: 1 to 64 characters.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct AgentName(String);

impl AgentName {
    /// Longest name, in characters.
    pub const MAX_CHARS: usize = 64;

    /// A name, if it has 1 to 64 characters.
    pub fn parse(name: String) -> Result<Self, String> {
        if name.is_empty() || name.chars().count() > Self::MAX_CHARS {
            return Err(format!("name must be 1 to {} characters", Self::MAX_CHARS));
        }
        Ok(Self(name))
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl TryFrom<String> for AgentName {
    type Error = String;

    fn try_from(name: String) -> Result<Self, String> {
        Self::parse(name)
    }
}

impl From<AgentName> for String {
    fn from(name: AgentName) -> Self {
        name.0
    }
}

/// Where an agent came from when it was derived from another.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Derivation {
    /// The agent it was pruned from.
    pub derived_from: String,
    /// What the pruning did.
    pub pruning: crate::rl::prune::PruneReport,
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
    /// The most recent observations, for clause firing counts.
    pub recent: Vec<Vec<f32>>,
}

impl Snapshot {
    /// A snapshot of the policy a trainer serves (its latest, or its best with keep-best).
    pub fn of(trainer: &Trainer) -> Self {
        let (episodes, steps) = trainer
            .best()
            .map_or((trainer.episodes(), trainer.steps()), |b| {
                (b.after_episode, b.total_steps)
            });
        Self {
            approximator: trainer.served().clone(),
            episodes,
            steps,
            recent: trainer
                .replay()
                .recent_obs(RECENT_OBSERVATIONS)
                .map(<[f32]>::to_vec)
                .collect(),
        }
    }
}

/// Counters and status, changed by the worker and by control requests.
#[derive(Debug, Clone)]
pub struct AgentState {
    /// Lifecycle status.
    pub status: Status,
    /// Why it failed, or why it was paused by the server.
    pub reason: Option<Reason>,
    /// Training episodes completed.
    pub episodes: u64,
    /// Environment steps completed.
    pub steps: u64,
    /// Environment steps per second of the current or last training request.
    pub steps_per_s: f64,
    /// The latest greedy evaluation.
    pub last_evaluation: Option<EvaluationReport>,
    /// The evaluation of the policy served with keep-best.
    pub best_evaluation: Option<EvaluationReport>,
    /// The training job under way (queued, training or paused).
    pub job: Option<Job>,
    /// Seconds spent training in the current or last job (pauses not counted).
    pub train_s: f64,
    /// The latest training episode's ε and learning statistics.
    pub last_episode: Option<(f64, LearningStats)>,
}

impl AgentState {
    /// What remains of the job under way, as a client would ask for it.
    pub fn remaining_job(&self) -> Option<TrainRequest> {
        self.job
            .and_then(|j| j.remaining(self.episodes, self.steps))
    }
}

/// Every episode and evaluation so far, in order.
#[derive(Debug, Default)]
pub struct History {
    /// Training episodes.
    pub episodes: Vec<EpisodeReport>,
    /// Greedy evaluations.
    pub evaluations: Vec<EvaluationReport>,
}

/// The latest serialized checkpoint, for export.
#[derive(Debug, Clone)]
pub struct SavedCheckpoint {
    /// Training episodes completed at the checkpoint.
    pub episodes: u64,
    /// The serialized trainer (JSON).
    pub data: Arc<Vec<u8>>,
}

/// Everything an agent starts with: new, imported or restored.
pub(super) struct AgentParts {
    pub id: String,
    pub name: Option<AgentName>,
    pub preset: Option<String>,
    pub sweep: Option<SweepTag>,
    pub created_at: Timestamp,
    pub trainer: Trainer,
    pub status: Status,
    pub reason: Option<Reason>,
    pub job: Option<Job>,
    pub history: History,
    pub policy: Option<CompactPolicy>,
    pub derivation: Option<Derivation>,
}

/// A hosted agent.
pub struct Agent {
    id: String,
    name: Option<AgentName>,
    preset: Option<String>,
    sweep: Option<SweepTag>,
    config: ValidConfig,
    /// Where its episodes run (the same source its trainer holds).
    source: EnvSource,
    created_at: Timestamp,
    state: Mutex<AgentState>,
    /// Notified on every status change, for [`Agent::wait_until`].
    changed: Condvar,
    /// The [`Command`] the worker reads at every step boundary.
    control: AtomicU8,
    snapshot: RwLock<Arc<Snapshot>>,
    /// The trainer while no worker holds it.
    trainer: Mutex<Option<Trainer>>,
    history: Mutex<History>,
    last_checkpoint: Mutex<Option<SavedCheckpoint>>,
    /// The compact rule policy distilled from it, if one was built.
    policy: RwLock<Option<Arc<CompactPolicy>>>,
    /// The agent it was derived from, and how (pruned agents).
    derivation: Option<Derivation>,
}

impl Agent {
    /// An agent from its parts, its trainer parked.
    pub(super) fn from_parts(parts: AgentParts) -> Self {
        let AgentParts {
            id,
            name,
            preset,
            sweep,
            created_at,
            trainer,
            status,
            reason,
            job,
            history,
            policy,
            derivation,
        } = parts;
        Self {
            id,
            name,
            preset,
            sweep,
            config: trainer.config().clone(),
            source: trainer.source().clone(),
            created_at,
            state: Mutex::new(AgentState {
                status,
                reason,
                episodes: trainer.episodes(),
                steps: trainer.steps(),
                steps_per_s: 0.0,
                last_evaluation: history.evaluations.last().cloned(),
                best_evaluation: trainer.best().cloned(),
                job,
                train_s: 0.0,
                last_episode: history.episodes.last().map(|e| (e.epsilon, e.learning)),
            }),
            changed: Condvar::new(),
            control: AtomicU8::new(Command::Run as u8),
            snapshot: RwLock::new(Arc::new(Snapshot::of(&trainer))),
            trainer: Mutex::new(Some(trainer)),
            history: Mutex::new(history),
            last_checkpoint: Mutex::new(None),
            policy: RwLock::new(policy.map(Arc::new)),
            derivation,
        }
    }

    /// The agent it was derived from, and how, if it was.
    pub fn derivation(&self) -> Option<&Derivation> {
        self.derivation.as_ref()
    }

    /// Short id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// Optional human name.
    pub fn name(&self) -> Option<&str> {
        self.name.as_ref().map(AgentName::as_str)
    }

    /// The preset it was made from, if any.
    pub fn preset(&self) -> Option<&str> {
        self.preset.as_deref()
    }

    /// The sweep trial it runs, if any.
    pub fn sweep(&self) -> Option<&SweepTag> {
        self.sweep.as_ref()
    }

    /// Its configuration.
    pub fn config(&self) -> &ValidConfig {
        &self.config
    }

    /// Its environment.
    pub fn spec(&self) -> &'static EnvSpec {
        self.config.spec()
    }

    /// Where its episodes run.
    pub fn source(&self) -> &EnvSource {
        &self.source
    }

    /// The link a remote environment's client attaches to (`None` for an embedded environment).
    pub fn remote_link(&self) -> Option<&std::sync::Arc<RemoteLink>> {
        match &self.source {
            EnvSource::Remote(link) => Some(link),
            EnvSource::Embedded(_) => None,
        }
    }

    /// When the agent was created.
    pub fn created_at(&self) -> Timestamp {
        self.created_at
    }

    /// The current status and counters.
    pub fn state(&self) -> AgentState {
        self.lock_state().clone()
    }

    fn lock_state(&self) -> MutexGuard<'_, AgentState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Applies a lifecycle trigger under the state lock: sets the new status (and `reason`), or
    /// queues the agent with `job`, or tells the worker. Returns the effect and the state after it.
    pub(super) fn apply(
        &self,
        trigger: Trigger,
        reason: Option<Reason>,
        job: Option<Job>,
    ) -> Result<(Effect, AgentState), Refusal> {
        let mut state = self.lock_state();
        // A worker that parks while a stop is pending ends the job instead.
        let trigger = if trigger == Trigger::Parked && self.command() == Command::Stop {
            Trigger::Halted
        } else {
            trigger
        };
        let effect = transition(state.status, trigger)?;
        match effect {
            Effect::Become(status) => {
                state.status = status;
                state.reason = reason;
                if !status.has_job() {
                    state.job = None;
                }
            }
            Effect::StartWorker => {
                state.status = Status::Queued;
                state.reason = None;
                if job.is_some() {
                    state.job = job;
                    state.train_s = 0.0;
                }
                self.signal(Command::Run);
            }
            Effect::Signal(command) => self.signal(command),
            Effect::Unchanged => {}
        }
        let after = state.clone();
        drop(state);
        self.changed.notify_all();
        Ok((effect, after))
    }

    /// The status an accepted pause or stop leads to while the worker has not reached it yet (it
    /// does at its next step boundary): what was asked, beside the status observed.
    pub fn requested_status(&self) -> Option<Status> {
        let status = self.lock_state().status;
        if !matches!(status, Status::Queued | Status::Training) {
            return None;
        }
        match self.command() {
            Command::Pause => Some(Status::Paused),
            Command::Stop => Some(Status::Stopped),
            Command::Run => None,
        }
    }

    /// The command the worker should follow at its next step boundary.
    pub(super) fn command(&self) -> Command {
        match self.control.load(Ordering::Acquire) {
            1 => Command::Pause,
            2 => Command::Stop,
            _ => Command::Run,
        }
    }

    /// Tells the worker `command`.
    pub(super) fn signal(&self, command: Command) {
        self.control.store(command as u8, Ordering::Release);
    }

    /// Blocks until `done(state)` holds or `timeout` passes; returns the state then.
    pub fn wait_until(
        &self,
        timeout: std::time::Duration,
        done: impl Fn(&AgentState) -> bool,
    ) -> AgentState {
        let guard = self.lock_state();
        let (guard, _) = self
            .changed
            .wait_timeout_while(guard, timeout, |s| !done(s))
            .unwrap_or_else(PoisonError::into_inner);
        guard.clone()
    }

    /// Blocks until the job under way (if any) has ended: no worker holds the agent any more.
    pub fn wait_for_job_end(&self) -> AgentState {
        loop {
            let state = self.wait_until(std::time::Duration::from_secs(3600), |s| {
                !s.status.has_worker()
            });
            if !state.status.has_worker() {
                return state;
            }
        }
    }

    /// Records a finished episode in the counters and history; `train_s` is the job's training time.
    pub(super) fn record_episode(&self, report: &EpisodeReport, steps_per_s: f64, train_s: f64) {
        {
            let mut state = self.lock_state();
            state.episodes = report.episode;
            state.steps = report.total_steps;
            state.steps_per_s = steps_per_s;
            state.train_s = train_s;
            state.last_episode = Some((report.epsilon, report.learning));
        }
        self.history
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .episodes
            .push(report.clone());
    }

    /// Records an evaluation as the latest and in the history.
    pub(super) fn record_evaluation(&self, report: &EvaluationReport) {
        self.lock_state().last_evaluation = Some(report.clone());
        self.history
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .evaluations
            .push(report.clone());
    }

    /// Calls `read` with the history (held locked: keep it short).
    pub fn read_history<R>(&self, read: impl FnOnce(&History) -> R) -> R {
        read(&self.history.lock().unwrap_or_else(PoisonError::into_inner))
    }

    /// The latest published policy.
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.snapshot
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The served policy's snapshot, once it has learned something (a step past `learning_starts`):
    /// what compact policies and prunings are made from.
    pub fn learned_snapshot(&self) -> Result<Arc<Snapshot>, super::HubError> {
        let snapshot = self.snapshot();
        let learning_starts = self.config().training.learning_starts;
        if snapshot.steps == 0 || snapshot.steps < learning_starts {
            return Err(super::HubError::NothingLearned(self.id().to_string()));
        }
        Ok(snapshot)
    }

    /// Notes the evaluation of a newly kept best policy.
    pub(super) fn record_best(&self, evaluation: &EvaluationReport) {
        self.lock_state().best_evaluation = Some(evaluation.clone());
    }

    /// Publishes a new policy.
    pub(super) fn publish_snapshot(&self, snapshot: Snapshot) {
        *self
            .snapshot
            .write()
            .unwrap_or_else(PoisonError::into_inner) = Arc::new(snapshot);
    }

    /// Takes the parked trainer (a worker starting).
    pub(super) fn take_trainer(&self) -> Option<Trainer> {
        self.trainer
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
    }

    /// Parks the trainer (a worker ending), with the counters brought up to it (an episode may be
    /// under way) and the job's training time.
    pub(super) fn park_trainer(&self, trainer: Trainer, train_s: f64) {
        {
            let mut state = self.lock_state();
            state.episodes = trainer.episodes();
            state.steps = trainer.steps();
            state.train_s = train_s;
        }
        *self.trainer.lock().unwrap_or_else(PoisonError::into_inner) = Some(trainer);
    }

    /// Calls `read` with the parked trainer, if no worker holds it.
    pub(super) fn with_parked_trainer<R>(&self, read: impl FnOnce(&Trainer) -> R) -> Option<R> {
        self.trainer
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .as_ref()
            .map(read)
    }

    /// Whether the trainer is parked (no worker holds it).
    pub fn has_parked_trainer(&self) -> bool {
        self.trainer
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_some()
    }

    /// Keeps `checkpoint` as the one export serves.
    pub(super) fn keep_checkpoint(&self, checkpoint: SavedCheckpoint) {
        *self
            .last_checkpoint
            .lock()
            .unwrap_or_else(PoisonError::into_inner) = Some(checkpoint);
    }

    /// The compact policy, if one was built.
    pub fn policy(&self) -> Option<Arc<CompactPolicy>> {
        self.policy
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Keeps a newly built compact policy.
    pub(super) fn keep_policy(&self, policy: Arc<CompactPolicy>) {
        *self.policy.write().unwrap_or_else(PoisonError::into_inner) = Some(policy);
    }

    /// A copy of the history up to episode `at` (a checkpoint's): its episodes and the evaluations
    /// taken by then. The history lock is held only to copy them.
    pub fn history_until(&self, at: u64) -> History {
        self.read_history(|h| History {
            episodes: h
                .episodes
                .iter()
                .take_while(|e| e.episode <= at)
                .cloned()
                .collect(),
            evaluations: h
                .evaluations
                .iter()
                .filter(|e| e.after_episode <= at)
                .cloned()
                .collect(),
        })
    }

    /// The latest serialized checkpoint, if one was taken.
    pub fn last_checkpoint(&self) -> Option<SavedCheckpoint> {
        self.last_checkpoint
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }
}

/// A new agent `a1` of `config`, for unit tests.
#[cfg(test)]
pub(super) fn test_agent(config: crate::rl::ValidConfig) -> Agent {
    let source = config.new_env_source();
    Agent::from_parts(AgentParts {
        id: "a1".into(),
        name: None,
        preset: None,
        sweep: None,
        created_at: Timestamp::now(),
        trainer: Trainer::build(config, source).unwrap(),
        status: Status::Created,
        reason: None,
        job: None,
        history: History::default(),
        policy: None,
        derivation: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_while_a_lock_is_held_leaves_the_agent_usable() {
        let config = crate::rl::presets::resolve(Some("cartpole-dqn"), None).unwrap();
        let agent = Arc::new(test_agent(config));
        let poisoner = agent.clone();
        let panicked = std::thread::spawn(move || {
            let _state = poisoner.lock_state();
            let _history = poisoner.history.lock();
            let _snapshot = poisoner.snapshot.write();
            let _trainer = poisoner.trainer.lock();
            panic!("a request fails while it holds the agent's locks");
        })
        .join();
        assert!(panicked.is_err());
        assert!(agent.state.is_poisoned() && agent.snapshot.is_poisoned());
        // Every later request still reads and changes the agent.
        assert_eq!(agent.state().status, Status::Created);
        assert_eq!(agent.snapshot().episodes, 0);
        assert!(agent.has_parked_trainer());
        agent.read_history(|h| assert!(h.episodes.is_empty()));
        let budget = super::super::job::Budget::Steps(std::num::NonZeroU64::new(100).unwrap());
        let job = Job::start(TrainRequest::new(budget, 0, 1).unwrap(), 0, 0);
        let (_, state) = agent.apply(Trigger::Train, None, Some(job)).unwrap();
        assert_eq!(state.status, Status::Queued);
    }
}
