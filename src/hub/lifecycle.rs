//! The agent lifecycle in one place: every status an agent can have, and one transition function from
//! (status, trigger) to what happens. Users trigger `train`, `pause`, `resume` and `stop`; a worker
//! reports when it starts, parks, finishes, halts, is interrupted or crashes.
//!
//! ```text
//!            train                slot             budget spent
//! created ─────────▶ queued ─────────────▶ training ─────────────▶ finished ─┐
//!    ▲                 │  pause/stop           │ pause ▶ paused              │ train
//!    │                 ▼                       │ stop  ▶ stopped             │
//! finished, stopped ◀──┴── (worker acts at its next step boundary) ◀─────────┘
//! paused ── resume ▶ queued;  paused ── stop ▶ stopped (at once: no worker holds a paused agent)
//! ```
//!
//! A paused agent never holds a worker or a training slot: pausing parks the trainer (with the rest of
//! its job) and ends the worker, so a live pause and an agent restored paused after a restart are the
//! same state and take the same commands.

use serde::{Deserialize, Serialize};

/// Where an agent is in its lifecycle. Its JSON and stored form is [`Status::name`], the one place the
/// names are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "&'static str", try_from = "String")]
pub enum Status {
    /// Built, never trained.
    Created,
    /// A worker waits for a training slot.
    Queued,
    /// A worker is stepping it.
    Training,
    /// Parked mid-job at a step boundary; `resume` continues the job.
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

    /// Every status, for metrics and tests.
    pub const ALL: [Status; 7] = [
        Status::Created,
        Status::Queued,
        Status::Training,
        Status::Paused,
        Status::Finished,
        Status::Stopped,
        Status::Failed,
    ];

    /// The user commands this status allows now, as the lifecycle table says (for clients, so no
    /// client keeps a copy of the table).
    pub fn allowed_commands(self) -> Vec<&'static str> {
        [
            (Trigger::Train, "train"),
            (Trigger::Pause, "pause"),
            (Trigger::Resume, "resume"),
            (Trigger::Stop, "stop"),
        ]
        .into_iter()
        .filter(|(trigger, _)| {
            transition(self, *trigger).is_ok_and(|effect| effect != Effect::Unchanged)
        })
        .map(|(_, name)| name)
        .collect()
    }

    /// Whether a worker thread holds (or waits to hold) the agent's trainer.
    pub fn has_worker(self) -> bool {
        matches!(self, Status::Queued | Status::Training)
    }

    /// Whether the agent still has a training job to continue.
    pub fn has_job(self) -> bool {
        matches!(self, Status::Queued | Status::Training | Status::Paused)
    }
}

impl From<Status> for &'static str {
    fn from(status: Status) -> Self {
        status.name()
    }
}

impl TryFrom<String> for Status {
    type Error = String;

    fn try_from(name: String) -> Result<Self, String> {
        Status::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| format!("unknown status {name:?}"))
    }
}

/// What a worker is told to do at its next step boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Command {
    /// Keep stepping.
    Run = 0,
    /// Park the trainer with the rest of the job and end.
    Pause = 1,
    /// End the job.
    Stop = 2,
}

/// What asks for a status change.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trigger {
    /// A user starts a training request.
    Train,
    /// A user pauses.
    Pause,
    /// A user resumes a paused agent.
    Resume,
    /// A user stops.
    Stop,
    /// The worker got a training slot.
    SlotAcquired,
    /// The worker parked the trainer because it was told to pause.
    Parked,
    /// The worker spent the budget.
    BudgetSpent,
    /// The worker ended the job because it was told to stop.
    Halted,
    /// The worker parked the trainer because the server shuts down.
    Interrupted,
    /// Training panicked or the trainer was missing.
    Crashed,
}

impl Trigger {
    /// The user commands, for tests and documentation tables.
    pub const COMMANDS: [Trigger; 4] = [
        Trigger::Train,
        Trigger::Pause,
        Trigger::Resume,
        Trigger::Stop,
    ];

    /// The verb users know the trigger by.
    pub fn verb(self) -> &'static str {
        match self {
            Trigger::Train => "train",
            Trigger::Pause => "pause",
            Trigger::Resume => "resume",
            Trigger::Stop => "stop",
            Trigger::SlotAcquired => "start",
            Trigger::Parked => "park",
            Trigger::BudgetSpent => "finish",
            Trigger::Halted => "halt",
            Trigger::Interrupted => "interrupt",
            Trigger::Crashed => "fail",
        }
    }
}

/// What a transition asks the hub to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effect {
    /// The agent has this status now.
    Become(Status),
    /// The agent is queued now, and a new worker takes up its job.
    StartWorker,
    /// The running worker is told this command and reports back at its next step boundary.
    Signal(Command),
    /// The agent already is where the command leads (a repeated pause or stop): nothing changes, and
    /// a client retrying after a lost answer is told so rather than refused.
    Unchanged,
}

/// A trigger the status does not allow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("cannot {} an agent that is {}{}", trigger.verb(), status.name(), hint(*trigger, *status))]
pub struct Refusal {
    /// The status at the time.
    pub status: Status,
    /// What was asked.
    pub trigger: Trigger,
}

fn hint(trigger: Trigger, status: Status) -> &'static str {
    match trigger {
        Trigger::Train if status == Status::Paused => {
            "; a paused agent goes on with its job through POST …/resume (a remote agent with its \
             environment's client connected again: the Python client's agent.resume(env))"
        }
        Trigger::Train => "; training can start from created, finished or stopped",
        Trigger::Pause => "; only queued or training agents can be paused",
        Trigger::Resume => "; only paused agents can be resumed",
        Trigger::Stop => "; only queued, training or paused agents can be stopped",
        _ => "",
    }
}

/// The lifecycle: what `trigger` does to an agent in `status`.
pub fn transition(status: Status, trigger: Trigger) -> Result<Effect, Refusal> {
    use Status::*;
    use Trigger::*;
    let effect = match (trigger, status) {
        (Train, Created | Finished | Stopped) => Effect::StartWorker,
        (Pause, Queued | Training) => Effect::Signal(Command::Pause),
        (Resume, Paused) => Effect::StartWorker,
        (Stop, Queued | Training) => Effect::Signal(Command::Stop),
        (Stop, Paused) => Effect::Become(Stopped),
        (Pause, Paused) | (Stop, Stopped) => Effect::Unchanged,
        (SlotAcquired, Queued) => Effect::Become(Training),
        (Parked | Interrupted, Queued | Training) => Effect::Become(Paused),
        (BudgetSpent, Training) => Effect::Become(Finished),
        (Halted, Queued | Training) => Effect::Become(Stopped),
        (Crashed, Queued | Training) => Effect::Become(Failed),
        _ => return Err(Refusal { status, trigger }),
    };
    Ok(effect)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_and_command_has_one_documented_outcome() {
        use Status::*;
        use Trigger::*;
        let expected = |status, trigger| match (status, trigger) {
            (Created | Finished | Stopped, Train) => Some(Effect::StartWorker),
            (Queued | Training, Pause) => Some(Effect::Signal(Command::Pause)),
            (Paused, Resume) => Some(Effect::StartWorker),
            (Queued | Training, Stop) => Some(Effect::Signal(Command::Stop)),
            (Paused, Stop) => Some(Effect::Become(Stopped)),
            (Paused, Pause) | (Stopped, Stop) => Some(Effect::Unchanged),
            _ => None,
        };
        for status in Status::ALL {
            for trigger in Trigger::COMMANDS {
                assert_eq!(
                    transition(status, trigger).ok(),
                    expected(status, trigger),
                    "{} × {}",
                    status.name(),
                    trigger.verb()
                );
            }
        }
    }

    #[test]
    fn workers_report_only_from_statuses_that_have_a_worker() {
        for status in Status::ALL {
            for trigger in [
                Trigger::SlotAcquired,
                Trigger::Parked,
                Trigger::BudgetSpent,
                Trigger::Halted,
                Trigger::Interrupted,
                Trigger::Crashed,
            ] {
                if transition(status, trigger).is_ok() {
                    assert!(status.has_worker(), "{status:?} × {trigger:?}");
                }
            }
        }
    }

    #[test]
    fn refusals_name_the_status_and_the_verb() {
        let refusal = transition(Status::Created, Trigger::Pause).unwrap_err();
        assert!(refusal.to_string().contains("pause"));
        assert!(refusal.to_string().contains("created"));
    }
}
