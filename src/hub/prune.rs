//! Pruned agents on the hub: a trained agent's served policy cut to a clause budget (see
//! [`crate::rl::prune`]) becomes a new agent, derived from it, with the parent's history up to its
//! last checkpoint and its own served policy.

use std::sync::Arc;

pub use super::agent::Derivation;
use super::agent::{Agent, AgentName};
use super::compact::POLICY_EVAL_EPISODES;
use super::{Arrival, Hub, HubError, TrainRequest};
use crate::rl::checkpoint::BestPolicy;
use crate::rl::config::ValidConfig;
use crate::rl::prune::{PruneError, PruneReport, check_budget, prune, pruned_config};
use crate::rl::trainer::Checkpoint;
use crate::rl::{Approximator, EvaluationReport, Trainer};

/// Added to the agent's `eval_seed` for the seeds of a pruned agent's evaluation: apart from the
/// parent's periodic evaluations (which chose the policy it serves) and from compact policies'.
pub const PRUNE_EVAL_SEED_OFFSET: u64 = 4_000_000;

/// A pruning request.
#[derive(Debug, Clone)]
pub struct PruneRequest {
    /// Clauses the pruned agent may keep, over all its machines.
    pub max_clauses: usize,
    /// Seed of the pruning's rollouts (the parent's seed when absent).
    pub seed: Option<u64>,
    /// The new agent's name.
    pub name: Option<AgentName>,
    /// A training job the new agent starts at once (fine-tuning; its served policy changes only if
    /// a better one is evaluated, with `selection.keep_best`).
    pub fine_tune: Option<TrainRequest>,
}

impl Hub {
    /// Prunes agent `id`'s served policy into a new agent and hosts it. CPU work of seconds: call it
    /// off the async runtime. `cancelled` ends it early with [`HubError::Cancelled`].
    pub fn prune(
        &self,
        id: &str,
        request: PruneRequest,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Arc<Agent>, HubError> {
        self.check_room()?;
        let parent = self.get(id)?;
        let refused = |e: PruneError| match e {
            PruneError::NotATsetlinMachine => HubError::NotInterpretable {
                id: id.to_string(),
                kind: parent.config().approximator.kind().to_string(),
            },
            PruneError::Budget { .. } => HubError::InvalidInput(format!("max_clauses: {e}")),
            PruneError::Env(e) => HubError::Environment(e),
            PruneError::Machine(e) => HubError::InvalidInput(format!("pruning: {e}")),
        };
        // A budget the agent cannot take is refused before whether it has learned is asked.
        check_budget(&parent.snapshot().approximator, request.max_clauses).map_err(refused)?;
        let snapshot = parent.learned_snapshot()?;
        let saved = parent
            .last_checkpoint()
            .ok_or_else(|| HubError::NothingLearned(id.to_string()))?;
        parent.check_environment()?;
        let seed = request.seed.unwrap_or(parent.config().seed);
        let eval_seed = parent
            .config()
            .eval_seed
            .wrapping_add(PRUNE_EVAL_SEED_OFFSET);
        let pruned = prune(
            &snapshot.approximator,
            parent.source(),
            request.max_clauses,
            seed,
            POLICY_EVAL_EPISODES,
            eval_seed,
            cancelled,
        )
        .map_err(refused)?
        .ok_or(HubError::Cancelled)?;
        let state = Checkpoint::from_bytes(&saved.data).map_err(|e| {
            HubError::InvalidInput(format!("the agent's checkpoint does not decode: {e}"))
        })?;
        let trainer = derived_trainer(state, &pruned.approximator, &pruned.report)?;
        let at = trainer.episodes();
        let history = parent.history_until(at);
        let agent = self.host(Arrival {
            name: request.name,
            preset: parent.preset().map(str::to_string),
            sweep: None,
            trainer,
            history,
            policy: None,
            derivation: Some(Derivation {
                derived_from: id.to_string(),
                pruning: pruned.report,
            }),
        })?;
        if let Some(job) = request.fine_tune {
            self.train(agent.id(), job)?;
        }
        Ok(agent)
    }
}

/// The trainer of a pruned agent: the parent's checkpoint with the pruned approximator as the one
/// trained, its target and (with keep-best) its served best, its configuration resized to the pruned
/// machines, no policy snapshots, and an empty replay memory (the parent's transitions were valued by the full machines).
fn derived_trainer(
    mut state: Checkpoint,
    pruned: &Approximator,
    report: &PruneReport,
) -> Result<Trainer, HubError> {
    let config = ValidConfig::parse(pruned_config(&state.config, pruned))?;
    state.target = config.training.has_target().then(|| pruned.clone());
    state.best = config.selection.keep_best.then(|| BestPolicy {
        approximator: pruned.clone(),
        evaluation: EvaluationReport {
            after_episode: state.episodes,
            total_steps: state.steps,
            ..report.evaluation.pruned.clone()
        },
        confirmed_return: None,
    });
    state.online = pruned.clone();
    // A pooled policy's snapshots are of the parent's machines; the pruned agent pools its own.
    state.snapshots.clear();
    state.replay = None;
    state.config = config;
    // Its own source: a remote environment gets its own endpoint, as an imported agent does.
    let source = state.config.new_env_source();
    Trainer::from_checkpoint(state, source)
        .map_err(|e| HubError::InvalidInput(format!("pruned agent: {e}")))
}
