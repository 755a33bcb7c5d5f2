//! The worker thread of one training request: wait for a slot, step the trainer until the budget is
//! spent or a command ends it, and publish episodes, evaluations, clause summaries, snapshots and
//! status changes. Commands take effect at the next step boundary.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Instant;

use serde::Serialize;

use super::HubInner;
use super::agent::{Agent, Command, Snapshot, Status, TrainRequest};
use crate::rl::Trainer;
use crate::rl::interpret::{ClauseOrder, clause_report};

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
    status: Status,
    reason: Option<&'a str>,
    episodes: u64,
    steps: u64,
}

/// Sets an agent's status (and reason) and announces it.
pub(super) fn set_status(hub: &HubInner, agent: &Agent, status: Status, reason: Option<String>) {
    let (episodes, steps, job) = {
        let mut state = agent.state.lock().expect("agent state lock");
        state.status = status;
        state.reason = reason.clone();
        if !matches!(status, Status::Queued | Status::Training | Status::Paused) {
            state.job = None;
        }
        (state.episodes, state.steps, state.job.clone())
    };
    if let Some(recorder) = &hub.recorder {
        recorder.status(
            &agent.id,
            status,
            reason.as_deref(),
            job.as_ref(),
            episodes,
            steps,
        );
    }
    hub.bus.publish(
        &agent.id,
        "status",
        &StatusEvent {
            status,
            reason: reason.as_deref(),
            episodes,
            steps,
        },
    );
}

/// Serializes the trainer, keeps it as the agent's latest checkpoint, and hands it to the store.
fn save_checkpoint(
    hub: &HubInner,
    agent: &Agent,
    trainer: &Trainer,
    job_remaining: Option<&TrainRequest>,
) {
    let checkpoint = trainer.checkpoint(hub.options.checkpoint_replay);
    let data = Arc::new(serde_json::to_vec(&checkpoint).expect("checkpoints serialize"));
    *agent.last_checkpoint.lock().expect("checkpoint lock") = Some(data.clone());
    if let Some(recorder) = &hub.recorder {
        recorder.checkpoint(
            &agent.id,
            trainer.episodes(),
            trainer.steps(),
            job_remaining,
            data,
        );
    }
}

/// Checkpoints an agent whose trainer no worker holds (a new or restored agent).
pub(super) fn save_checkpoint_of_parked(
    hub: &HubInner,
    agent: &Agent,
    job_remaining: Option<&TrainRequest>,
) {
    if let Some(trainer) = agent.trainer.lock().expect("trainer lock").as_ref() {
        save_checkpoint(hub, agent, trainer, job_remaining);
    }
}

/// What is left of `job` after the trainer moved on from `start_episodes`/`start_steps`; `None` when
/// the budget is spent.
fn remaining(
    job: &TrainRequest,
    trainer: &Trainer,
    start_episodes: u64,
    start_steps: u64,
) -> Option<TrainRequest> {
    let left = |budget: Option<u64>, done: u64| budget.map(|b| b.saturating_sub(done));
    let episodes = left(job.episodes, trainer.episodes() - start_episodes);
    let steps = left(job.steps, trainer.steps() - start_steps);
    if episodes == Some(0) || steps == Some(0) {
        return None;
    }
    Some(TrainRequest {
        episodes,
        steps,
        ..job.clone()
    })
}

/// How a training request ended.
enum Ending {
    Finished,
    Stopped,
    Interrupted,
}

/// Runs one training request to its end on the calling thread.
pub(super) fn run(hub: Arc<HubInner>, agent: Arc<Agent>, job: TrainRequest) {
    let cancelled = || agent.control.get() == Command::Stop || hub.shutdown.load(Ordering::Acquire);
    let Some(_permit) = hub.slots.acquire(cancelled) else {
        let interrupted = hub.shutdown.load(Ordering::Acquire);
        set_status(
            &hub,
            &agent,
            if interrupted {
                Status::Paused
            } else {
                Status::Stopped
            },
            interrupted.then(|| "server shut down while queued".to_string()),
        );
        return;
    };
    let Some(mut trainer) = agent.trainer.lock().expect("trainer lock").take() else {
        set_status(&hub, &agent, Status::Failed, Some("trainer missing".into()));
        return;
    };
    set_status(&hub, &agent, Status::Training, None);
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let start = (trainer.episodes(), trainer.steps());
        let ending = train(&hub, &agent, &mut trainer, &job);
        let left = match ending {
            Ending::Interrupted => remaining(&job, &trainer, start.0, start.1),
            _ => None,
        };
        (ending, trainer, left)
    }));
    match outcome {
        Ok((ending, trainer, left)) => {
            if let Ending::Interrupted = ending {
                agent.state.lock().expect("agent state lock").job = left.clone();
            }
            save_checkpoint(&hub, &agent, &trainer, left.as_ref());
            agent.publish_snapshot(Snapshot::of(&trainer));
            *agent.trainer.lock().expect("trainer lock") = Some(trainer);
            match ending {
                Ending::Finished => set_status(&hub, &agent, Status::Finished, None),
                Ending::Stopped => set_status(&hub, &agent, Status::Stopped, None),
                Ending::Interrupted => set_status(
                    &hub,
                    &agent,
                    Status::Paused,
                    Some("server shut down during training".into()),
                ),
            }
        }
        Err(panic) => {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            set_status(
                &hub,
                &agent,
                Status::Failed,
                Some(format!("training panicked: {message}")),
            );
        }
    }
}

fn train(hub: &HubInner, agent: &Agent, trainer: &mut Trainer, job: &TrainRequest) -> Ending {
    let start_episodes = trainer.episodes();
    let start_steps = trainer.steps();
    let started = Instant::now();
    let mut last_snapshot = Instant::now();
    let mut last_clauses: Option<Instant> = None;
    let mut last_checkpoint = Instant::now();
    let budget_spent = |t: &Trainer| {
        job.episodes
            .is_some_and(|n| t.episodes() - start_episodes >= n)
            || job.steps.is_some_and(|n| t.steps() - start_steps >= n)
    };
    loop {
        if hub.shutdown.load(Ordering::Acquire) {
            return Ending::Interrupted;
        }
        match agent.control.get() {
            Command::Stop => return Ending::Stopped,
            Command::Pause => {
                let left = remaining(job, trainer, start_episodes, start_steps);
                save_checkpoint(hub, agent, trainer, left.as_ref());
                set_status(hub, agent, Status::Paused, None);
                let after = agent
                    .control
                    .wait_while_paused(|| hub.shutdown.load(Ordering::Acquire));
                if hub.shutdown.load(Ordering::Acquire) {
                    return Ending::Interrupted;
                }
                if after == Command::Stop {
                    return Ending::Stopped;
                }
                set_status(hub, agent, Status::Training, None);
            }
            Command::Run => {}
        }
        if budget_spent(trainer) {
            let evaluation = trainer.evaluate(job.eval_episodes);
            record_evaluation(hub, agent, evaluation);
            return Ending::Finished;
        }
        let Some(report) = trainer.step() else {
            continue;
        };
        hub.env_steps
            .fetch_add(u64::from(report.steps), Ordering::Relaxed);
        {
            let mut state = agent.state.lock().expect("agent state lock");
            state.episodes = report.episode;
            state.steps = report.total_steps;
            state.steps_per_s = (report.total_steps - start_steps) as f64
                / started.elapsed().as_secs_f64().max(1e-9);
        }
        hub.bus.publish(&agent.id, "episode", &report);
        if let Some(recorder) = &hub.recorder {
            recorder.episode(&agent.id, &report);
        }
        agent
            .history
            .lock()
            .expect("history lock")
            .episodes
            .push(report.clone());
        // Copying a large machine costs more than a short episode: publish at most every SNAPSHOT_PERIOD.
        if last_snapshot.elapsed() >= SNAPSHOT_PERIOD {
            agent.publish_snapshot(Snapshot::of(trainer));
            last_snapshot = Instant::now();
        }
        let clauses_due = last_clauses.is_none_or(|t: Instant| t.elapsed() >= CLAUSES_PERIOD);
        if report.episode.is_multiple_of(CLAUSES_EVERY) && clauses_due {
            last_clauses = Some(Instant::now());
            let snapshot = agent.snapshot();
            if let Some(clauses) = clause_report(
                &snapshot.approximator,
                agent.spec,
                None,
                CLAUSES_IN_EVENT,
                ClauseOrder::Weight,
                &snapshot.recent,
            ) {
                #[derive(Serialize)]
                struct ClausesEvent<'a> {
                    episode: u64,
                    #[serde(flatten)]
                    report: &'a crate::rl::interpret::ClauseReport,
                }
                hub.bus.publish(
                    &agent.id,
                    "clauses",
                    &ClausesEvent {
                        episode: report.episode,
                        report: &clauses,
                    },
                );
            }
        }
        let periodic = report
            .episode
            .is_multiple_of(hub.options.checkpoint_every.max(1))
            && last_checkpoint.elapsed() >= hub.options.checkpoint_interval;
        if job.eval_every > 0
            && (report.episode - start_episodes).is_multiple_of(job.eval_every)
            && !budget_spent(trainer)
        {
            let evaluation = trainer.evaluate(job.eval_episodes);
            record_evaluation(hub, agent, evaluation);
        }
        if periodic {
            let left = remaining(job, trainer, start_episodes, start_steps);
            save_checkpoint(hub, agent, trainer, left.as_ref());
            last_checkpoint = Instant::now();
        }
    }
}

fn record_evaluation(hub: &HubInner, agent: &Agent, evaluation: crate::rl::EvaluationReport) {
    hub.bus.publish(&agent.id, "evaluation", &evaluation);
    if let Some(recorder) = &hub.recorder {
        recorder.evaluation(&agent.id, &evaluation);
    }
    agent
        .state
        .lock()
        .expect("agent state lock")
        .last_evaluation = Some(evaluation.clone());
    agent
        .history
        .lock()
        .expect("history lock")
        .evaluations
        .push(evaluation);
}
