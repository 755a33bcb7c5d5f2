//! The agent hub: the registry of hosted agents, their lifecycle and worker threads, the event bus and
//! policy snapshots. It knows nothing of HTTP or SQLite: the API layer calls its methods and renders
//! the results, and persistence plugs in through the [`Repository`] port it owns.
//!
//! Lifecycle (see [`lifecycle`]): `created → queued → training → finished | stopped | failed`, with
//! `paused` parked mid-job. A training request starts a worker thread that waits for one of `workers`
//! slots (`queued`), then steps the agent's trainer. Commands take effect at the next step boundary.
//! Serving (`act`, `explain`, `clauses`, `rollout`, `evaluate`) reads the latest snapshot and never
//! waits for training.

pub mod access;
pub mod agent;
pub mod compact;
pub mod events;
pub mod idempotency;
pub mod job;
pub mod lifecycle;
pub mod prune;
pub mod reason;
pub mod repository;
pub mod serving;
pub mod ship;
mod slots;
pub mod sweep;
pub mod transfer;
mod worker;

use std::collections::HashSet;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError, RwLock};
use std::thread::JoinHandle;

use rand::{Rng, SeedableRng};

pub use agent::{Agent, AgentName, AgentState, Snapshot};
pub use events::{BusEvent, EventBus};
pub use job::{Budget, Job, TrainRequest};
pub use lifecycle::{Refusal, Status, Trigger};
pub use repository::{
    AgentRecord, CheckpointRecord, NullRecorder, Record, Recorder, Repository, StorageError,
    StorageHealth,
};

use crate::rl::compact::CompactPolicy;
use crate::rl::{AgentConfig, CheckpointError, ConfigError, Trainer, ValidConfig};
use crate::timestamp::Timestamp;
use crate::tm::random::TmRng;
use agent::{AgentParts, History};
use lifecycle::Effect;
use reason::{Reason, ReasonCode};

/// Why a hub operation was refused.
#[derive(Debug, thiserror::Error)]
pub enum HubError {
    /// No agent has this id.
    #[error("no agent with id {0:?}")]
    NotFound(String),
    /// The agent's status does not allow the operation.
    #[error("agent {id}: {refusal}")]
    Refused {
        /// The agent.
        id: String,
        /// What its status does not allow.
        refusal: Refusal,
    },
    /// The configuration is invalid.
    #[error("invalid configuration: {0}")]
    InvalidConfig(#[from] ConfigError),
    /// The hub holds as many agents as it may.
    #[error("the server already hosts {0} agents, its limit")]
    TooManyAgents(usize),
    /// The hub is shutting down.
    #[error("the server is shutting down")]
    ShuttingDown,
    /// No worker thread could be started.
    #[error("cannot start a worker: {0}")]
    NoWorker(std::io::Error),
    /// The agent has not learned anything yet (no training update).
    #[error("agent {0} has nothing learned yet; train it first")]
    NothingLearned(String),
    /// The work was cancelled (the request timed out or went away).
    #[error("cancelled")]
    Cancelled,
    /// What was asked could not be stored, so it was not done.
    #[error("{0}; nothing was changed")]
    Storage(#[from] StorageError),
    /// The agent has no compact policy.
    #[error("agent {0} has no compact policy; POST /v1/agents/{0}/policy builds one")]
    NoPolicy(String),
    /// The agent's remote environment has no client (or lost it) and episodes were asked for.
    #[error("{0}")]
    NoEnvironment(String),
    /// The environment refused a call (a bug if it ever happens: actions and resets are the
    /// engine's own).
    #[error("environment: {0}")]
    Environment(crate::env::EnvError),
    /// A well-formed value that does not fit the agent's environment.
    #[error("{0}")]
    EnvMismatch(String),
    /// A value out of its allowed range.
    #[error("{0}")]
    InvalidInput(String),
    /// A request value that is wrong, with the path of its field.
    #[error("{field}: {message}")]
    InvalidField {
        /// The field's path in the request.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// An idempotency key already used with another request body.
    #[error("Idempotency-Key {0:?} was already used with another request body")]
    IdempotencyKeyReused(String),
    /// The first request with an idempotency key is still being answered.
    #[error("the first request with Idempotency-Key {0:?} is still being answered; retry later")]
    RequestInFlight(String),
    /// The agent's approximator has no clauses.
    #[error("agent {id} uses an {kind} approximator, which has no clauses")]
    NotInterpretable {
        /// The agent.
        id: String,
        /// Its approximator's kind.
        kind: String,
    },
}

/// Why a stored agent could not be hosted again.
#[derive(Debug, thiserror::Error)]
pub enum RestoreError {
    /// Its configuration is no longer valid.
    #[error("configuration: {0}")]
    Config(#[from] ConfigError),
    /// Its checkpoint is not a checkpoint.
    #[error("checkpoint does not parse: {0}")]
    CheckpointFormat(#[from] crate::rl::trainer::CheckpointDecodeError),
    /// Its checkpoint cannot be resumed.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] CheckpointError),
    /// A stored sweep's spec no longer expands.
    #[error("sweep: {0}")]
    Sweep(sweep::SpecError),
}

/// A stored agent that could not be hosted again; its data is left untouched.
#[derive(Debug)]
pub struct RestoreFailure {
    /// The agent.
    pub id: String,
    /// Why.
    pub error: RestoreError,
}

/// What [`Hub::create_once`] did.
#[derive(Debug)]
pub enum Once<T> {
    /// It made this.
    Made(T),
    /// The key's first request made the resource of this id.
    Replay(String),
}

/// What a lifecycle command did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Applied {
    /// The command took effect (or was passed to the agent's worker).
    Accepted,
    /// The agent already was where the command leads; nothing changed.
    Unchanged,
}

/// A new agent's parts (created or imported), before it has an id.
struct Arrival {
    name: Option<AgentName>,
    preset: Option<String>,
    sweep: Option<sweep::SweepTag>,
    trainer: Trainer,
    history: History,
    policy: Option<CompactPolicy>,
    /// The agent it was derived from (pruned agents).
    derivation: Option<prune::Derivation>,
}

/// Hub limits and sizes.
#[derive(Debug, Clone)]
pub struct HubOptions {
    /// Agents training at once.
    pub workers: usize,
    /// Agents hosted at once.
    pub max_agents: usize,
    /// Events kept for slow subscribers (before they are told they lagged).
    pub event_capacity: usize,
    /// Episodes between checkpoints while training (also at pause, stop, finish and shutdown).
    pub checkpoint_every: u64,
    /// Shortest time between two periodic checkpoints.
    pub checkpoint_interval: std::time::Duration,
    /// Whether checkpoints include the replay memory (needed for exact resumption).
    pub checkpoint_replay: bool,
    /// A directory every cluster node shares, where sweeps with the Slurm executor keep their plans
    /// (one folder per sweep); without one, the Slurm executor is refused.
    pub sweep_dir: Option<std::path::PathBuf>,
    /// Days the audit trail keeps an entry.
    pub audit_days: u32,
}

impl Default for HubOptions {
    fn default() -> Self {
        Self {
            // One core stays free for requests (evaluate, act, rollouts) while agents train.
            workers: std::thread::available_parallelism()
                .map_or(1, |n| n.get().saturating_sub(1).max(1)),
            max_agents: 100,
            event_capacity: 1024,
            checkpoint_every: 10,
            checkpoint_interval: std::time::Duration::from_secs(2),
            checkpoint_replay: true,
            sweep_dir: None,
            audit_days: access::DEFAULT_AUDIT_DAYS,
        }
    }
}

/// State shared by the hub handle and its workers.
pub(crate) struct HubInner {
    options: HubOptions,
    agents: RwLock<Vec<Arc<Agent>>>,
    bus: EventBus,
    slots: slots::Slots,
    shutdown: AtomicBool,
    workers: Mutex<Vec<JoinHandle<()>>>,
    ids: Mutex<TmRng>,
    /// Ids the repository already holds for agents this hub does not host.
    reserved_ids: Mutex<HashSet<String>>,
    env_steps: AtomicU64,
    recorder: Arc<dyn Repository>,
    sweeps: RwLock<Vec<Arc<sweep::Sweep>>>,
    /// The idempotency keys of creates.
    keys: idempotency::IdempotencyKeys,
    /// API keys, owners and the audit trail.
    access: access::Access,
    /// Counts status changes; sweep schedulers wait on it.
    changes: Mutex<u64>,
    changed: Condvar,
}

impl HubInner {
    fn shutting_down(&self) -> bool {
        self.shutdown.load(Ordering::Acquire)
    }

    /// The count of status changes so far.
    fn changes(&self) -> u64 {
        *self.changes.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Counts a status change and wakes whoever waits for one.
    fn notify_changes(&self) {
        *self.changes.lock().unwrap_or_else(PoisonError::into_inner) += 1;
        self.changed.notify_all();
    }

    /// Waits until the count of changes passes `seen` (or `timeout`); returns the count.
    fn wait_for_changes(&self, seen: u64, timeout: std::time::Duration) -> u64 {
        let guard = self.changes.lock().unwrap_or_else(PoisonError::into_inner);
        let (guard, _) = self
            .changed
            .wait_timeout_while(guard, timeout, |n| *n == seen && !self.shutting_down())
            .unwrap_or_else(PoisonError::into_inner);
        *guard
    }

    fn count_steps(&self, steps: u64) {
        self.env_steps.fetch_add(steps, Ordering::Relaxed);
    }
}

/// Waits until the repository has committed everything recorded so far; an error when it failed to
/// store anything since it had failed `failed_before` writes (another agent's failure counts too: while
/// the store fails, nothing new is acknowledged).
fn stored_since(recorder: &dyn Repository, failed_before: u64) -> Result<(), StorageError> {
    recorder.flush()?;
    let health = recorder.health();
    if health.failed_writes > failed_before {
        return Err(StorageError::Failed(health.last_error.unwrap_or_default()));
    }
    Ok(())
}

/// The agent registry.
#[derive(Clone)]
pub struct Hub {
    inner: Arc<HubInner>,
}

impl Hub {
    /// An empty hub that keeps nothing on disk.
    pub fn new(options: HubOptions) -> Self {
        Self::attached(options, Arc::new(NullRecorder), HashSet::new())
    }

    /// A hub over `repository` with every agent it holds hosted again; agents that cannot be
    /// restored are listed (their data is left untouched) and the rest are hosted.
    pub fn open(
        options: HubOptions,
        repository: Arc<dyn Repository>,
    ) -> Result<(Self, Vec<RestoreFailure>), repository::RepositoryError> {
        let records = repository.load()?;
        let sweeps = repository.load_sweeps()?;
        let keys = repository.load_idempotency_keys()?;
        let access = repository.load_access()?;
        let hub = Self::attached(options, repository, HashSet::new());
        hub.inner.keys.restore(keys, Timestamp::now());
        hub.inner
            .access
            .restore(access.keys, access.owners, access.audit);
        let mut failures = Vec::new();
        for record in records {
            let id = record.id.clone();
            if let Err(error) = hub.restore(record) {
                hub.inner
                    .reserved_ids
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .insert(id.clone());
                failures.push(RestoreFailure { id, error });
            }
        }
        for record in sweeps {
            let id = record.id.clone();
            if let Err(e) = hub.restore_sweep(record) {
                failures.push(RestoreFailure {
                    id,
                    error: RestoreError::Sweep(e),
                });
            }
        }
        Ok((hub, failures))
    }

    /// A hub that records into `repository` without hosting what it already holds (a headless run
    /// recorded beside a server's agents): new ids avoid the stored ones.
    pub fn attach(
        options: HubOptions,
        repository: Arc<dyn Repository>,
    ) -> Result<Self, repository::RepositoryError> {
        let taken = repository.ids()?.into_iter().collect();
        Ok(Self::attached(options, repository, taken))
    }

    fn attached(
        options: HubOptions,
        recorder: Arc<dyn Repository>,
        reserved_ids: HashSet<String>,
    ) -> Self {
        let seed = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        Self {
            inner: Arc::new(HubInner {
                slots: slots::Slots::new(options.workers.max(1)),
                bus: EventBus::new(options.event_capacity.max(16)),
                access: access::Access::new(recorder.clone(), options.audit_days),
                options,
                agents: RwLock::new(Vec::new()),
                shutdown: AtomicBool::new(false),
                workers: Mutex::new(Vec::new()),
                ids: Mutex::new(TmRng::seed_from_u64(seed)),
                reserved_ids: Mutex::new(reserved_ids),
                env_steps: AtomicU64::new(0),
                recorder,
                sweeps: RwLock::new(Vec::new()),
                keys: idempotency::IdempotencyKeys::default(),
                changes: Mutex::new(0),
                changed: Condvar::new(),
            }),
        }
    }

    /// The hub's options.
    pub fn options(&self) -> &HubOptions {
        &self.inner.options
    }

    /// API keys, who made what, and the audit trail.
    pub fn access(&self) -> &access::Access {
        &self.inner.access
    }

    /// The event bus.
    pub fn bus(&self) -> &EventBus {
        &self.inner.bus
    }

    /// Environment steps taken by every agent since the server started.
    pub fn env_steps(&self) -> u64 {
        self.inner.env_steps.load(Ordering::Relaxed)
    }

    /// Runs `create` once per idempotency key (`None`: every time): a repeated key with the same
    /// `body` gives the id of what the first call made instead, another body is refused
    /// ([`HubError::IdempotencyKeyReused`]), and so is a repeat while the first call still runs
    /// ([`HubError::RequestInFlight`]). A failed `create` frees the key.
    pub fn create_once<T, E: From<HubError>>(
        &self,
        scope: idempotency::KeyScope,
        key: Option<&str>,
        body: &serde_json::Value,
        create: impl FnOnce() -> Result<T, E>,
        id_of: impl Fn(&T) -> &str,
    ) -> Result<Once<T>, E> {
        let Some(key) = key else {
            return create().map(Once::Made);
        };
        let fingerprint = idempotency::fingerprint(body);
        match self
            .inner
            .keys
            .claim(scope, key, &fingerprint, Timestamp::now())
        {
            idempotency::Claim::Replay(id) => return Ok(Once::Replay(id)),
            idempotency::Claim::Reused => {
                return Err(HubError::IdempotencyKeyReused(key.to_string()).into());
            }
            idempotency::Claim::InFlight => {
                return Err(HubError::RequestInFlight(key.to_string()).into());
            }
            idempotency::Claim::Fresh => {}
        }
        // Frees the key unless `create` returned what it made (it may fail, or panic).
        struct Claimed<'a> {
            keys: &'a idempotency::IdempotencyKeys,
            scope: idempotency::KeyScope,
            key: &'a str,
            made: bool,
        }
        impl Drop for Claimed<'_> {
            fn drop(&mut self) {
                if !self.made {
                    self.keys.abandon(self.scope, self.key);
                }
            }
        }
        let mut claimed = Claimed {
            keys: &self.inner.keys,
            scope,
            key,
            made: false,
        };
        let made = create()?;
        let record = self
            .inner
            .keys
            .finish(scope, key, id_of(&made), Timestamp::now());
        claimed.made = true;
        self.inner.recorder.record(Record::IdempotencyKey(record));
        Ok(Once::Made(made))
    }

    /// Creates an agent. CPU work (building machines, fitting encoders): call it off the async runtime.
    pub fn create(
        &self,
        name: Option<AgentName>,
        preset: Option<String>,
        config: ValidConfig,
    ) -> Result<Arc<Agent>, HubError> {
        self.create_tagged(name, preset, None, config)
    }

    /// Creates an agent that runs a sweep's trial (`sweep`) or none.
    fn create_tagged(
        &self,
        name: Option<AgentName>,
        preset: Option<String>,
        sweep: Option<sweep::SweepTag>,
        config: ValidConfig,
    ) -> Result<Arc<Agent>, HubError> {
        // Refuse early, before the (possibly large) machines are built; `host` checks again under
        // the lock.
        self.check_room()?;
        let source = config.new_env_source();
        let trainer = Trainer::build(config, source)?;
        self.host(Arrival {
            name,
            preset,
            sweep,
            trainer,
            history: History::default(),
            policy: None,
            derivation: None,
        })
    }

    /// Hosts an imported agent under a new id: its trainer (from the imported checkpoint) and history.
    pub fn import(&self, imported: transfer::Imported) -> Result<Arc<Agent>, HubError> {
        self.check_room()?;
        let transfer::Imported {
            name,
            preset,
            trainer,
            history,
            policy,
        } = imported;
        self.host(Arrival {
            name,
            preset,
            sweep: None,
            trainer,
            history,
            policy,
            derivation: None,
        })
    }

    fn check_room(&self) -> Result<(), HubError> {
        if self.inner.shutting_down() {
            return Err(HubError::ShuttingDown);
        }
        if self.len() >= self.inner.options.max_agents {
            return Err(HubError::TooManyAgents(self.inner.options.max_agents));
        }
        Ok(())
    }

    /// Registers a new agent under a fresh id, records it, checkpoints it.
    fn host(&self, arrival: Arrival) -> Result<Arc<Agent>, HubError> {
        let Arrival {
            name,
            preset,
            sweep,
            trainer,
            history,
            policy,
            derivation,
        } = arrival;
        if self.inner.shutting_down() {
            return Err(HubError::ShuttingDown);
        }
        let mut agents = self
            .inner
            .agents
            .write()
            .unwrap_or_else(PoisonError::into_inner);
        if agents.len() >= self.inner.options.max_agents {
            return Err(HubError::TooManyAgents(self.inner.options.max_agents));
        }
        let id = self.fresh_id(&agents);
        let status = if trainer.episodes() == 0 {
            Status::Created
        } else {
            Status::Finished
        };
        let agent = Arc::new(Agent::from_parts(AgentParts {
            id,
            name,
            preset,
            sweep,
            created_at: crate::timestamp::Timestamp::now(),
            trainer,
            status,
            reason: None,
            job: None,
            history,
            policy,
            derivation,
        }));
        agents.push(agent.clone());
        drop(agents);
        let recorder = &self.inner.recorder;
        let failed_before = recorder.health().failed_writes;
        let id = || agent.id().to_string();
        recorder.record(Record::AgentCreated {
            id: id(),
            name: agent.name().map(String::from),
            preset: agent.preset().map(String::from),
            sweep: agent.sweep().cloned(),
            config: Box::new(AgentConfig::clone(agent.config())),
            created_at: agent.created_at(),
        });
        if let Some(derivation) = agent.derivation() {
            recorder.record(Record::Derivation {
                id: id(),
                derivation: Box::new(derivation.clone()),
            });
        }
        agent.read_history(|h| {
            h.episodes.iter().for_each(|e| {
                recorder.record(Record::Episode {
                    id: id(),
                    report: e.clone(),
                })
            });
            h.evaluations.iter().for_each(|e| {
                recorder.record(Record::Evaluation {
                    id: id(),
                    report: e.clone(),
                })
            });
        });
        agent.with_parked_trainer(|t| worker::save_checkpoint(&self.inner, &agent, t, None));
        if let Err(e) = stored_since(recorder.as_ref(), failed_before) {
            // Not stored, so not created: take it back out rather than host an agent a restart loses.
            self.inner
                .agents
                .write()
                .unwrap_or_else(PoisonError::into_inner)
                .retain(|a| a.id() != agent.id());
            recorder.record(Record::Deleted { id: id() });
            return Err(e.into());
        }
        worker::announce(&self.inner, &agent, &agent.state());
        Ok(agent)
    }

    /// A random 8-hex-digit id no hosted or stored agent has.
    fn fresh_id(&self, agents: &[Arc<Agent>]) -> String {
        let reserved = self
            .inner
            .reserved_ids
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        loop {
            let n: u32 = self
                .inner
                .ids
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .random();
            let id = format!("{n:08x}");
            if !agents.iter().any(|a| a.id() == id) && !reserved.contains(&id) {
                return id;
            }
        }
    }

    /// Hosts an agent read back from the repository. Its trainer continues from the stored
    /// checkpoint; history past the checkpoint is dropped (a resumed run produces it again). An agent
    /// that was queued, training or paused comes back `paused`, with the rest of its job.
    fn restore(&self, record: AgentRecord) -> Result<Arc<Agent>, RestoreError> {
        let AgentRecord {
            id,
            name,
            preset,
            sweep,
            config,
            status,
            reason,
            job: recorded_job,
            created_at,
            checkpoint,
            mut episodes,
            mut evaluations,
            policy,
            derivation,
        } = record;
        let (trainer, job, saved) = match checkpoint {
            Some(checkpoint) => {
                let state = crate::rl::trainer::Checkpoint::from_bytes(&checkpoint.data)?;
                let source = state.config.new_env_source();
                let trainer = Trainer::from_checkpoint(state, source)?;
                // Export serves the stored checkpoint until the next one is taken.
                let saved = agent::SavedCheckpoint {
                    episodes: checkpoint.episodes,
                    data: Arc::new(checkpoint.data),
                };
                (trainer, checkpoint.job, Some(saved))
            }
            None => {
                let config = ValidConfig::parse(config)?;
                let source = config.new_env_source();
                (Trainer::build(config, source)?, None, None)
            }
        };
        let at = trainer.episodes();
        episodes.retain(|e| e.episode <= at);
        evaluations.retain(|e| e.after_episode <= at);
        self.inner.recorder.record(Record::Truncate {
            id: id.clone(),
            episodes: at,
        });
        // The checkpoint's job matches its counters; without one, a job recorded with the status (an
        // agent queued again after its last checkpoint, or before its first) is still to be done.
        let job = job.or(recorded_job);
        let (status, reason, job) = match (status.has_job(), job) {
            (true, Some(job)) => (
                Status::Paused,
                Some(Reason::new(
                    ReasonCode::InterruptedByRestart,
                    "interrupted by a restart; resume to continue",
                )),
                Some(job),
            ),
            (true, None) => (Status::Finished, None, None),
            (false, _) => (status, reason, None),
        };
        let agent = Arc::new(Agent::from_parts(AgentParts {
            id,
            // A stored name that is no longer valid is dropped rather than losing the agent.
            name: name.and_then(|n| AgentName::parse(n).ok()),
            preset,
            sweep,
            created_at,
            trainer,
            status,
            reason,
            job,
            history: History {
                episodes,
                evaluations,
            },
            policy,
            derivation,
        }));
        if let Some(saved) = saved {
            agent.keep_checkpoint(saved);
        }
        self.inner
            .agents
            .write()
            .unwrap_or_else(PoisonError::into_inner)
            .push(agent.clone());
        self.inner
            .recorder
            .record(worker::status_record(&agent, &agent.state()));
        Ok(agent)
    }

    /// Number of agents.
    pub fn len(&self) -> usize {
        self.inner
            .agents
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }

    /// Whether no agent is hosted.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every agent, in creation order.
    pub fn list(&self) -> Vec<Arc<Agent>> {
        self.inner
            .agents
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// One agent.
    pub fn get(&self, id: &str) -> Result<Arc<Agent>, HubError> {
        self.inner
            .agents
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .iter()
            .find(|a| a.id() == id)
            .cloned()
            .ok_or_else(|| HubError::NotFound(id.to_string()))
    }

    /// Removes an agent, stopping its training first.
    pub fn delete(&self, id: &str) -> Result<(), HubError> {
        let agent = self.get(id)?;
        agent.signal(lifecycle::Command::Stop);
        self.inner.slots.wake();
        self.inner
            .agents
            .write()
            .unwrap_or_else(PoisonError::into_inner)
            .retain(|a| a.id() != id);
        self.inner
            .recorder
            .record(Record::Deleted { id: id.to_string() });
        self.inner.notify_changes();
        Ok(())
    }

    /// Starts a training request: the agent becomes `queued`, then `training` when a slot frees.
    pub fn train(&self, id: &str, request: TrainRequest) -> Result<(), HubError> {
        let agent = self.get(id)?;
        let state = agent.state();
        let selection = &agent.config().selection;
        let request = if request.eval_every == 0 && selection.is_active() {
            TrainRequest {
                eval_every: selection.eval_every,
                ..request
            }
        } else {
            request
        };
        let job = Job::start(request, state.episodes, state.steps);
        self.command(&agent, Trigger::Train, Some(job)).map(|_| ())
    }

    /// Pauses a queued or training agent at its next step boundary (a paused one stays as it is).
    pub fn pause(&self, id: &str) -> Result<Applied, HubError> {
        self.command(&self.get(id)?, Trigger::Pause, None)
    }

    /// Resumes a paused agent: a new worker takes up the rest of its job.
    pub fn resume(&self, id: &str) -> Result<Applied, HubError> {
        self.command(&self.get(id)?, Trigger::Resume, None)
    }

    /// Stops a queued or training agent (at its next step boundary) or a paused one (at once); a
    /// stopped one stays as it is.
    pub fn stop(&self, id: &str) -> Result<Applied, HubError> {
        self.command(&self.get(id)?, Trigger::Stop, None)
    }

    /// Applies a user's lifecycle command and carries out its effect.
    fn command(
        &self,
        agent: &Arc<Agent>,
        trigger: Trigger,
        job: Option<Job>,
    ) -> Result<Applied, HubError> {
        if self.inner.shutting_down() && matches!(trigger, Trigger::Train | Trigger::Resume) {
            return Err(HubError::ShuttingDown);
        }
        let (effect, state) =
            agent
                .apply(trigger, None, job)
                .map_err(|refusal| HubError::Refused {
                    id: agent.id().to_string(),
                    refusal,
                })?;
        match effect {
            Effect::Become(_) => worker::announce(&self.inner, agent, &state),
            Effect::StartWorker => {
                worker::announce(&self.inner, agent, &state);
                self.start_worker(agent.clone())?;
            }
            Effect::Signal(_) => self.inner.slots.wake(),
            Effect::Unchanged => return Ok(Applied::Unchanged),
        }
        Ok(Applied::Accepted)
    }

    /// Starts the worker thread of a queued agent.
    fn start_worker(&self, agent: Arc<Agent>) -> Result<(), HubError> {
        let inner = self.inner.clone();
        let spawned = std::thread::Builder::new()
            .name(format!("train-{}", agent.id()))
            .spawn({
                let agent = agent.clone();
                move || worker::run(inner, agent)
            });
        match spawned {
            Ok(handle) => {
                let mut workers = self
                    .inner
                    .workers
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner);
                workers.retain(|h| !h.is_finished());
                workers.push(handle);
                Ok(())
            }
            Err(e) => {
                if let Ok((_, state)) = agent.apply(
                    Trigger::Crashed,
                    Some(Reason::new(
                        ReasonCode::WorkerUnavailable,
                        format!("cannot start a worker: {e}"),
                    )),
                    None,
                ) {
                    worker::announce(&self.inner, &agent, &state);
                }
                Err(HubError::NoWorker(e))
            }
        }
    }

    /// Asks every worker to stop at its next step boundary (their agents are parked `paused` with
    /// the rest of their jobs), waits for the threads, and flushes the repository.
    pub fn shutdown(&self) {
        self.inner.shutdown.store(true, Ordering::Release);
        self.inner.slots.wake();
        self.inner.notify_changes();
        let handles: Vec<JoinHandle<()>> = std::mem::take(
            &mut *self
                .inner
                .workers
                .lock()
                .unwrap_or_else(PoisonError::into_inner),
        );
        for handle in handles {
            let _ = handle.join();
        }
        if let Err(e) = self.inner.recorder.flush() {
            tracing::error!(error = %e, "not everything was stored before shutdown");
        }
    }

    /// What the repository has failed to store so far.
    pub fn storage_health(&self) -> StorageHealth {
        self.inner.recorder.health()
    }
}
