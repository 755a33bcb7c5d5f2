//! Compact policies on the hub: distil an agent's served policy into a few interval rules (see
//! [`crate::rl::compact`]), keep the result with the agent and record it, on request or, with
//! `selection.distill`, at the end of every training request that spends its budget.

use std::sync::Arc;

use super::agent::Agent;
use super::repository::Record;
use super::{Hub, HubError, HubInner};
use crate::rl::compact::{CompactPolicy, Limits, distill};

/// Greedy episodes of each policy's evaluation when a compact policy is built.
pub const POLICY_EVAL_EPISODES: u32 = 100;

/// Added to the agent's `eval_seed` for the seeds of a compact policy's evaluation: apart from the
/// agent's periodic evaluations (which chose the policy it serves with `selection.keep_best`, so they
/// would flatter it).
pub const POLICY_EVAL_SEED_OFFSET: u64 = 3_000_000;

impl Hub {
    /// Distils agent `id`'s served policy within `limits` (the distillation's rollouts seeded by
    /// `seed`), keeps and records it. CPU work of a few seconds: call it off the async runtime.
    /// `cancelled` ends it early with [`HubError::Cancelled`].
    pub fn build_policy(
        &self,
        id: &str,
        limits: Limits,
        seed: u64,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<Arc<CompactPolicy>, HubError> {
        let agent = self.get(id)?;
        build(&self.inner, &agent, limits, seed, cancelled)
    }
}

/// Distils `agent`'s served machine within `limits`, keeps and records the policy.
fn build(
    hub: &HubInner,
    agent: &Agent,
    limits: Limits,
    seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Result<Arc<CompactPolicy>, HubError> {
    let snapshot = agent.learned_snapshot()?;
    agent.check_environment()?;
    let mut policy = distill(
        &snapshot.approximator,
        agent.source(),
        limits,
        seed,
        POLICY_EVAL_EPISODES,
        agent
            .config()
            .eval_seed
            .wrapping_add(POLICY_EVAL_SEED_OFFSET),
        cancelled,
    )?
    .ok_or(HubError::Cancelled)?;
    policy.built_at_episode = snapshot.episodes;
    let policy = Arc::new(policy);
    agent.keep_policy(policy.clone());
    hub.recorder.record(Record::Policy {
        id: agent.id().to_string(),
        policy: policy.clone(),
    });
    Ok(policy)
}

/// With `selection.distill`, the compact policy of the machine a finished training request left
/// `agent` serving (the worker's last step, before it reports the job's end). A policy that could
/// not be built leaves the agent serving its machine, with a warning in the log.
pub(super) fn distil_after_training(hub: &HubInner, agent: &Agent, cancelled: &dyn Fn() -> bool) {
    let Some(distill) = agent.config().selection.distill else {
        return;
    };
    let seed = agent.config().seed;
    match build(hub, agent, distill.limits(), seed, cancelled) {
        Ok(_) | Err(HubError::Cancelled) => {}
        Err(e) => {
            tracing::warn!(agent = agent.id(), error = %e, "selection.distill: no compact policy")
        }
    }
}
