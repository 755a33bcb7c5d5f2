//! The worker loop, the one place agents are trained, for `clausal serve` and `clausal train` alike:
//! wait for a slot, take the parked trainer, step it until the job's budget is spent or a command ends
//! it, publish and record episodes, evaluations (those `selection.eval_share` affords), clause
//! summaries, snapshots and checkpoints, then park the trainer again, distil the served policy when
//! `selection.distill` asks (a job that spent its budget), and report how the job ended. Commands
//! take effect at the next step boundary.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use super::HubInner;
use super::agent::{Agent, AgentState, SavedCheckpoint, Snapshot};
use super::job::Job;
use super::lifecycle::{Command, Trigger};
use super::reason::{Reason, ReasonCode};
use super::repository::Record;
use crate::rl::interpret::{ClauseOrder, ClauseReport, clause_report};
use crate::rl::{EvaluationReport, Trainer};

/// Shortest time between two policy snapshots while training (one is always published at the end).
const SNAPSHOT_PERIOD: std::time::Duration = std::time::Duration::from_millis(100);
/// Episodes between clause-summary events.
const CLAUSES_EVERY: u64 = 5;
/// Shortest time between two clause-summary events (summaries scan every clause).
const CLAUSES_PERIOD: std::time::Duration = std::time::Duration::from_secs(1);
/// Top clauses per action in a clause-summary event.
const CLAUSES_IN_EVENT: usize = 5;

#[derive(Serialize)]
struct StatusEvent<'a> {
    status: super::Status,
    /// The lifecycle commands the status allows.
    allowed: Vec<&'static str>,
    reason: Option<&'a str>,
    reason_code: Option<ReasonCode>,
    episodes: u64,
    steps: u64,
}

/// The record of an agent's status, counters and job.
pub(super) fn status_record(agent: &Agent, state: &AgentState) -> Record {
    Record::Status {
        id: agent.id().to_string(),
        status: state.status,
        reason: state.reason.clone(),
        job: state.job,
        episodes: state.episodes,
        steps: state.steps,
    }
}

/// Records and announces an agent's state after a status change.
pub(super) fn announce(hub: &HubInner, agent: &Agent, state: &AgentState) {
    hub.notify_changes();
    hub.recorder.record(status_record(agent, state));
    hub.bus.publish(
        agent.id(),
        "status",
        &StatusEvent {
            status: state.status,
            allowed: state.status.allowed_commands(),
            reason: state.reason.as_ref().map(|r| r.message.as_str()),
            reason_code: state.reason.as_ref().map(|r| r.code),
            episodes: state.episodes,
            steps: state.steps,
        },
    );
}

/// A worker's report: applies the trigger and announces the new state.
fn report(hub: &HubInner, agent: &Agent, trigger: Trigger, reason: Option<Reason>) {
    match agent.apply(trigger, reason, None) {
        Ok((_, state)) => announce(hub, agent, &state),
        Err(refusal) => tracing::error!(agent = agent.id(), %refusal, "worker report refused"),
    }
}

/// Serializes the trainer, keeps it as the agent's latest checkpoint, and hands it to the recorder
/// with the job it continues (`None` when the job is over).
pub(super) fn save_checkpoint(hub: &HubInner, agent: &Agent, trainer: &Trainer, job: Option<&Job>) {
    let checkpoint = trainer.checkpoint(hub.options.checkpoint_replay);
    let data = Arc::new(checkpoint.to_bytes());
    agent.keep_checkpoint(SavedCheckpoint {
        episodes: trainer.episodes(),
        data: data.clone(),
    });
    hub.recorder.record(Record::Checkpoint {
        id: agent.id().to_string(),
        episodes: trainer.episodes(),
        steps: trainer.steps(),
        job: job.cloned(),
        data,
    });
}

/// How a job's stepping ended.
enum Ending {
    Finished,
    /// An evaluation reached the solved threshold and the agent stops when solved.
    Solved,
    Stopped,
    Paused,
    Interrupted,
    /// The environment failed (a remote client left or stopped answering): paused, with why.
    EnvironmentLost(String),
}

/// Runs the job of a queued agent on the calling thread.
pub(super) fn run(hub: Arc<HubInner>, agent: Arc<Agent>) {
    let Some(job) = agent.state().job else {
        let reason = Reason::new(ReasonCode::Internal, "no job");
        report(&hub, &agent, Trigger::Crashed, Some(reason));
        return;
    };
    let Some(_permit) = hub
        .slots
        .acquire(|| agent.command() != Command::Run || hub.shutting_down())
    else {
        let (trigger, reason) = if hub.shutting_down() {
            (
                Trigger::Interrupted,
                Some(Reason::new(
                    ReasonCode::ServerShutdown,
                    "server shut down while queued",
                )),
            )
        } else if agent.command() == Command::Stop {
            (Trigger::Halted, None)
        } else {
            (Trigger::Parked, None)
        };
        report(&hub, &agent, trigger, reason);
        return;
    };
    let Some(mut trainer) = agent.take_trainer() else {
        report(
            &hub,
            &agent,
            Trigger::Crashed,
            Some(Reason::new(ReasonCode::Internal, "trainer missing")),
        );
        return;
    };
    report(&hub, &agent, Trigger::SlotAcquired, None);
    let clock = TrainingClock {
        before: agent.state().train_s,
        started: Instant::now(),
    };
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let ending = train(&hub, &agent, &mut trainer, &job, &clock);
        (ending, trainer)
    }));
    match outcome {
        Ok((ending, trainer)) => {
            let continues = matches!(
                ending,
                Ending::Paused | Ending::Interrupted | Ending::EnvironmentLost(_)
            );
            save_checkpoint(&hub, &agent, &trainer, continues.then_some(&job));
            agent.publish_snapshot(Snapshot::of(&trainer));
            agent.park_trainer(trainer, clock.seconds());
            if matches!(ending, Ending::Finished | Ending::Solved) {
                let cancelled = || hub.shutting_down() || agent.command() != Command::Run;
                super::compact::distil_after_training(&hub, &agent, &cancelled);
            }
            let (trigger, reason) = match ending {
                Ending::Finished => (Trigger::BudgetSpent, None),
                Ending::Solved => (
                    Trigger::BudgetSpent,
                    Some(Reason::new(
                        ReasonCode::Solved,
                        "solved: an evaluation reached the threshold (stop_when_solved)",
                    )),
                ),
                Ending::Stopped => (Trigger::Halted, None),
                Ending::Paused => (Trigger::Parked, None),
                Ending::Interrupted => (
                    Trigger::Interrupted,
                    Some(Reason::new(
                        ReasonCode::ServerShutdown,
                        "server shut down during training",
                    )),
                ),
                Ending::EnvironmentLost(why) => (
                    Trigger::Parked,
                    Some(Reason::new(
                        ReasonCode::EnvironmentLost,
                        format!(
                            "environment lost: {why}; the unfinished episode was dropped; connect \
                             a client and resume to continue"
                        ),
                    )),
                ),
            };
            report(&hub, &agent, trigger, reason);
        }
        Err(panic) => {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            report(
                &hub,
                &agent,
                Trigger::Crashed,
                Some(Reason::new(
                    ReasonCode::TrainingPanicked,
                    format!("training panicked: {message}"),
                )),
            );
        }
    }
}

/// Seconds a job has trained: before this worker, plus since it started.
struct TrainingClock {
    before: f64,
    started: Instant,
}

impl TrainingClock {
    fn seconds(&self) -> f64 {
        self.before + self.started.elapsed().as_secs_f64()
    }
}

/// Steps `trainer` until the job's budget is spent or a command or the shutdown ends it.
fn train(
    hub: &HubInner,
    agent: &Agent,
    trainer: &mut Trainer,
    job: &Job,
    clock: &TrainingClock,
) -> Ending {
    trainer.begin_job();
    let start_steps = trainer.steps();
    let started = clock.started;
    let mut last_snapshot = Instant::now();
    let mut last_clauses: Option<Instant> = None;
    let mut last_checkpoint = Instant::now();
    let mut evaluation_owed = false;
    loop {
        // The episodes a vector step ended are all recorded before anything ends the job.
        let between_steps = !trainer.has_pending_episodes();
        if between_steps && hub.shutting_down() {
            return Ending::Interrupted;
        }
        match agent.command() {
            Command::Stop if between_steps => return Ending::Stopped,
            Command::Pause if between_steps => return Ending::Paused,
            _ => {}
        }
        if between_steps && job.spent(trainer.episodes(), trainer.steps()) {
            if !trainer.evaluation_affordable() {
                return Ending::Finished;
            }
            return match evaluate(hub, agent, trainer, job) {
                Ok(_) => Ending::Finished,
                Err(lost) => lost,
            };
        }
        let report = match trainer.step() {
            Ok(Some(report)) => report,
            Ok(None) => continue,
            Err(e) => return Ending::EnvironmentLost(e.to_string()),
        };
        hub.count_steps(u64::from(report.steps));
        let rate =
            (report.total_steps - start_steps) as f64 / started.elapsed().as_secs_f64().max(1e-9);
        agent.record_episode(&report, rate, clock.seconds());
        hub.bus.publish(agent.id(), "episode", &report);
        hub.recorder.record(Record::Episode {
            id: agent.id().to_string(),
            report: report.clone(),
        });
        // Copying a large machine costs more than a short episode: publish at most every SNAPSHOT_PERIOD
        // (and never while a kept best policy is served: it changes only with evaluations).
        if last_snapshot.elapsed() >= SNAPSHOT_PERIOD && trainer.best().is_none() {
            agent.publish_snapshot(Snapshot::of(trainer));
            last_snapshot = Instant::now();
        }
        let clauses_due = last_clauses.is_none_or(|t: Instant| t.elapsed() >= CLAUSES_PERIOD);
        if report.episode.is_multiple_of(CLAUSES_EVERY) && clauses_due {
            last_clauses = Some(Instant::now());
            publish_clauses(hub, agent, report.episode);
        }
        // An evaluation due at an episode a vector step ended waits until that step's episodes are
        // all recorded (with one environment there is never a wait).
        evaluation_owed |= job.evaluation_due(report.episode);
        if evaluation_owed && !trainer.has_pending_episodes() {
            evaluation_owed = false;
            if !job.spent(trainer.episodes(), trainer.steps()) && trainer.evaluation_affordable() {
                match evaluate(hub, agent, trainer, job) {
                    Ok(true) => return Ending::Solved,
                    Ok(false) => {}
                    Err(lost) => return lost,
                }
            }
        }
        let periodic = report
            .episode
            .is_multiple_of(hub.options.checkpoint_every.max(1))
            && last_checkpoint.elapsed() >= hub.options.checkpoint_interval
            && !trainer.has_pending_episodes();
        if periodic {
            save_checkpoint(hub, agent, trainer, Some(job));
            last_checkpoint = Instant::now();
        }
    }
}

/// Evaluates the trainer's policy and acts on it (see [`after_evaluation`]); returns whether the job
/// should end as solved, or the ending when the environment failed.
fn evaluate(
    hub: &HubInner,
    agent: &Agent,
    trainer: &mut Trainer,
    job: &Job,
) -> Result<bool, Ending> {
    let lost = |e: crate::env::EnvError| Ending::EnvironmentLost(e.to_string());
    let evaluation = trainer.evaluate(job.request.eval_episodes).map_err(lost)?;
    after_evaluation(hub, agent, trainer, &evaluation).map_err(lost)
}

/// Publishes the top clauses of the agent's latest snapshot.
fn publish_clauses(hub: &HubInner, agent: &Agent, episode: u64) {
    let snapshot = agent.snapshot();
    let Some(clauses) = clause_report(
        &snapshot.approximator,
        agent.spec(),
        None,
        CLAUSES_IN_EVENT,
        ClauseOrder::Weight,
        &snapshot.recent,
    ) else {
        return;
    };
    #[derive(Serialize)]
    struct ClausesEvent<'a> {
        episode: u64,
        #[serde(flatten)]
        report: &'a ClauseReport,
    }
    hub.bus.publish(
        agent.id(),
        "clauses",
        &ClausesEvent {
            episode,
            report: &clauses,
        },
    );
}

#[derive(Serialize)]
struct SolvedEvent {
    after_episode: u64,
    total_steps: u64,
    mean_return: f64,
    threshold: f64,
}

/// Records an evaluation and acts on it: a better one becomes the served policy (keep-best), the first
/// one at the solved threshold is announced; returns whether the job should end as solved.
fn after_evaluation(
    hub: &HubInner,
    agent: &Agent,
    trainer: &mut Trainer,
    evaluation: &EvaluationReport,
) -> Result<bool, crate::env::EnvError> {
    let threshold = trainer.solved_threshold();
    let solved = evaluation.mean_return >= threshold;
    let solved_before =
        agent.read_history(|h| h.evaluations.iter().any(|e| e.mean_return >= threshold));
    hub.bus.publish(agent.id(), "evaluation", evaluation);
    hub.recorder.record(Record::Evaluation {
        id: agent.id().to_string(),
        report: evaluation.clone(),
    });
    agent.record_evaluation(evaluation);
    if trainer.consider(evaluation)? {
        agent.record_best(evaluation);
        agent.publish_snapshot(Snapshot::of(trainer));
    }
    if solved && !solved_before {
        hub.bus.publish(
            agent.id(),
            "solved",
            &SolvedEvent {
                after_episode: evaluation.after_episode,
                total_steps: evaluation.total_steps,
                mean_return: evaluation.mean_return,
                threshold,
            },
        );
    }
    Ok(solved && trainer.config().selection.stop_when_solved)
}
