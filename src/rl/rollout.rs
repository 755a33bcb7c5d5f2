//! Greedy rollouts for replay: one episode of an approximator from a seeded reset, with every frame's
//! state, observation, Q-values, action and (for Tsetlin machines) the clauses behind the action.

use serde::Serialize;

use super::approximator::Approximator;
use super::interpret::decide;
use super::policy::{CompactDecision, CompactPolicy};
use crate::env::{self, EnvSpec};

/// Clauses listed per frame for the chosen action.
const FIRED_PER_FRAME: usize = 5;

/// A clause that fired for the chosen action.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameClause {
    /// Clause index.
    pub clause: usize,
    /// The rule text.
    pub rule: String,
    /// Its weight for the action.
    pub weight: i64,
    /// Its share of the action's vote.
    pub share: f64,
}

/// One step of a rollout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// Step index from 0.
    pub t: usize,
    /// The environment's float64 state before the step.
    pub state: Vec<f64>,
    /// The observation the agent saw.
    pub observation: Vec<f32>,
    /// Q-value of every action.
    pub q_values: Vec<f64>,
    /// The greedy action.
    pub action: usize,
    /// Its name.
    pub action_name: &'static str,
    /// The top clauses that fired for the action (Tsetlin machines only).
    pub fired: Vec<FrameClause>,
    /// Reward of the step.
    pub reward: f64,
    /// Whether the step terminated the episode.
    pub terminated: bool,
    /// Whether the step hit the time limit.
    pub truncated: bool,
    /// What the agent's compact policy would do here and which of its rules fired, if it has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compact: Option<CompactDecision>,
}

/// A greedy episode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rollout {
    /// Every step.
    pub frames: Vec<Frame>,
    /// Sum of rewards.
    #[serde(rename = "return")]
    pub total: f64,
    /// The frames' fired clauses lower Q instead of raising it (an optimistic machine).
    pub votes_lower_q: bool,
}

/// Runs one greedy episode of `approximator` from `reset(seed)`, noting at every frame what `compact`
/// (the agent's compact policy, if any) would do; `cancelled` is checked every step and ends the
/// episode early when it returns true.
pub fn greedy_rollout(
    approximator: &Approximator,
    compact: Option<&CompactPolicy>,
    spec: &'static EnvSpec,
    seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Rollout {
    let mut environment = env::make(spec.name).expect("a known environment");
    environment.reset(Some(seed));
    let mut frames = Vec::new();
    let mut total = 0.0;
    loop {
        let observation = environment.observation().to_vec();
        let decision = decide(approximator, spec, &observation, Some(FIRED_PER_FRAME))
            .expect("environment observations are valid");
        let fired = decision
            .explanation
            .as_ref()
            .map(|per_action| {
                per_action[decision.action]
                    .fired
                    .iter()
                    .take(FIRED_PER_FRAME)
                    .map(|f| FrameClause {
                        clause: f.rule.clause,
                        rule: f.rule.rule.clone(),
                        weight: f.rule.weight,
                        share: f.share,
                    })
                    .collect()
            })
            .unwrap_or_default();
        let state = environment.state().to_vec();
        let compact = compact.map(|p| p.decide(&observation));
        let outcome = environment.step(decision.action).expect("a valid action");
        total += outcome.reward;
        frames.push(Frame {
            t: frames.len(),
            state,
            observation,
            q_values: decision.q_values,
            action: decision.action,
            action_name: decision.action_name,
            fired,
            reward: outcome.reward,
            terminated: outcome.terminated,
            truncated: outcome.truncated,
            compact,
        });
        if outcome.done() || cancelled() {
            return Rollout {
                frames,
                total,
                votes_lower_q: approximator.votes_lower_q(),
            };
        }
    }
}
