//! What of a sweep is stored and restored, and how an agent names the sweep trial it runs: the
//! records the repository port carries, kept apart from the sweep's scheduling so that the port
//! reads them without reaching the code that records through it.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::spec::SweepSpec;
use super::table::TrialResult;
use crate::timestamp::Timestamp;

/// Where a sweep is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SweepStatus {
    /// Trials are running or waiting.
    Running,
    /// Every trial ended.
    Finished,
    /// Cancelled: running trials were stopped, pending ones never ran.
    Cancelled,
}

/// Where one trial is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum TrialState {
    /// Not started.
    Pending,
    /// Its agent is queued, training or paused.
    Running {
        /// The trial's agent.
        agent: String,
    },
    /// Submitted to the cluster as a task of a job array: queued or running there.
    Submitted {
        /// The array job's id (the task is `{job}_{index}`).
        job: String,
    },
    /// It ended with a result.
    Done {
        /// What it produced.
        result: TrialResult,
    },
    /// The sweep was cancelled before it finished.
    Cancelled,
}

/// A sweep as stored: enough to host it again after a restart.
#[derive(Debug, Clone)]
pub struct SweepRecord {
    /// Its id.
    pub id: String,
    /// The spec as given.
    pub spec: SweepSpec,
    /// Its status then.
    pub status: SweepStatus,
    /// When it was created.
    pub created_at: Timestamp,
    /// Every trial's state, by index (missing ones are pending).
    pub trials: Vec<(usize, TrialState)>,
    /// Where it runs on a cluster (Slurm executor), once its plan is written.
    pub cluster: Option<ClusterJob>,
}

/// A sweep's plan directory and array job on a cluster.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClusterJob {
    /// The plan directory (on the shared filesystem).
    pub dir: PathBuf,
    /// The array job's id, once submitted.
    pub job: Option<String>,
}

/// The sweep an agent belongs to, and which of its trials it runs.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SweepTag {
    /// The sweep's id.
    pub sweep: String,
    /// The trial's index.
    pub trial: usize,
}
