//! What an agent answers between and during training: greedy evaluations, decisions (with their
//! clauses), clause summaries and rollouts, of the policy it serves, its machine or its compact one.
//! Each reads the latest policy snapshot, so it never waits for training; episodes run on the
//! agent's environment source, so a remote agent's run through its client. The API only parses and
//! renders.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::HubError;
use super::agent::Agent;
use crate::env::{EnvError, EnvSpec};
use crate::rl::compact::{CompactDecision, CompactPolicy, compact_episodes};
use crate::rl::eval::{Evaluation, EvaluationReport, evaluate};
use crate::rl::interpret::{ClauseOrder, ClauseReport, Decision, clause_report, decide};
use crate::rl::policy_map::{PolicyMap, PolicyMapError, policy_map};
use crate::rl::rollout::{Rollout, greedy_rollout};

/// Which of an agent's policies to use.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyChoice {
    /// The one the agent serves: its compact policy when `selection.distill` has it serve one
    /// ([`Agent::served_compact`]), otherwise its machine.
    #[default]
    Served,
    /// Its machine (the approximator: the best evaluated one with `selection.keep_best`).
    Full,
    /// Its compact rule policy.
    Compact,
}

impl PolicyChoice {
    /// Its name in the API: `served`, `full` or `compact`.
    pub fn name(self) -> &'static str {
        match self {
            PolicyChoice::Served => "served",
            PolicyChoice::Full => "full",
            PolicyChoice::Compact => "compact",
        }
    }
}

/// Greedy episodes of one of an agent's policies.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentEvaluation {
    /// The report, at the episode of the policy evaluated.
    #[serde(flatten)]
    pub report: EvaluationReport,
    /// Every episode's return.
    pub returns: Vec<f64>,
    /// The first episode's seed.
    pub seed: u64,
    /// The policy evaluated: `full` or `compact`, never `served`.
    pub policy: PolicyChoice,
}

/// A decision for one observation.
#[derive(Debug, Clone, PartialEq)]
pub enum AgentDecision {
    /// The machine's decision, with the snapshot's training episode.
    Full {
        /// The decision.
        decision: Decision,
        /// Training episodes of the snapshot that decided.
        snapshot_episode: u64,
    },
    /// The compact policy's decision.
    Compact {
        /// The decision.
        decision: CompactDecision,
        /// The training episode the policy was built at.
        built_at_episode: u64,
    },
}

impl From<EnvError> for HubError {
    fn from(e: EnvError) -> Self {
        match e {
            EnvError::Remote(fault) => HubError::NoEnvironment(fault.to_string()),
            other => HubError::Environment(other),
        }
    }
}

/// Checks an observation against an environment and converts it to float32.
pub fn parse_observation(spec: &EnvSpec, values: &[f64]) -> Result<Vec<f32>, HubError> {
    if values.len() != spec.obs_dim() {
        let names: Vec<&str> = spec.observations.iter().map(|f| f.name).collect();
        return Err(HubError::EnvMismatch(format!(
            "observation must have {} values for {} ({}), got {}",
            spec.obs_dim(),
            spec.name,
            names.join(", "),
            values.len()
        )));
    }
    if let Some(i) = values.iter().position(|v| !crate::env::fits_f32(*v)) {
        return Err(HubError::InvalidInput(format!(
            "observation value {i} ({}) is not a finite float32",
            spec.observations[i].name
        )));
    }
    Ok(values.iter().map(|&v| v as f32).collect())
}

impl Agent {
    /// Its compact policy, or [`HubError::NoPolicy`].
    pub fn compact_policy(&self) -> Result<Arc<CompactPolicy>, HubError> {
        self.policy()
            .ok_or_else(|| HubError::NoPolicy(self.id().to_string()))
    }

    /// The compact policy it serves in place of its machine: with `selection.distill`, its compact
    /// policy while that was distilled from the machine it serves now and scored at least as well
    /// as that machine over the build's evaluation episodes.
    pub fn served_compact(&self) -> Option<Arc<CompactPolicy>> {
        self.config().selection.distill?;
        let policy = self.policy()?;
        let evaluation = &policy.evaluation;
        let current = policy.built_at_episode == self.snapshot().episodes;
        (current && evaluation.compact.mean_return >= evaluation.full.mean_return).then_some(policy)
    }

    /// `policy` as the one it names now: [`PolicyChoice::Served`] becomes `Full` or `Compact`.
    pub fn resolve(&self, policy: PolicyChoice) -> PolicyChoice {
        match policy {
            PolicyChoice::Served if self.served_compact().is_some() => PolicyChoice::Compact,
            PolicyChoice::Served => PolicyChoice::Full,
            chosen => chosen,
        }
    }

    /// The compact policy that `policy` names, `None` for the machine (or [`HubError::NoPolicy`]).
    fn chosen_compact(&self, policy: PolicyChoice) -> Result<Option<Arc<CompactPolicy>>, HubError> {
        match policy {
            PolicyChoice::Served => Ok(self.served_compact()),
            PolicyChoice::Full => Ok(None),
            PolicyChoice::Compact => self.compact_policy().map(Some),
        }
    }

    /// Refuses episodes while a remote environment has no client.
    pub fn check_environment(&self) -> Result<(), HubError> {
        if self.source().available() {
            Ok(())
        } else {
            Err(HubError::NoEnvironment(format!(
                "agent {} steps a remote environment and no client is connected to \
                 /v1/agents/{}/env",
                self.id(),
                self.id()
            )))
        }
    }

    /// An action index or name of its environment.
    pub fn parse_action(&self, action: &str) -> Result<usize, HubError> {
        let spec = self.spec();
        action
            .parse::<usize>()
            .ok()
            .filter(|&i| i < spec.n_actions())
            .or_else(|| spec.actions.iter().position(|n| *n == action))
            .ok_or_else(|| {
                HubError::EnvMismatch(format!(
                    "action {action:?} is not one of this agent's: an index below {} or one of {:?}",
                    spec.n_actions(),
                    spec.actions
                ))
            })
    }

    /// `episodes` greedy episodes of a policy from `seed` (default: its evaluation seeds). CPU work:
    /// call it off the async runtime; `cancelled` ends it early with the episodes so far.
    pub fn evaluate(
        &self,
        episodes: u32,
        seed: Option<u64>,
        policy: PolicyChoice,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<AgentEvaluation, HubError> {
        let seed = seed.unwrap_or(self.config().eval_seed);
        let compact = self.chosen_compact(policy)?;
        self.check_environment()?;
        let snapshot = self.snapshot();
        let (evaluation, at): (Evaluation, u64) = match &compact {
            Some(compact) => (
                compact_episodes(self.source(), compact, episodes, seed, cancelled)?,
                compact.built_at_episode,
            ),
            None => (
                evaluate(
                    &snapshot.approximator,
                    self.source(),
                    episodes,
                    seed,
                    cancelled,
                )?,
                snapshot.episodes,
            ),
        };
        Ok(AgentEvaluation {
            report: evaluation.report(at, snapshot.steps),
            returns: evaluation.returns,
            seed,
            policy: if compact.is_some() {
                PolicyChoice::Compact
            } else {
                PolicyChoice::Full
            },
        })
    }

    /// Cost of one decision of the served policy (clauses × outputs, or network weights).
    pub fn inference_cost(&self) -> usize {
        self.snapshot().approximator.inference_cost()
    }

    /// The decision of a policy for an observation, with the top `explain` clauses per action when
    /// asked (the machine only: a compact policy's decision lists the rules that fired). Needs no
    /// environment.
    pub fn act(
        &self,
        observation: &[f64],
        explain: Option<usize>,
        policy: PolicyChoice,
    ) -> Result<AgentDecision, HubError> {
        let spec = self.spec();
        let obs = parse_observation(spec, observation)?;
        if let Some(compact) = self.chosen_compact(policy)? {
            return Ok(AgentDecision::Compact {
                decision: compact.decide(&obs),
                built_at_episode: compact.built_at_episode,
            });
        }
        let snapshot = self.snapshot();
        let decision = decide(&snapshot.approximator, spec, &obs, explain)
            .map_err(|e| HubError::InvalidInput(e.to_string()))?;
        Ok(AgentDecision::Full {
            decision,
            snapshot_episode: snapshot.episodes,
        })
    }

    /// The top `limit` clauses of one action (or all), with the snapshot's training episode; CPU work
    /// for large machines.
    pub fn clauses(
        &self,
        action: Option<usize>,
        limit: usize,
        order: ClauseOrder,
    ) -> Result<(ClauseReport, u64), HubError> {
        let snapshot = self.snapshot();
        let report = clause_report(
            &snapshot.approximator,
            self.spec(),
            action,
            limit,
            order,
            &snapshot.recent,
        )
        .ok_or_else(|| HubError::NotInterpretable {
            id: self.id().to_string(),
            kind: self.config().approximator.kind().to_string(),
        })?;
        Ok((report, snapshot.episodes))
    }

    /// The map of a policy over two observation features named `x` and `y` (by default the two it
    /// is most sensitive to), from one greedy episode from `seed` (default: its first evaluation
    /// seed). CPU work: call it off the async runtime.
    pub fn policy_map(
        &self,
        axes: (Option<&str>, Option<&str>),
        policy: PolicyChoice,
        resolution: usize,
        seed: Option<u64>,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<PolicyMap, HubError> {
        let spec = self.spec();
        let feature = |name: &str| {
            spec.observations
                .iter()
                .position(|f| f.name == name)
                .ok_or_else(|| {
                    let names: Vec<&str> = spec.observations.iter().map(|f| f.name).collect();
                    HubError::InvalidInput(format!(
                        "{name:?} is not one of this agent's features: {names:?}"
                    ))
                })
        };
        let axes = match axes {
            (None, None) => None,
            (Some(x), Some(y)) => Some((feature(x)?, feature(y)?)),
            _ => {
                return Err(HubError::InvalidInput(
                    "give both x and y, or neither (the two features the policy is most \
                     sensitive to)"
                        .into(),
                ));
            }
        };
        let compact = self.chosen_compact(policy)?;
        self.check_environment()?;
        let snapshot = self.snapshot();
        let decide = |obs: &[f32]| match &compact {
            Some(compact) => compact.act(obs),
            None => crate::rl::approximator::greedy(
                &snapshot
                    .approximator
                    .q_values(obs)
                    .expect("environment observations have the environment's length"),
            ),
        };
        let seed = seed.unwrap_or(self.config().eval_seed);
        policy_map(&decide, self.source(), seed, axes, resolution, cancelled).map_err(|e| match e {
            PolicyMapError::Env(e) => e.into(),
            other => HubError::InvalidInput(other.to_string()),
        })
    }

    /// One greedy episode of its machine from `seed` (default: its first evaluation seed), frame by
    /// frame, beside what its compact policy would do. CPU work: call it off the async runtime.
    pub fn rollout(
        &self,
        seed: Option<u64>,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<(Rollout, u64), HubError> {
        self.check_environment()?;
        let seed = seed.unwrap_or(self.config().eval_seed);
        let snapshot = self.snapshot();
        let compact = self.policy();
        let rollout = greedy_rollout(
            &snapshot.approximator,
            compact.as_deref(),
            self.source(),
            seed,
            cancelled,
        )?;
        Ok((rollout, seed))
    }
}

#[cfg(test)]
mod tests {
    use serde_json::json;

    use super::*;
    use crate::hub::agent::test_agent;
    use crate::rl::compact::{ActionRules, Condition, Limits, PolicyEvaluation, Rule};

    /// A one-rule CartPole policy (push right when the pole leans right) built at `episode`, whose
    /// evaluation scored `compact` against the machine's `full`.
    fn policy(episode: u64, compact: f64, full: f64) -> Arc<CompactPolicy> {
        let report = |mean_return| EvaluationReport {
            mean_return,
            ..EvaluationReport::empty()
        };
        Arc::new(CompactPolicy {
            env: "CartPole-v1".into(),
            actions: vec![ActionRules {
                action: 1,
                action_name: "push_right".into(),
                rules: vec![Rule {
                    rule: "pole_angle ≥ 0".into(),
                    conditions: vec![Condition {
                        feature: "pole_angle".into(),
                        index: 2,
                        low: Some(0.0),
                        high: None,
                    }],
                    weight: 1.0,
                }],
            }],
            default_action: 0,
            default_action_name: "push_left".into(),
            fidelity: 1.0,
            evaluation: PolicyEvaluation {
                compact: report(compact),
                full: report(full),
                seed: 0,
            },
            limits: Limits::default(),
            built_at_episode: episode,
            seed: 0,
        })
    }

    fn agent(distill: bool) -> Agent {
        let patch =
            json!({"selection": {"distill": if distill { json!({}) } else { json!(null) }}});
        test_agent(crate::rl::presets::resolve(Some("cartpole-tm"), Some(&patch)).unwrap())
    }

    #[test]
    fn an_agent_serves_its_compact_policy_only_as_distill_has_it() {
        let leaning_right = [0.0, 0.0, 0.1, 0.0];
        let acted = |agent: &Agent| match agent.act(&leaning_right, None, PolicyChoice::Served) {
            Ok(AgentDecision::Compact { decision, .. }) => Some(decision.action),
            Ok(AgentDecision::Full { .. }) => None,
            Err(e) => panic!("{e}"),
        };
        let distilling = agent(true);
        assert_eq!(distilling.resolve(PolicyChoice::Served), PolicyChoice::Full);
        // Distilled from the machine it serves (episode 0) and as good as it: served.
        distilling.keep_policy(policy(0, 9.5, 9.5));
        assert_eq!(
            distilling.resolve(PolicyChoice::Served),
            PolicyChoice::Compact
        );
        assert_eq!(acted(&distilling), Some(1));
        // Worse than the machine: the machine.
        distilling.keep_policy(policy(0, 9.0, 9.5));
        assert_eq!(distilling.resolve(PolicyChoice::Served), PolicyChoice::Full);
        assert_eq!(acted(&distilling), None);
        // Of another machine than the one served now: the machine.
        distilling.keep_policy(policy(3, 10.0, 9.5));
        assert_eq!(distilling.resolve(PolicyChoice::Served), PolicyChoice::Full);
        // Asked for by name, each policy is what it names.
        assert_eq!(
            distilling.resolve(PolicyChoice::Compact),
            PolicyChoice::Compact
        );
        assert_eq!(distilling.resolve(PolicyChoice::Full), PolicyChoice::Full);
        // Without `selection.distill`, never served, however good.
        let plain = agent(false);
        plain.keep_policy(policy(0, 10.0, 9.5));
        assert_eq!(plain.resolve(PolicyChoice::Served), PolicyChoice::Full);
        assert_eq!(acted(&plain), None);
    }
}
