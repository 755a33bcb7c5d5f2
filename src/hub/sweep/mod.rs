//! Sweeps: settings × seeds as one job on the hub's worker slots. Each trial runs as an ordinary agent
//! (tagged with the sweep), so the stream, the dashboard and persistence work for it unchanged. A
//! scheduler thread per sweep keeps at most `workers` trials in flight, turns each finished trial into
//! a [`TrialResult`] (removing its agent unless the spec keeps agents), and announces
//! `sweep_progress` and `sweep_finished` on the bus. A sweep survives a restart: finished trials keep
//! their results, interrupted ones resume, pending ones start.

mod cluster;
pub mod plan;
pub mod plan_dir;
pub mod record;
pub mod slurm;
pub mod spec;
pub mod table;

use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::Duration;

use serde::Serialize;

pub use record::{ClusterJob, SweepRecord, SweepStatus, SweepTag, TrialState};
pub use spec::{Executor, Expansion, SpecError, SweepSpec, Trial, Values};
pub use table::{Row, Table, TrialOutcome, TrialResult};

use super::lifecycle::Status;
use super::repository::Record;
use super::{Agent, AgentName, Hub, HubError};
use crate::timestamp::Timestamp;

/// A sweep's progress counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Progress {
    /// Trials in the sweep.
    pub total: usize,
    /// Trials with a result.
    pub done: usize,
    /// Trials whose agent is queued, training or paused, or queued or running on the cluster.
    pub running: usize,
    /// Trials not started.
    pub pending: usize,
    /// Trials that failed.
    pub failed: usize,
}

struct SweepState {
    status: SweepStatus,
    /// A cancel was asked for; the scheduler stops the trials and then sets `Cancelled`.
    cancelling: bool,
    trials: Vec<TrialState>,
    /// Its plan directory and job, for a sweep run on a cluster.
    cluster: Option<ClusterJob>,
}

/// A hosted sweep.
pub struct Sweep {
    id: String,
    spec: SweepSpec,
    expansion: Expansion,
    created_at: Timestamp,
    state: Mutex<SweepState>,
    /// Notified whenever a trial ends or the status changes.
    changed: Condvar,
}

impl Sweep {
    /// Its id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The spec as given.
    pub fn spec(&self) -> &SweepSpec {
        &self.spec
    }

    /// Its settings and trials.
    pub fn expansion(&self) -> &Expansion {
        &self.expansion
    }

    /// When it was created.
    pub fn created_at(&self) -> Timestamp {
        self.created_at
    }

    /// Its status.
    pub fn status(&self) -> SweepStatus {
        self.lock().status
    }

    /// `Cancelled` while an accepted cancel has not been carried out yet (the scheduler is stopping
    /// the trials), beside the status observed; `None` otherwise.
    pub fn requested_status(&self) -> Option<SweepStatus> {
        let state = self.lock();
        (state.cancelling && state.status == SweepStatus::Running).then_some(SweepStatus::Cancelled)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, SweepState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Its plan directory and job, for a sweep run on a cluster.
    pub fn cluster(&self) -> Option<ClusterJob> {
        self.lock().cluster.clone()
    }

    /// Every trial's state, by index.
    pub fn trials(&self) -> Vec<TrialState> {
        self.lock().trials.clone()
    }

    /// The results of every trial that ended.
    pub fn results(&self) -> Vec<TrialResult> {
        self.lock()
            .trials
            .iter()
            .filter_map(|t| match t {
                TrialState::Done { result } => Some(result.clone()),
                _ => None,
            })
            .collect()
    }

    /// Progress counters.
    pub fn progress(&self) -> Progress {
        progress_of(&self.lock().trials)
    }

    /// The results table so far.
    pub fn table(&self) -> Table {
        table::table(
            &self.expansion.settings,
            self.spec.seeds.len(),
            &self.results(),
        )
    }

    /// Blocks until more than `done` trials have results or the sweep is no longer running, or
    /// `timeout` passes; returns the progress then.
    pub fn wait_past(&self, done: usize, timeout: Duration) -> Progress {
        let guard = self.lock();
        let (guard, _) = self
            .changed
            .wait_timeout_while(guard, timeout, |s| {
                s.status == SweepStatus::Running && progress_of(&s.trials).done <= done
            })
            .unwrap_or_else(PoisonError::into_inner);
        progress_of(&guard.trials)
    }
}

fn progress_of(trials: &[TrialState]) -> Progress {
    let mut p = Progress {
        total: trials.len(),
        done: 0,
        running: 0,
        pending: 0,
        failed: 0,
    };
    for t in trials {
        match t {
            TrialState::Pending => p.pending += 1,
            TrialState::Running { .. } | TrialState::Submitted { .. } => p.running += 1,
            TrialState::Done { result } => {
                p.done += 1;
                p.failed += usize::from(result.outcome == TrialOutcome::Failed);
            }
            TrialState::Cancelled => {}
        }
    }
    p
}

#[derive(Serialize)]
struct ProgressEvent<'a> {
    sweep: &'a str,
    #[serde(flatten)]
    progress: Progress,
    trial: &'a TrialResult,
    best: Option<usize>,
}

#[derive(Serialize)]
struct FinishedEvent<'a> {
    sweep: &'a str,
    status: SweepStatus,
    #[serde(flatten)]
    progress: Progress,
    best: Option<usize>,
}

impl Hub {
    /// Starts a sweep: checks and expands the spec (nothing runs if any part is wrong), records it and
    /// starts its scheduler. Expansion builds and checks every trial's configuration: call it off the
    /// async runtime.
    pub fn start_sweep(&self, spec: SweepSpec) -> Result<Arc<Sweep>, SweepError> {
        if self.inner.shutting_down() {
            return Err(SweepError::Hub(HubError::ShuttingDown));
        }
        let expansion = spec.expand()?;
        if spec.executor == Executor::Slurm {
            if spec.keep_agents {
                return Err(SweepError::Executor(
                    "keep_agents is not supported with executor \"slurm\": each finished trial's \
                     agent is in the plan directory's agents/ folder (`clausal sweep collect DIR \
                     --server URL` imports them)"
                        .into(),
                ));
            }
            self.check_cluster()?;
        }
        let id = {
            let sweeps = self
                .inner
                .sweeps
                .read()
                .unwrap_or_else(PoisonError::into_inner);
            let agents = self
                .inner
                .agents
                .read()
                .unwrap_or_else(PoisonError::into_inner);
            loop {
                let id = format!("s{}", self.fresh_id(&agents));
                if !sweeps.iter().any(|s| s.id == id) {
                    break id;
                }
            }
        };
        let trials = vec![TrialState::Pending; expansion.trials.len()];
        let sweep = Arc::new(Sweep {
            id,
            spec,
            expansion,
            created_at: Timestamp::now(),
            state: Mutex::new(SweepState {
                status: SweepStatus::Running,
                cancelling: false,
                trials,
                cluster: None,
            }),
            changed: Condvar::new(),
        });
        self.inner.recorder.record(Record::SweepCreated {
            id: sweep.id.clone(),
            spec: Box::new(sweep.spec.clone()),
            created_at: sweep.created_at,
        });
        if sweep.spec.executor == Executor::Slurm
            && let Err(e) = self.submit_to_cluster(&sweep)
        {
            // Nothing is left of a sweep the cluster refused.
            self.inner.recorder.record(Record::SweepDeleted {
                id: sweep.id.clone(),
            });
            if let Some(dir) = self.cluster_plan_dir(&sweep.id) {
                let _ = std::fs::remove_dir_all(dir);
            }
            return Err(e);
        }
        self.host_sweep(sweep.clone());
        Ok(sweep)
    }

    fn host_sweep(&self, sweep: Arc<Sweep>) {
        self.inner
            .sweeps
            .write()
            .unwrap_or_else(PoisonError::into_inner)
            .push(sweep.clone());
        if sweep.status() == SweepStatus::Running {
            let hub = self.clone();
            let handle = std::thread::Builder::new()
                .name(format!("sweep-{}", sweep.id))
                .spawn(move || match sweep.spec.executor {
                    Executor::Local => hub.schedule(&sweep),
                    Executor::Slurm => hub.schedule_on_cluster(&sweep),
                });
            match handle {
                Ok(handle) => self
                    .inner
                    .workers
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .push(handle),
                Err(e) => tracing::error!(error = %e, "cannot start a sweep scheduler"),
            }
        }
    }

    /// Hosts a stored sweep again; its scheduler resumes interrupted trials and starts pending ones.
    pub(super) fn restore_sweep(&self, record: SweepRecord) -> Result<(), SpecError> {
        let expansion = record.spec.expand()?;
        let mut trials = vec![TrialState::Pending; expansion.trials.len()];
        for (index, state) in record.trials {
            if let Some(slot) = trials.get_mut(index) {
                *slot = state;
            }
        }
        let sweep = Arc::new(Sweep {
            id: record.id,
            spec: record.spec,
            expansion,
            created_at: record.created_at,
            state: Mutex::new(SweepState {
                status: record.status,
                cancelling: false,
                trials,
                cluster: record.cluster,
            }),
            changed: Condvar::new(),
        });
        self.host_sweep(sweep);
        Ok(())
    }

    /// Every sweep, in creation order.
    pub fn sweeps(&self) -> Vec<Arc<Sweep>> {
        self.inner
            .sweeps
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// One sweep.
    pub fn sweep(&self, id: &str) -> Result<Arc<Sweep>, SweepError> {
        self.inner
            .sweeps
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .iter()
            .find(|s| s.id == id)
            .cloned()
            .ok_or_else(|| SweepError::NotFound(id.to_string()))
    }

    /// Cancels a running sweep: its scheduler stops the running trials, marks the unfinished ones
    /// cancelled and then the sweep `cancelled`.
    pub fn cancel_sweep(&self, id: &str) -> Result<Arc<Sweep>, SweepError> {
        let sweep = self.sweep(id)?;
        {
            let mut state = sweep.lock();
            if state.status != SweepStatus::Running {
                return Err(SweepError::NotRunning(id.to_string()));
            }
            state.cancelling = true;
        }
        sweep.changed.notify_all();
        self.inner.notify_changes();
        Ok(sweep)
    }

    /// Removes a sweep (cancelling it first) with every trial agent it still has.
    pub fn delete_sweep(&self, id: &str) -> Result<(), SweepError> {
        let sweep = self.sweep(id)?;
        let _ = self.cancel_sweep(id);
        self.inner
            .sweeps
            .write()
            .unwrap_or_else(PoisonError::into_inner)
            .retain(|s| s.id != id);
        for agent in self.list() {
            if agent.sweep().is_some_and(|t| t.sweep == sweep.id) {
                let _ = self.delete(agent.id());
            }
        }
        self.inner
            .recorder
            .record(Record::SweepDeleted { id: id.to_string() });
        Ok(())
    }

    /// The scheduler of one sweep: runs on its own thread until the sweep ends or the hub shuts down.
    fn schedule(&self, sweep: &Arc<Sweep>) {
        let limit = self.options().workers.max(1);
        let mut seen = self.inner.changes();
        loop {
            if self.inner.shutting_down() {
                return;
            }
            self.harvest(sweep);
            if sweep.lock().cancelling {
                self.stop_trials(sweep);
                self.finish_sweep(sweep, SweepStatus::Cancelled);
                return;
            }
            let progress = sweep.progress();
            if progress.pending == 0 && progress.running == 0 {
                self.finish_sweep(sweep, SweepStatus::Finished);
                return;
            }
            if progress.running < limit && progress.pending > 0 {
                self.launch_next(sweep);
                continue;
            }
            seen = self.inner.wait_for_changes(seen, Duration::from_secs(1));
        }
    }

    /// Turns every running trial whose agent ended into a result, and resumes trials a restart parked.
    fn harvest(&self, sweep: &Sweep) {
        let running: Vec<(usize, String)> = sweep
            .lock()
            .trials
            .iter()
            .enumerate()
            .filter_map(|(i, t)| match t {
                TrialState::Running { agent } => Some((i, agent.clone())),
                _ => None,
            })
            .collect();
        for (index, id) in running {
            let Ok(agent) = self.get(&id) else {
                // Its agent is gone (deleted by hand): run the trial again.
                self.set_trial(sweep, index, TrialState::Pending);
                continue;
            };
            let state = agent.state();
            if state.status == Status::Paused
                && state.job.is_some()
                && sweep.status() == SweepStatus::Running
            {
                // Parked by a restart or by hand: continue it.
                let _ = self.resume(&id);
                continue;
            }
            let Some(result) = result_of(&agent, &sweep.expansion.trials[index]) else {
                continue;
            };
            if !sweep.spec.keep_agents {
                let _ = self.delete(&id);
            }
            self.trial_done(sweep, index, result);
        }
    }

    /// Records a trial's result and announces it as `sweep_progress`.
    fn trial_done(&self, sweep: &Sweep, index: usize, result: TrialResult) {
        self.set_trial(
            sweep,
            index,
            TrialState::Done {
                result: result.clone(),
            },
        );
        self.inner.bus.publish_detached(
            "sweep_progress",
            &ProgressEvent {
                sweep: &sweep.id,
                progress: sweep.progress(),
                trial: &result,
                best: sweep.table().best,
            },
        );
    }

    /// Creates and queues the next pending trial's agent.
    fn launch_next(&self, sweep: &Sweep) {
        let Some(index) = sweep
            .lock()
            .trials
            .iter()
            .position(|t| *t == TrialState::Pending)
        else {
            return;
        };
        let trial = &sweep.expansion.trials[index];
        let suffix = format!(" trial {index}");
        let room = AgentName::MAX_CHARS.saturating_sub(suffix.chars().count());
        let label: String = sweep.spec.name.chars().take(room).collect::<String>() + &suffix;
        let tag = SweepTag {
            sweep: sweep.id.clone(),
            trial: index,
        };
        let started = self
            .create_tagged(
                AgentName::parse(label).ok(),
                sweep.spec.base.preset.clone(),
                Some(tag),
                trial.config.clone(),
            )
            .and_then(|agent| {
                self.train(agent.id(), sweep.expansion.request)
                    .map(|()| agent.id().to_string())
            });
        match started {
            Ok(agent) => self.set_trial(sweep, index, TrialState::Running { agent }),
            // The trial starts again after the restart.
            Err(HubError::ShuttingDown) => {}
            Err(HubError::TooManyAgents(_)) => {
                // Wait for room: a trial or another agent must end first.
                let seen = self.inner.changes();
                self.inner.wait_for_changes(seen, Duration::from_secs(1));
            }
            Err(e) => {
                let result = TrialResult::failed(trial, e.to_string());
                self.set_trial(sweep, index, TrialState::Done { result });
            }
        }
    }

    /// Stops every running trial of a cancelled sweep and marks the unfinished ones cancelled.
    fn stop_trials(&self, sweep: &Sweep) {
        let trials = sweep.trials();
        for (index, state) in trials.into_iter().enumerate() {
            match state {
                TrialState::Running { agent } => {
                    let _ = self.stop(&agent);
                    if !sweep.spec.keep_agents {
                        let _ = self.delete(&agent);
                    }
                    self.set_trial(sweep, index, TrialState::Cancelled);
                }
                TrialState::Pending => self.set_trial(sweep, index, TrialState::Cancelled),
                _ => {}
            }
        }
    }

    fn set_trial(&self, sweep: &Sweep, index: usize, state: TrialState) {
        self.inner.recorder.record(Record::SweepTrial {
            id: sweep.id.clone(),
            index,
            state: state.clone(),
        });
        sweep.lock().trials[index] = state;
        sweep.changed.notify_all();
    }

    fn finish_sweep(&self, sweep: &Sweep, status: SweepStatus) {
        sweep.lock().status = status;
        sweep.changed.notify_all();
        self.inner.recorder.record(Record::SweepStatus {
            id: sweep.id.clone(),
            status,
        });
        self.inner.bus.publish_detached(
            "sweep_finished",
            &FinishedEvent {
                sweep: &sweep.id,
                status,
                progress: sweep.progress(),
                best: sweep.table().best,
            },
        );
    }
}

/// The result of a trial whose agent ended its job (`None` while it is still queued, training or
/// paused).
pub fn result_of(agent: &Agent, trial: &Trial) -> Option<TrialResult> {
    let state = agent.state();
    let outcome = match state.status {
        Status::Finished => TrialOutcome::Finished,
        Status::Failed | Status::Stopped => TrialOutcome::Failed,
        _ => return None,
    };
    Some(TrialResult {
        index: trial.index,
        setting: trial.setting,
        seed: trial.seed,
        outcome,
        reason: match state.status {
            Status::Stopped => Some("stopped".into()),
            _ => state.reason.map(|r| r.message),
        },
        evaluation: (outcome == TrialOutcome::Finished)
            .then(|| state.last_evaluation.clone())
            .flatten(),
        episodes: state.episodes,
        steps: state.steps,
        wall_s: state.train_s,
        training_win_rate: agent.read_history(|h| {
            h.episodes.iter().filter(|e| e.win).count() as f64 / h.episodes.len().max(1) as f64
        }),
        curve: agent.read_history(|h| table::curve(&h.episodes)),
    })
}

/// Why a sweep operation was refused.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spec is wrong.
    #[error("{0}")]
    Spec(#[from] SpecError),
    /// No sweep has this id.
    #[error("no sweep with id {0:?}")]
    NotFound(String),
    /// The sweep already ended.
    #[error("sweep {0} is not running")]
    NotRunning(String),
    /// The hub refused.
    #[error("{0}")]
    Hub(#[from] HubError),
    /// The spec's executor cannot run here.
    #[error("{0}")]
    Executor(String),
}
