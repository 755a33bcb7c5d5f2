//! The agent hub: the registry of hosted agents, their lifecycle and worker threads, the event bus and
//! policy snapshots. It knows nothing of HTTP; the API layer calls its methods and renders the results.
//!
//! Lifecycle: `created → queued → training ⇄ paused → finished | stopped | failed`. A training request
//! spawns a worker thread that waits for one of `workers` slots (`queued`), then steps the agent's
//! trainer. Commands (pause, resume, stop) take effect at the next step boundary. Serving (`act`,
//! `explain`, `clauses`, `rollout`, `evaluate`) reads the latest snapshot and never waits for training.

pub mod agent;
pub mod events;
mod recorder;
mod slots;
mod worker;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::thread::JoinHandle;

use rand::{Rng, SeedableRng};

pub use agent::{Agent, Command, Snapshot, Status, TrainRequest, unix_time};
pub use events::{BusEvent, EventBus};
pub use recorder::Recorder;

use crate::rl::{AgentConfig, ConfigError, Trainer};
use crate::tm::random::TmRng;

/// Why a hub operation was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HubError {
    /// No agent has this id.
    #[error("no agent with id {0:?}")]
    NotFound(String),
    /// The agent's status does not allow the operation.
    #[error("{0}")]
    Conflict(String),
    /// The configuration is invalid.
    #[error("invalid configuration: {0}")]
    InvalidConfig(#[from] ConfigError),
    /// A request value is invalid.
    #[error("{0}")]
    InvalidRequest(String),
    /// The hub holds as many agents as it may.
    #[error("the server already hosts {0} agents, its limit")]
    TooManyAgents(usize),
    /// The hub is shutting down.
    #[error("the server is shutting down")]
    ShuttingDown,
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
}

impl Default for HubOptions {
    fn default() -> Self {
        Self {
            workers: std::thread::available_parallelism().map_or(2, |n| n.get()),
            max_agents: 100,
            event_capacity: 1024,
            checkpoint_every: 10,
            checkpoint_interval: std::time::Duration::from_secs(2),
            checkpoint_replay: true,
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
    env_steps: AtomicU64,
    recorder: Option<Arc<dyn Recorder>>,
}

/// The agent registry.
#[derive(Clone)]
pub struct Hub {
    inner: Arc<HubInner>,
}

impl Hub {
    /// An empty hub that keeps nothing on disk.
    pub fn new(options: HubOptions) -> Self {
        Self::with_recorder(options, None)
    }

    /// An empty hub that reports every change to `recorder` (the store).
    pub fn with_recorder(options: HubOptions, recorder: Option<Arc<dyn Recorder>>) -> Self {
        let seed = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as u64)
            .unwrap_or(0);
        Self {
            inner: Arc::new(HubInner {
                slots: slots::Slots::new(options.workers.max(1)),
                bus: EventBus::new(options.event_capacity.max(16)),
                options,
                agents: RwLock::new(Vec::new()),
                shutdown: AtomicBool::new(false),
                workers: Mutex::new(Vec::new()),
                ids: Mutex::new(TmRng::seed_from_u64(seed)),
                env_steps: AtomicU64::new(0),
                recorder,
            }),
        }
    }

    /// The hub's options.
    pub fn options(&self) -> &HubOptions {
        &self.inner.options
    }

    /// The event bus.
    pub fn bus(&self) -> &EventBus {
        &self.inner.bus
    }

    /// Environment steps taken by every agent since the server started.
    pub fn env_steps(&self) -> u64 {
        self.inner.env_steps.load(Ordering::Relaxed)
    }

    /// Creates an agent. CPU work (building machines, fitting encoders): call it off the async runtime.
    pub fn create(
        &self,
        name: Option<String>,
        preset: Option<String>,
        config: AgentConfig,
    ) -> Result<Arc<Agent>, HubError> {
        // Refuse early, before the (possibly large) machines are built; `host` checks again under
        // the lock.
        if self.inner.shutdown.load(Ordering::Acquire) {
            return Err(HubError::ShuttingDown);
        }
        if self.len() >= self.inner.options.max_agents {
            return Err(HubError::TooManyAgents(self.inner.options.max_agents));
        }
        let trainer = Trainer::new(config)?;
        self.host(name, preset, trainer, Vec::new(), Vec::new())
    }

    /// Hosts an imported agent under a new id: its trainer (from the imported checkpoint) and history.
    pub fn import(
        &self,
        name: Option<String>,
        preset: Option<String>,
        trainer: Trainer,
        episodes: Vec<crate::rl::EpisodeReport>,
        evaluations: Vec<crate::rl::EvaluationReport>,
    ) -> Result<Arc<Agent>, HubError> {
        self.host(name, preset, trainer, episodes, evaluations)
    }

    /// Registers a new agent under a fresh id, records it, checkpoints it.
    fn host(
        &self,
        name: Option<String>,
        preset: Option<String>,
        trainer: Trainer,
        episodes: Vec<crate::rl::EpisodeReport>,
        evaluations: Vec<crate::rl::EvaluationReport>,
    ) -> Result<Arc<Agent>, HubError> {
        if self.inner.shutdown.load(Ordering::Acquire) {
            return Err(HubError::ShuttingDown);
        }
        let mut agents = self.inner.agents.write().expect("agents lock");
        if agents.len() >= self.inner.options.max_agents {
            return Err(HubError::TooManyAgents(self.inner.options.max_agents));
        }
        let id = loop {
            let n: u32 = self.inner.ids.lock().expect("ids lock").random();
            let id = format!("{n:08x}");
            if !agents.iter().any(|a| a.id == id) {
                break id;
            }
        };
        let status = if trainer.episodes() == 0 {
            Status::Created
        } else {
            Status::Finished
        };
        let created_at = agent::unix_time();
        let agent = Arc::new(Agent::restored(
            id,
            name,
            preset,
            created_at,
            trainer,
            status,
            None,
            None,
            episodes,
            evaluations,
        ));
        agents.push(agent.clone());
        drop(agents);
        if let Some(recorder) = &self.inner.recorder {
            recorder.agent_created(
                &agent.id,
                agent.name.as_deref(),
                agent.preset.as_deref(),
                &agent.config,
                agent.created_at,
            );
            let history = agent.history.lock().expect("history lock");
            history
                .episodes
                .iter()
                .for_each(|e| recorder.episode(&agent.id, e));
            history
                .evaluations
                .iter()
                .for_each(|e| recorder.evaluation(&agent.id, e));
        }
        worker::save_checkpoint_of_parked(&self.inner, &agent, None);
        worker::set_status(&self.inner, &agent, status, None);
        Ok(agent)
    }

    /// Hosts an agent read back from the store. Its trainer continues from the stored checkpoint;
    /// history past the checkpoint is dropped (a resumed run produces it again). An agent that was
    /// queued, training or paused comes back `paused`, with the rest of its training request.
    pub fn restore(&self, stored: crate::store::StoredAgent) -> Result<Arc<Agent>, String> {
        let crate::store::StoredAgent {
            id,
            name,
            preset,
            config,
            status,
            reason,
            created_at,
            checkpoint,
            mut episodes,
            mut evaluations,
        } = stored;
        let (trainer, job) = match checkpoint {
            Some((_, _, job, data)) => {
                let checkpoint = serde_json::from_slice(&data)
                    .map_err(|e| format!("agent {id}: checkpoint: {e}"))?;
                (
                    Trainer::from_checkpoint(checkpoint).map_err(|e| format!("agent {id}: {e}"))?,
                    job,
                )
            }
            None => (
                Trainer::new(config).map_err(|e| format!("agent {id}: {e}"))?,
                None,
            ),
        };
        let at = trainer.episodes();
        episodes.retain(|e| e.episode <= at);
        evaluations.retain(|e| e.after_episode <= at);
        if let Some(recorder) = &self.inner.recorder {
            recorder.truncate(&id, at);
        }
        let (status, reason, job) = match status {
            Status::Queued | Status::Training | Status::Paused => match job {
                Some(job) => (
                    Status::Paused,
                    Some("interrupted by a restart; resume to continue".to_string()),
                    Some(job),
                ),
                None => (Status::Finished, None, None),
            },
            other => (other, reason, None),
        };
        let agent = Arc::new(Agent::restored(
            id,
            name,
            preset,
            created_at,
            trainer,
            status,
            reason,
            job,
            episodes,
            evaluations,
        ));
        self.inner
            .agents
            .write()
            .expect("agents lock")
            .push(agent.clone());
        let state = agent.state();
        if let Some(recorder) = &self.inner.recorder {
            recorder.status(
                &agent.id,
                state.status,
                state.reason.as_deref(),
                state.job.as_ref(),
                state.episodes,
                state.steps,
            );
        }
        Ok(agent)
    }

    /// Number of agents.
    pub fn len(&self) -> usize {
        self.inner.agents.read().expect("agents lock").len()
    }

    /// Whether no agent is hosted.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Every agent, in creation order.
    pub fn list(&self) -> Vec<Arc<Agent>> {
        self.inner.agents.read().expect("agents lock").clone()
    }

    /// One agent.
    pub fn get(&self, id: &str) -> Result<Arc<Agent>, HubError> {
        self.inner
            .agents
            .read()
            .expect("agents lock")
            .iter()
            .find(|a| a.id == id)
            .cloned()
            .ok_or_else(|| HubError::NotFound(id.to_string()))
    }

    /// Removes an agent, stopping its training first.
    pub fn delete(&self, id: &str) -> Result<(), HubError> {
        let agent = self.get(id)?;
        agent.control.set(Command::Stop);
        self.inner.slots.wake();
        self.inner
            .agents
            .write()
            .expect("agents lock")
            .retain(|a| a.id != id);
        if let Some(recorder) = &self.inner.recorder {
            recorder.deleted(id);
        }
        Ok(())
    }

    /// Starts a training request: the agent becomes `queued`, then `training` when a slot frees.
    pub fn train(&self, id: &str, job: TrainRequest) -> Result<(), HubError> {
        match (job.episodes, job.steps) {
            (Some(0), _) | (_, Some(0)) => {
                return Err(HubError::InvalidRequest(
                    "episodes and steps must be at least 1".into(),
                ));
            }
            (None, None) => {
                return Err(HubError::InvalidRequest("give episodes or steps".into()));
            }
            (Some(_), Some(_)) => {
                return Err(HubError::InvalidRequest(
                    "give episodes or steps, not both".into(),
                ));
            }
            (Some(n), None) | (None, Some(n)) if n > 100_000_000 => {
                return Err(HubError::InvalidRequest(
                    "at most 100000000 episodes or steps".into(),
                ));
            }
            _ => {}
        }
        if !(1..=1000).contains(&job.eval_episodes) {
            return Err(HubError::InvalidRequest(
                "eval_episodes must be in 1..=1000".into(),
            ));
        }
        if self.inner.shutdown.load(Ordering::Acquire) {
            return Err(HubError::ShuttingDown);
        }
        let agent = self.get(id)?;
        {
            let mut state = agent.state.lock().expect("agent state lock");
            if !matches!(
                state.status,
                Status::Created | Status::Finished | Status::Stopped
            ) {
                return Err(HubError::Conflict(format!(
                    "agent {id} is {}; training can start from created, finished or stopped",
                    state.status.name()
                )));
            }
            state.status = Status::Queued;
            state.job = Some(job.clone());
        }
        self.start_worker(agent, job)
    }

    /// Queues `agent` (whose trainer no worker holds) and starts its worker thread.
    fn start_worker(&self, agent: Arc<Agent>, job: TrainRequest) -> Result<(), HubError> {
        agent.control.set(Command::Run);
        worker::set_status(&self.inner, &agent, Status::Queued, None);
        let inner = self.inner.clone();
        let handle = std::thread::Builder::new()
            .name(format!("train-{}", agent.id))
            .spawn(move || worker::run(inner, agent, job))
            .map_err(|e| HubError::Conflict(format!("cannot start a worker: {e}")))?;
        let mut workers = self.inner.workers.lock().expect("workers lock");
        workers.retain(|h| !h.is_finished());
        workers.push(handle);
        Ok(())
    }

    /// Pauses a training agent at its next step boundary.
    pub fn pause(&self, id: &str) -> Result<(), HubError> {
        self.command(
            id,
            Command::Pause,
            &[Status::Training, Status::Queued],
            "pause",
        )
    }

    /// Resumes a paused agent: its worker continues, or, for an agent restored paused after a restart,
    /// a new worker takes up the rest of its training request.
    pub fn resume(&self, id: &str) -> Result<(), HubError> {
        let agent = self.get(id)?;
        let parked_job = {
            let mut state = agent.state.lock().expect("agent state lock");
            let parked = state.status == Status::Paused
                && agent.trainer.lock().expect("trainer lock").is_some();
            match (parked, state.job.clone()) {
                (true, Some(job)) => {
                    state.status = Status::Queued;
                    Some(job)
                }
                _ => None,
            }
        };
        match parked_job {
            Some(job) => self.start_worker(agent, job),
            None => self.command(id, Command::Run, &[Status::Paused], "resume"),
        }
    }

    /// Stops a queued, training or paused agent.
    pub fn stop(&self, id: &str) -> Result<(), HubError> {
        self.command(
            id,
            Command::Stop,
            &[Status::Queued, Status::Training, Status::Paused],
            "stop",
        )?;
        self.inner.slots.wake();
        Ok(())
    }

    fn command(
        &self,
        id: &str,
        command: Command,
        allowed: &[Status],
        verb: &str,
    ) -> Result<(), HubError> {
        let agent = self.get(id)?;
        let state = agent.state.lock().expect("agent state lock");
        if !allowed.contains(&state.status) {
            return Err(HubError::Conflict(format!(
                "cannot {verb} agent {id}: it is {}",
                state.status.name()
            )));
        }
        drop(state);
        agent.control.set(command);
        Ok(())
    }

    /// Asks every worker to stop at its next step boundary, marks their agents paused, and waits for
    /// the threads to finish.
    pub fn shutdown(&self) {
        self.inner.shutdown.store(true, Ordering::Release);
        self.inner.slots.wake();
        for agent in self.list() {
            agent.control.set(agent.control.get());
        }
        let handles: Vec<JoinHandle<()>> =
            std::mem::take(&mut *self.inner.workers.lock().expect("workers lock"));
        for handle in handles {
            let _ = handle.join();
        }
        if let Some(recorder) = &self.inner.recorder {
            recorder.flush();
        }
    }
}
