//! The export file: one self-contained JSON document per agent (its latest checkpoint, which holds the
//! configuration, and its history up to that checkpoint), and the checks that turn such a file back
//! into an agent. A corrupt, truncated or foreign file is an [`ImportError`] that names the problem;
//! nothing is hosted until the whole file has been checked.

use serde::{Deserialize, Serialize};

use super::agent::{Agent, AgentName, History};
use crate::rl::compact::CompactPolicy;
use crate::rl::trainer::Checkpoint;
use crate::rl::{CheckpointError, EpisodeReport, EvaluationReport, Trainer};
use crate::timestamp::Timestamp;

/// What identifies an export file.
pub const FORMAT: &str = "clausal-agent";
/// The file layout version this server writes and reads.
pub const VERSION: u32 = 1;

#[derive(Serialize)]
struct ExportOut<'a> {
    format: &'static str,
    version: u32,
    source_id: &'a str,
    name: Option<&'a str>,
    preset: Option<&'a str>,
    exported_at: Timestamp,
    checkpoint: &'a Checkpoint,
    history: HistoryOut<'a>,
    #[serde(skip_serializing_if = "Option::is_none")]
    policy: Option<&'a CompactPolicy>,
}

#[derive(Serialize)]
struct HistoryOut<'a> {
    episodes: &'a [EpisodeReport],
    evaluations: &'a [EvaluationReport],
}

#[derive(Deserialize)]
struct Header {
    format: Option<String>,
    version: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExportIn {
    #[serde(rename = "format")]
    _format: String,
    #[serde(rename = "version")]
    _version: u32,
    #[serde(rename = "source_id")]
    _source_id: String,
    name: Option<String>,
    preset: Option<String>,
    #[serde(rename = "exported_at")]
    _exported_at: Timestamp,
    checkpoint: Checkpoint,
    history: HistoryIn,
    #[serde(default)]
    policy: Option<CompactPolicy>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HistoryIn {
    episodes: Vec<EpisodeReport>,
    evaluations: Vec<EvaluationReport>,
}

/// Why an export file cannot be imported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// Not JSON, or cut short.
    #[error("not a JSON export file (truncated or corrupt?): {0}")]
    NotJson(serde_json::Error),
    /// JSON, but not a Clausal export.
    #[error("not a Clausal agent export: format is {0:?}, expected {FORMAT:?}")]
    Foreign(Option<String>),
    /// A Clausal export of another layout version.
    #[error("unsupported export version {0:?}; this server reads {VERSION}")]
    Version(Option<u32>),
    /// The right header, but a part does not parse.
    #[error("export file is corrupt: {0}")]
    Corrupt(serde_json::Error),
    /// The history does not lead up to the checkpoint.
    #[error("history episodes are not numbered 1, 2, … up to the checkpoint")]
    History,
    /// The name is not a valid agent name.
    #[error("{0}")]
    Name(String),
    /// The checkpoint cannot be resumed.
    #[error("checkpoint: {0}")]
    Checkpoint(#[from] CheckpointError),
    /// The compact policy does not fit the agent's environment.
    #[error("policy: {0}")]
    Policy(crate::rl::compact::PolicyMismatch),
}

/// An export file, checked and turned into the parts of a new agent.
pub struct Imported {
    /// The exported agent's name.
    pub name: Option<AgentName>,
    /// Its preset.
    pub preset: Option<String>,
    /// Its trainer, continuing from the checkpoint.
    pub trainer: Trainer,
    /// Its history up to the checkpoint.
    pub history: History,
    /// Its compact policy, if it had one.
    pub policy: Option<CompactPolicy>,
}

/// Why an agent cannot be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// It has no checkpoint yet.
    #[error("the agent has no checkpoint yet")]
    NoCheckpoint,
    /// Its kept checkpoint does not decode (it was damaged in memory or in the store).
    #[error("the agent's checkpoint does not decode: {0}")]
    Corrupt(#[from] crate::rl::trainer::CheckpointDecodeError),
}

/// The export file of `agent` from its latest checkpoint. The history lock is held only to copy the
/// episodes up to the checkpoint.
pub fn export(agent: &Agent) -> Result<Vec<u8>, ExportError> {
    let checkpoint = agent.last_checkpoint().ok_or(ExportError::NoCheckpoint)?;
    let at = checkpoint.episodes;
    let History {
        episodes,
        evaluations,
    } = agent.history_until(at);
    let state = Checkpoint::from_bytes(&checkpoint.data)?;
    let policy = agent.policy();
    Ok(serde_json::to_vec(&ExportOut {
        format: FORMAT,
        version: VERSION,
        source_id: agent.id(),
        name: agent.name(),
        preset: agent.preset(),
        exported_at: Timestamp::now(),
        checkpoint: &state,
        history: HistoryOut {
            episodes: &episodes,
            evaluations: &evaluations,
        },
        policy: policy.as_deref(),
    })
    .expect("exports serialize"))
}

/// Parses and checks an export file completely; the checkpoint moves into the trainer, uncopied.
pub fn parse_import(bytes: &[u8]) -> Result<Imported, ImportError> {
    let header: Header = serde_json::from_slice(bytes).map_err(ImportError::NotJson)?;
    if header.format.as_deref() != Some(FORMAT) {
        return Err(ImportError::Foreign(header.format));
    }
    if header.version != Some(VERSION) {
        return Err(ImportError::Version(header.version));
    }
    let file: ExportIn = serde_json::from_slice(bytes).map_err(ImportError::Corrupt)?;
    let at = file.checkpoint.episodes;
    let numbered = file
        .history
        .episodes
        .iter()
        .enumerate()
        .all(|(i, e)| e.episode == i as u64 + 1);
    if !numbered || file.history.episodes.len() as u64 > at {
        return Err(ImportError::History);
    }
    let name = file
        .name
        .map(AgentName::parse)
        .transpose()
        .map_err(ImportError::Name)?;
    let source = file.checkpoint.config.new_env_source();
    let trainer = Trainer::from_checkpoint(file.checkpoint, source)?;
    if let Some(policy) = &file.policy {
        policy.check(trainer.spec()).map_err(ImportError::Policy)?;
    }
    Ok(Imported {
        name,
        preset: file.preset,
        trainer,
        history: History {
            episodes: file.history.episodes,
            evaluations: file.history.evaluations,
        },
        policy: file.policy,
    })
}
