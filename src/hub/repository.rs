//! The hub's port to persistence: what it tells the store ([`Recorder`]) and what it reads back at start
//! ([`Repository`]), with the records it loads. The store implements these; the hub never names it.
//! [`NullRecorder`] is the repository of a hub that keeps nothing.

use std::sync::Arc;

use super::idempotency::KeyRecord;
use super::job::Job;
use super::lifecycle::Status;
use super::prune::Derivation;
use super::reason::Reason;
use super::sweep::{ClusterJob, SweepRecord, SweepSpec, SweepStatus, SweepTag, TrialState};
use crate::rl::policy::CompactPolicy;
use crate::rl::{AgentConfig, EpisodeReport, EvaluationReport};
use crate::timestamp::Timestamp;

/// Why a repository could not be read.
pub type RepositoryError = Box<dyn std::error::Error + Send + Sync>;

/// An agent's latest checkpoint as stored.
#[derive(Debug, Clone)]
pub struct CheckpointRecord {
    /// Training episodes completed at the checkpoint.
    pub episodes: u64,
    /// Environment steps completed at the checkpoint.
    pub steps: u64,
    /// The job under way then, if any.
    pub job: Option<Job>,
    /// The serialized trainer.
    pub data: Vec<u8>,
}

/// An agent as stored: everything needed to host it again.
#[derive(Debug, Clone)]
pub struct AgentRecord {
    /// Its id.
    pub id: String,
    /// Optional name.
    pub name: Option<String>,
    /// Preset it was made from.
    pub preset: Option<String>,
    /// The sweep trial it runs, if any.
    pub sweep: Option<SweepTag>,
    /// Configuration.
    pub config: AgentConfig,
    /// Last recorded status.
    pub status: Status,
    /// Reason for that status.
    pub reason: Option<Reason>,
    /// The job recorded with that status: what a queued agent that never reached a checkpoint with
    /// its job still has to do.
    pub job: Option<Job>,
    /// When the agent was created.
    pub created_at: Timestamp,
    /// Latest checkpoint.
    pub checkpoint: Option<CheckpointRecord>,
    /// Episodes, in order.
    pub episodes: Vec<EpisodeReport>,
    /// Evaluations, in order.
    pub evaluations: Vec<EvaluationReport>,
    /// Its compact policy, if one was built.
    pub policy: Option<CompactPolicy>,
    /// The agent it was derived from, and how.
    pub derivation: Option<Derivation>,
}

/// A sink for everything that must survive a restart. Every method queues work and returns at once.
pub trait Recorder: Send + Sync {
    /// A new agent.
    fn agent_created(
        &self,
        id: &str,
        name: Option<&str>,
        preset: Option<&str>,
        sweep: Option<&SweepTag>,
        config: &AgentConfig,
        created_at: Timestamp,
    );
    /// A status change with the agent's counters and its job.
    fn status(
        &self,
        id: &str,
        status: Status,
        reason: Option<&Reason>,
        job: Option<&Job>,
        episodes: u64,
        steps: u64,
    );
    /// A finished training episode.
    fn episode(&self, id: &str, report: &EpisodeReport);
    /// A greedy evaluation.
    fn evaluation(&self, id: &str, report: &EvaluationReport);
    /// A newly built compact policy.
    fn policy(&self, id: &str, policy: &CompactPolicy);
    /// Where a new agent was derived from (recorded right after it was created).
    fn derivation(&self, id: &str, derivation: &Derivation);
    /// A checkpoint (serialized trainer) and the job under way then.
    fn checkpoint(
        &self,
        id: &str,
        episodes: u64,
        steps: u64,
        job: Option<&Job>,
        data: Arc<Vec<u8>>,
    );
    /// Drops history after `episodes` (the agent continues from a checkpoint taken there).
    fn truncate(&self, id: &str, episodes: u64);
    /// The agent was deleted.
    fn deleted(&self, id: &str);
    /// A new sweep.
    fn sweep_created(&self, id: &str, spec: &SweepSpec, created_at: Timestamp);
    /// A sweep trial's new state.
    fn sweep_trial(&self, id: &str, index: usize, state: &TrialState);
    /// A sweep ended.
    fn sweep_status(&self, id: &str, status: SweepStatus);
    /// A sweep was deleted.
    fn sweep_deleted(&self, id: &str);
    /// A sweep run on a cluster got its plan directory or its job.
    fn sweep_cluster(&self, id: &str, cluster: &ClusterJob);
    /// An idempotency key whose create succeeded (a store that keeps nothing may ignore it).
    fn idempotency_key(&self, _record: &KeyRecord) {}
    /// Waits until the store has tried everything recorded so far (whether each write was stored,
    /// [`Self::health`] counts); an error when it did not answer in time or is closed.
    fn flush(&self) -> Result<(), StorageError>;
    /// What has failed to be stored so far.
    fn health(&self) -> StorageHealth;
}

/// Why recorded data is not durable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StorageError {
    /// Writes failed (see [`StorageHealth`]); the last failure's text.
    #[error("storage failed: {0}")]
    Failed(String),
    /// The store did not commit within the flush timeout.
    #[error("storage did not answer within {0:?}")]
    Timeout(std::time::Duration),
    /// The store is closed.
    #[error("storage is closed")]
    Closed,
}

/// The store's failures so far (all zero and empty for a healthy store).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct StorageHealth {
    /// Writes that could not be stored since start.
    pub failed_writes: u64,
    /// The last failure, if any.
    pub last_error: Option<String>,
    /// Agents whose latest checkpoint could not be stored, with why (cleared by the next stored
    /// checkpoint).
    pub unsaved_checkpoints: std::collections::BTreeMap<String, String>,
    /// Whether the latest batch of writes failed (cleared when one commits whole again).
    pub failing: bool,
    /// Writes sent to the store and not yet committed (or failed).
    pub queued_writes: u64,
}

impl StorageHealth {
    /// Whether the store is writing: its latest batch committed and every checkpoint is stored.
    pub fn is_ok(&self) -> bool {
        !self.failing && self.unsaved_checkpoints.is_empty()
    }
}

/// A recorder that can also give back what it recorded.
pub trait Repository: Recorder {
    /// Every stored agent with its history and checkpoint, in creation order.
    fn load(&self) -> Result<Vec<AgentRecord>, RepositoryError>;
    /// The ids of every stored agent (cheap: no history, no checkpoints).
    fn ids(&self) -> Result<Vec<String>, RepositoryError>;
    /// Every stored sweep with its trials' states, in creation order.
    fn load_sweeps(&self) -> Result<Vec<SweepRecord>, RepositoryError>;
    /// Every stored idempotency key (none, for a repository that keeps none).
    fn load_idempotency_keys(&self) -> Result<Vec<KeyRecord>, RepositoryError> {
        Ok(Vec::new())
    }
}

/// The repository of a hub that keeps nothing: every write is dropped, nothing is loaded.
#[derive(Debug, Default, Clone, Copy)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn agent_created(
        &self,
        _: &str,
        _: Option<&str>,
        _: Option<&str>,
        _: Option<&SweepTag>,
        _: &AgentConfig,
        _: Timestamp,
    ) {
    }
    fn status(&self, _: &str, _: Status, _: Option<&Reason>, _: Option<&Job>, _: u64, _: u64) {}
    fn episode(&self, _: &str, _: &EpisodeReport) {}
    fn evaluation(&self, _: &str, _: &EvaluationReport) {}
    fn policy(&self, _: &str, _: &CompactPolicy) {}
    fn derivation(&self, _: &str, _: &Derivation) {}
    fn checkpoint(&self, _: &str, _: u64, _: u64, _: Option<&Job>, _: Arc<Vec<u8>>) {}
    fn truncate(&self, _: &str, _: u64) {}
    fn deleted(&self, _: &str) {}
    fn sweep_created(&self, _: &str, _: &SweepSpec, _: Timestamp) {}
    fn sweep_trial(&self, _: &str, _: usize, _: &TrialState) {}
    fn sweep_status(&self, _: &str, _: SweepStatus) {}
    fn sweep_deleted(&self, _: &str) {}
    fn sweep_cluster(&self, _: &str, _: &ClusterJob) {}
    fn flush(&self) -> Result<(), StorageError> {
        Ok(())
    }
    fn health(&self) -> StorageHealth {
        StorageHealth::default()
    }
}

impl Repository for NullRecorder {
    fn load(&self) -> Result<Vec<AgentRecord>, RepositoryError> {
        Ok(Vec::new())
    }
    fn ids(&self) -> Result<Vec<String>, RepositoryError> {
        Ok(Vec::new())
    }
    fn load_sweeps(&self) -> Result<Vec<SweepRecord>, RepositoryError> {
        Ok(Vec::new())
    }
}
