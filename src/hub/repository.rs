//! The hub's port to persistence: what it tells the store ([`Recorder`]) and what it reads back at start
//! ([`Repository`]), with the records it loads. The store implements these; the hub never names it.
//! [`NullRecorder`] is the repository of a hub that keeps nothing.

use std::sync::Arc;

use super::access::audit::AuditEntry;
use super::access::key::ApiKey;
use super::agent::Derivation;
use super::idempotency::KeyRecord;
use super::job::Job;
use super::lifecycle::Status;
use super::reason::Reason;
use super::sweep::record::{ClusterJob, SweepRecord, SweepStatus, SweepTag, TrialState};
use super::sweep::spec::SweepSpec;
use crate::rl::compact::CompactPolicy;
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

/// What the store keeps of [`super::access`].
#[derive(Debug, Clone, Default)]
pub struct AccessRecords {
    /// Every key, revoked ones too.
    pub keys: Vec<ApiKey>,
    /// (agent or sweep id, id of the key that made it).
    pub owners: Vec<(String, String)>,
    /// Audit entries, oldest first.
    pub audit: Vec<AuditEntry>,
}

/// One thing that must survive a restart: a new stored thing is a variant here and one arm of the
/// store's `apply`.
#[derive(Debug, Clone)]
pub enum Record {
    /// A new agent.
    AgentCreated {
        /// Its id.
        id: String,
        /// Optional name.
        name: Option<String>,
        /// Preset it was made from.
        preset: Option<String>,
        /// The sweep trial it runs, if any.
        sweep: Option<SweepTag>,
        /// Configuration.
        config: Box<AgentConfig>,
        /// When it was created.
        created_at: Timestamp,
    },
    /// A status change with the agent's counters and its job.
    Status {
        /// The agent.
        id: String,
        /// Its new status.
        status: Status,
        /// Why, when the server set it.
        reason: Option<Reason>,
        /// The job under way.
        job: Option<Job>,
        /// Training episodes completed.
        episodes: u64,
        /// Environment steps completed.
        steps: u64,
    },
    /// A finished training episode.
    Episode {
        /// The agent.
        id: String,
        /// The episode.
        report: EpisodeReport,
    },
    /// A greedy evaluation.
    Evaluation {
        /// The agent.
        id: String,
        /// The evaluation.
        report: EvaluationReport,
    },
    /// A newly built compact policy.
    Policy {
        /// The agent.
        id: String,
        /// The policy.
        policy: Arc<CompactPolicy>,
    },
    /// Where a new agent was derived from (recorded right after it was created).
    Derivation {
        /// The new agent.
        id: String,
        /// Its parent, and how.
        derivation: Box<Derivation>,
    },
    /// A checkpoint (serialized trainer) and the job under way then.
    Checkpoint {
        /// The agent.
        id: String,
        /// Training episodes completed at the checkpoint.
        episodes: u64,
        /// Environment steps completed at the checkpoint.
        steps: u64,
        /// The job under way then.
        job: Option<Job>,
        /// The serialized trainer.
        data: Arc<Vec<u8>>,
    },
    /// Drops history after `episodes` (the agent continues from a checkpoint taken there).
    Truncate {
        /// The agent.
        id: String,
        /// The last episode kept.
        episodes: u64,
    },
    /// The agent was deleted.
    Deleted {
        /// The agent.
        id: String,
    },
    /// A new sweep.
    SweepCreated {
        /// The sweep.
        id: String,
        /// What it runs.
        spec: Box<SweepSpec>,
        /// When it was created.
        created_at: Timestamp,
    },
    /// A sweep trial's new state.
    SweepTrial {
        /// The sweep.
        id: String,
        /// The trial's index.
        index: usize,
        /// Its state.
        state: TrialState,
    },
    /// A sweep ended.
    SweepStatus {
        /// The sweep.
        id: String,
        /// How.
        status: SweepStatus,
    },
    /// A sweep was deleted.
    SweepDeleted {
        /// The sweep.
        id: String,
    },
    /// A sweep run on a cluster got its plan directory or its job.
    SweepCluster {
        /// The sweep.
        id: String,
        /// The plan directory or job.
        cluster: ClusterJob,
    },
    /// An idempotency key whose create succeeded.
    IdempotencyKey(KeyRecord),
    /// An API key, new or changed (name, description, revocation).
    ApiKey(Box<ApiKey>),
    /// The key that made an agent or sweep.
    Owner {
        /// The agent or sweep.
        resource: String,
        /// The key's id.
        key: String,
    },
    /// An audit entry; entries older than `retention_seconds`, or with ids below `kept_from`, go.
    Audit {
        /// The entry.
        entry: Box<AuditEntry>,
        /// How long entries are kept.
        retention_seconds: f64,
        /// The oldest id kept (older ones are past the most entries kept).
        kept_from: String,
    },
}

impl Record {
    /// What it is about, for failure reports: its kind and the agent, sweep or key.
    pub fn describe(&self) -> String {
        let (kind, id) = match self {
            Record::AgentCreated { id, .. } => ("agent", id),
            Record::Status { id, .. } => ("status", id),
            Record::Episode { id, .. } => ("episode", id),
            Record::Evaluation { id, .. } => ("evaluation", id),
            Record::Policy { id, .. } => ("policy", id),
            Record::Derivation { id, .. } => ("derivation", id),
            Record::Checkpoint { id, .. } => ("checkpoint", id),
            Record::Truncate { id, .. } => ("history truncation", id),
            Record::Deleted { id } => ("deletion", id),
            Record::SweepCreated { id, .. } => ("sweep", id),
            Record::SweepTrial { id, .. } => ("sweep trial", id),
            Record::SweepStatus { id, .. } => ("sweep status", id),
            Record::SweepDeleted { id } => ("sweep deletion", id),
            Record::SweepCluster { id, .. } => ("sweep cluster job", id),
            Record::IdempotencyKey(record) => ("idempotency key", &record.key),
            Record::ApiKey(key) => ("API key", &key.id),
            Record::Owner { resource, .. } => ("owner", resource),
            Record::Audit { entry, .. } => ("audit entry", &entry.id),
        };
        format!("{kind} of {id}")
    }
}

/// A sink for everything that must survive a restart. [`Recorder::record`] queues and returns at once.
pub trait Recorder: Send + Sync {
    /// Keeps `record` (a store that keeps nothing drops it).
    fn record(&self, record: Record);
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
    /// Every stored API key, owner and kept audit entry (none, for a repository that keeps none).
    fn load_access(&self) -> Result<AccessRecords, RepositoryError> {
        Ok(AccessRecords::default())
    }
}

/// The repository of a hub that keeps nothing: every write is dropped, nothing is loaded.
#[derive(Debug, Default, Clone, Copy)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn record(&self, _: Record) {}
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
