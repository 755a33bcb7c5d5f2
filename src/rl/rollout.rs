//! Greedy rollouts for replay: one episode of an approximator from a seeded reset, with every frame's
//! state, observation, Q-values, action and (for Tsetlin machines) the clauses behind the action.

use serde::Serialize;

use super::approximator::Approximator;
use super::compact::{CompactDecision, CompactPolicy};
use super::eval::{Actor, run_episode};
use super::interpret::decide;
use crate::env::{EnvError, EnvSource, Environment, Slot, StepOutcome};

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

/// Records every frame of a greedy episode.
struct Recorder<'a> {
    approximator: &'a Approximator,
    compact: Option<&'a CompactPolicy>,
    frames: Vec<Frame>,
}

impl Actor for Recorder<'_> {
    fn act(&mut self, env: &dyn Environment) -> usize {
        let spec = env.spec();
        let observation = env.observation().to_vec();
        let decision = decide(self.approximator, spec, &observation, Some(FIRED_PER_FRAME))
            .expect("environment observations have the environment's length");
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
        let compact = self.compact.map(|p| p.decide(&observation));
        self.frames.push(Frame {
            t: self.frames.len(),
            state: env.state().to_vec(),
            observation,
            q_values: decision.q_values,
            action: decision.action,
            action_name: decision.action_name,
            fired,
            reward: 0.0,
            terminated: false,
            truncated: false,
            compact,
        });
        decision.action
    }

    fn observe(&mut self, _action: usize, outcome: &StepOutcome) {
        let frame = self.frames.last_mut().expect("a frame per action");
        frame.reward = outcome.reward;
        frame.terminated = outcome.terminated;
        frame.truncated = outcome.truncated;
    }
}

/// Runs one greedy episode of `approximator` from `reset(seed)`, noting at every frame what `compact`
/// (the agent's compact policy, if any) would do; `cancelled` is checked every step and ends the
/// episode early (with the frames so far) when it returns true.
pub fn greedy_rollout(
    approximator: &Approximator,
    compact: Option<&CompactPolicy>,
    source: &EnvSource,
    seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Result<Rollout, EnvError> {
    let mut environment = source.make(Slot::Greedy)?;
    let mut recorder = Recorder {
        approximator,
        compact,
        frames: Vec::new(),
    };
    run_episode(environment.as_mut(), Some(seed), &mut recorder, cancelled)?;
    let total = recorder.frames.iter().map(|f| f.reward).sum();
    Ok(Rollout {
        frames: recorder.frames,
        total,
        votes_lower_q: approximator.votes_lower_q(),
    })
}
