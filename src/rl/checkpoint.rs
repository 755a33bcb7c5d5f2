//! A trainer's checkpoint: everything it needs to continue exactly where it was, its stored (CBOR)
//! form, and why a checkpoint can be refused. The trainer checks one when it resumes from it.

use serde::{Deserialize, Serialize};

use super::approximator::{Approximator, IntegrityError};
use super::config::ValidConfig;
use super::eval::EvaluationReport;
use super::lane::LaneState;
use super::replay::{NStep, Replay, ReplayError};
use crate::env::EnvSnapshot;
use crate::tm::random::TmRng;

/// Why a checkpoint cannot be resumed: a part that does not fit its configuration or itself.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// The approximator being trained is inconsistent.
    #[error("online approximator: {0}")]
    Online(IntegrityError),
    /// The target copy is inconsistent.
    #[error("target approximator: {0}")]
    Target(IntegrityError),
    /// The best kept policy is inconsistent.
    #[error("best policy: {0}")]
    Best(IntegrityError),
    /// A snapshot pooled for acting is inconsistent.
    #[error("policy snapshot: {0}")]
    Snapshot(IntegrityError),
    /// A snapshot pooled for acting is not of the machines being trained.
    #[error("a policy snapshot is not of the configured machines")]
    SnapshotMachines,
    /// The approximator is of another kind than the configuration names.
    #[error("the approximator is not of the configured kind")]
    Kind,
    /// The machines were built with other hyperparameters than the configuration's.
    #[error("the machines do not have the configured hyperparameters")]
    Hyperparameters,
    /// A target copy is present without a configured target, or missing with one.
    #[error("target approximator does not match the configuration")]
    TargetPresence,
    /// The replay memory or n-step buffer is inconsistent.
    #[error("{0}")]
    Replay(#[from] ReplayError),
    /// The current observation does not fit the environment.
    #[error("observation does not fit the environment")]
    Observation,
    /// Its sub-environments are not `training.envs`.
    #[error("the checkpoint's sub-environments do not match training.envs")]
    Lanes,
    /// The environment state cannot be restored.
    #[error("environment: {0}")]
    Environment(#[from] crate::env::EnvError),
}

/// The policy of the best evaluation so far, which an agent with `selection.keep_best` serves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestPolicy {
    /// The approximator as it was evaluated.
    pub approximator: Approximator,
    /// Its evaluation.
    pub evaluation: EvaluationReport,
    /// Mean return of its confirmation (with `selection.confirm_episodes`).
    #[serde(default)]
    pub confirmed_return: Option<f64>,
}

/// Everything a trainer needs to continue exactly where it was: approximators, replay (optional),
/// random streams, counters, the episode under way and the environment's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The agent's configuration (validated when a checkpoint is read).
    pub config: ValidConfig,
    /// The approximator being trained.
    pub online: Approximator,
    /// The target copy, when the configuration uses one.
    pub target: Option<Approximator>,
    /// The replay memory; without it a resumed run refills replay and diverges from an uninterrupted one.
    pub replay: Option<Replay>,
    /// Pending n-step transitions of the episode under way.
    pub nstep: NStep,
    /// Exploration and sampling stream.
    pub rng: TmRng,
    /// Completed episodes.
    pub episodes: u64,
    /// Environment steps.
    pub steps: u64,
    /// Training batches.
    pub updates: u64,
    /// Return so far of the episode under way.
    pub episode_return: f64,
    /// Steps so far of the episode under way.
    pub episode_steps: u32,
    /// The current observation.
    pub obs: Vec<f32>,
    /// The environment.
    pub env: EnvSnapshot,
    /// Sub-environments 1.. of a vector (`training.envs` > 1); sub-environment 0 is the fields above.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lanes: Vec<LaneState>,
    /// The best evaluated policy so far (kept with `selection.keep_best`).
    #[serde(default)]
    pub best: Option<BestPolicy>,
    /// The learner's last snapshots, oldest first, that the acting policy pools (with
    /// `selection.average_snapshots`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub snapshots: Vec<Approximator>,
    /// Greedy steps its evaluations and confirmations have taken (`selection.eval_share`).
    #[serde(default)]
    pub greedy_steps: u64,
}

/// Why stored checkpoint bytes are not a checkpoint.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CheckpointDecodeError(String);

impl Checkpoint {
    /// The stored form: CBOR, with packed arrays as raw bytes (a quarter smaller than their base64 in
    /// JSON, and no text to parse).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        ciborium::into_writer(self, &mut bytes).expect("checkpoints serialize");
        bytes
    }

    /// Reads the stored form; a checkpoint stored as JSON (by earlier versions) reads too.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CheckpointDecodeError> {
        if bytes.first() == Some(&b'{') {
            serde_json::from_slice(bytes).map_err(|e| CheckpointDecodeError(e.to_string()))
        } else {
            ciborium::from_reader(bytes).map_err(|e| CheckpointDecodeError(e.to_string()))
        }
    }
}
