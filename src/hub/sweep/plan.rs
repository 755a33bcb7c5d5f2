//! The plan file of a sweep run by an array scheduler (Slurm, a Kubernetes Indexed Job): every
//! trial's full configuration, numbered from 0, so that task `i` needs nothing but the plan and its
//! index. Results come back as one file per trial.

use serde::{Deserialize, Serialize};

use super::spec::{Expansion, SweepSpec, Trial, Values};
use crate::hub::job::TrainRequest;

/// What identifies a plan file.
pub const FORMAT: &str = "clausal-sweep-plan";
/// The plan layout this version writes and reads.
pub const VERSION: u32 = 1;

/// A sweep expanded for an array scheduler.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// The spec as given.
    pub spec: SweepSpec,
    /// Every setting's values.
    pub settings: Vec<Values>,
    /// The training request of every trial.
    pub request: TrainRequest,
    /// Every trial with its resolved configuration.
    pub trials: Vec<Trial>,
}

impl Plan {
    /// The plan of a checked spec.
    pub fn new(spec: SweepSpec, expansion: Expansion) -> Self {
        Self {
            format: FORMAT.into(),
            version: VERSION,
            spec,
            settings: expansion.settings,
            request: expansion.request,
            trials: expansion.trials,
        }
    }

    /// Checks the header of a plan read from a file.
    pub fn check(&self) -> Result<(), PlanError> {
        if self.format != FORMAT || self.version != VERSION {
            return Err(PlanError::Format {
                format: self.format.clone(),
                version: self.version,
            });
        }
        if self.trials.iter().enumerate().any(|(i, t)| t.index != i) {
            return Err(PlanError::Numbering);
        }
        Ok(())
    }
}

/// Why a plan file cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// It is not a plan of this format and version.
    #[error("not a {FORMAT} version {VERSION} file (format {format:?}, version {version})")]
    Format {
        /// The file's format.
        format: String,
        /// The file's version.
        version: u32,
    },
    /// Its trials are not numbered 0, 1, … in order.
    #[error("trials are not numbered 0, 1, …")]
    Numbering,
}
