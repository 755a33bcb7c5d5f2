//! What the hub tells persistence: the store implements this, and the hub never learns about SQLite.
//! Every method queues work and returns at once.

use std::sync::Arc;

use super::{Status, TrainRequest};
use crate::rl::{AgentConfig, EpisodeReport, EvaluationReport};

/// A sink for everything that must survive a restart.
pub trait Recorder: Send + Sync {
    /// A new agent.
    fn agent_created(
        &self,
        id: &str,
        name: Option<&str>,
        preset: Option<&str>,
        config: &AgentConfig,
        created_at: f64,
    );
    /// A status change with the agent's counters and its training request.
    fn status(
        &self,
        id: &str,
        status: Status,
        reason: Option<&str>,
        job: Option<&TrainRequest>,
        episodes: u64,
        steps: u64,
    );
    /// A finished training episode.
    fn episode(&self, id: &str, report: &EpisodeReport);
    /// A greedy evaluation.
    fn evaluation(&self, id: &str, report: &EvaluationReport);
    /// A checkpoint (serialized trainer) and what remained of the training request then.
    fn checkpoint(
        &self,
        id: &str,
        episodes: u64,
        steps: u64,
        job_remaining: Option<&TrainRequest>,
        data: Arc<Vec<u8>>,
    );
    /// Drops history after `episodes` (the agent continues from a checkpoint taken there).
    fn truncate(&self, id: &str, episodes: u64);
    /// The agent was deleted.
    fn deleted(&self, id: &str);
    /// Waits until everything recorded so far is durable.
    fn flush(&self);
}
