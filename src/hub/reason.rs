//! Why an agent is where it is when the server (not its user) put it there: a machine-readable code
//! beside the prose, in the agent view, the `status` events and the store.

use serde::{Deserialize, Serialize};

/// What a [`Reason`] says, for programs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReasonCode {
    /// Paused because the server restarted while it had a job; `resume` continues it.
    InterruptedByRestart,
    /// Paused because the server shut down while it was queued or training.
    ServerShutdown,
    /// Finished early: an evaluation reached the threshold (`selection.stop_when_solved`).
    Solved,
    /// Paused because its remote environment's client left or stopped answering.
    EnvironmentLost,
    /// Failed: training panicked (a bug; the message has the panic).
    TrainingPanicked,
    /// Failed: no worker thread could be started for it.
    WorkerUnavailable,
    /// Failed: the server lost track of its job or trainer (a bug).
    Internal,
    /// Its latest checkpoint could not be stored (it goes on; the next stored one clears this).
    CheckpointUnsaved,
    /// A reason stored before reasons had codes.
    Unspecified,
}

impl ReasonCode {
    /// Every code, for the catalogue.
    pub const ALL: [ReasonCode; 9] = [
        ReasonCode::InterruptedByRestart,
        ReasonCode::ServerShutdown,
        ReasonCode::Solved,
        ReasonCode::EnvironmentLost,
        ReasonCode::TrainingPanicked,
        ReasonCode::WorkerUnavailable,
        ReasonCode::Internal,
        ReasonCode::CheckpointUnsaved,
        ReasonCode::Unspecified,
    ];
}

/// Why the server put an agent in its status: a code and what happened, for people.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reason {
    /// For programs.
    pub code: ReasonCode,
    /// For people.
    pub message: String,
}

impl Reason {
    /// A reason.
    pub fn new(code: ReasonCode, message: impl Into<String>) -> Self {
        Self {
            code,
            message: message.into(),
        }
    }

    /// The text the store keeps (JSON).
    pub fn to_stored(&self) -> String {
        serde_json::to_string(self).expect("reasons serialize")
    }

    /// A stored reason; prose stored before reasons had codes is `unspecified`.
    pub fn from_stored(text: &str) -> Self {
        serde_json::from_str(text).unwrap_or_else(|_| Reason::new(ReasonCode::Unspecified, text))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_survive_the_store_and_old_prose_is_unspecified() {
        let reason = Reason::new(ReasonCode::EnvironmentLost, "the client left");
        assert_eq!(Reason::from_stored(&reason.to_stored()), reason);
        assert_eq!(
            Reason::from_stored("interrupted by a restart; resume to continue"),
            Reason::new(
                ReasonCode::Unspecified,
                "interrupted by a restart; resume to continue"
            )
        );
        let names: std::collections::HashSet<_> = ReasonCode::ALL
            .iter()
            .map(|code| serde_json::to_value(code).unwrap())
            .collect();
        assert_eq!(
            names.len(),
            ReasonCode::ALL.len(),
            "every code has a name of its own"
        );
    }
}
