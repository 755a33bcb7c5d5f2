//! Shipping an agent's policy: its served, compact or full policy as a dependency-free program
//! ([`crate::rl::program`]), and properties of that policy checked exactly over a box of
//! observations ([`crate::rl::verify`]). Both read the latest snapshot; neither needs an
//! environment.

use std::sync::Arc;

use serde::Serialize;

use super::HubError;
use super::agent::{Agent, Snapshot};
use super::serving::PolicyChoice;
use crate::rl::EvaluationReport;
use crate::rl::approximator::greedy;
use crate::rl::compact::CompactPolicy;
use crate::rl::program::{About, Program};
use crate::rl::verify::{Decide, Property, Region, Verdict, cell_count, check, pieces};

/// The policy a program was made from: a compact policy, or the snapshot whose machine it is.
enum Source {
    Compact(Arc<CompactPolicy>),
    Machine(Arc<Snapshot>),
}

/// A verification's answer, with the policy it was about.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VerifyReport {
    /// The verdict.
    #[serde(flatten)]
    pub verdict: Verdict,
    /// The policy checked: `full` or `compact`.
    pub policy: PolicyChoice,
    /// Its training episode (the snapshot's, or the compact policy's build).
    pub episode: u64,
    /// The action taken at the counterexample, by name, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub action_name: Option<&'static str>,
}

impl Agent {
    /// The policy `choice` names, refusing an MLP's machine (it has no clauses to write down).
    fn shippable(&self, choice: PolicyChoice) -> Result<(PolicyChoice, Source), HubError> {
        match self.resolve(choice) {
            PolicyChoice::Compact => Ok((
                PolicyChoice::Compact,
                Source::Compact(self.compact_policy()?),
            )),
            _ => {
                let snapshot = self.snapshot();
                if snapshot.approximator.encoder().is_none() {
                    return Err(HubError::NotInterpretable {
                        id: self.id().to_string(),
                        kind: snapshot.approximator.kind().to_string(),
                    });
                }
                Ok((PolicyChoice::Full, Source::Machine(snapshot)))
            }
        }
    }

    /// The evaluation of the machine it serves at `episode`: keep-best's, the latest, or the
    /// pruning's, whichever was made at that episode.
    fn machine_evaluation(&self, episode: u64) -> Option<EvaluationReport> {
        let state = self.state();
        let pruned = self
            .derivation()
            .map(|d| d.pruning.evaluation.pruned.clone());
        [state.best_evaluation, state.last_evaluation, pruned]
            .into_iter()
            .flatten()
            .find(|e| e.after_episode == episode)
    }

    /// A policy as a program, and what its file says about it.
    pub fn program(&self, choice: PolicyChoice) -> Result<(Program, About), HubError> {
        let spec = self.spec();
        let (_, source) = self.shippable(choice)?;
        let about = |policy: String, episode, evaluation| About {
            agent: self.id().to_string(),
            env: spec.name.to_string(),
            policy,
            episode,
            evaluation,
        };
        Ok(match source {
            Source::Compact(policy) => (
                Program::of_compact(&policy, spec),
                about(
                    "compact rules".into(),
                    policy.built_at_episode,
                    Some(policy.evaluation.compact.clone()),
                ),
            ),
            Source::Machine(snapshot) => (
                Program::of_machine(&snapshot.approximator, spec).expect("a Tsetlin machine"),
                about(
                    format!("Tsetlin machine ({})", snapshot.approximator.kind()),
                    snapshot.episodes,
                    self.machine_evaluation(snapshot.episodes),
                ),
            ),
        })
    }

    /// Checks `property` on every observation in `region` for the policy `choice` names, refusing
    /// a box of more than `max_cells` cells. CPU work: call it off the async runtime.
    pub fn verify(
        &self,
        choice: PolicyChoice,
        region: &Region,
        property: &Property,
        max_cells: u64,
        cancelled: &dyn Fn() -> bool,
    ) -> Result<VerifyReport, HubError> {
        let spec = self.spec();
        let (policy, source) = self.shippable(choice)?;
        let (program, episode) = match &source {
            Source::Compact(p) => (Program::of_compact(p, spec), p.built_at_episode),
            Source::Machine(snapshot) => (
                Program::of_machine(&snapshot.approximator, spec).expect("a Tsetlin machine"),
                snapshot.episodes,
            ),
        };
        if matches!(property, Property::QMarginAtLeast(_)) && policy == PolicyChoice::Compact {
            return Err(HubError::InvalidField {
                field: "property.q_margin_at_least".into(),
                message: "a compact policy has no Q-values: verify its machine (policy: full)"
                    .into(),
            });
        }
        let cells = cell_count(&pieces(&program.input_cuts, region));
        let pieces = pieces(&program.cuts(), region);
        let to_check = cell_count(&pieces);
        if to_check > u128::from(max_cells) {
            return Err(HubError::InvalidField {
                field: "region".into(),
                message: format!(
                    "the region has {cells} cells, {to_check} of them to check, more than \
                     max_cells ({max_cells}): narrow it, or raise max_cells (at most {})",
                    crate::rl::verify::MAX_CELLS
                ),
            });
        }
        let cells = u64::try_from(cells).unwrap_or(u64::MAX);
        let mut decide: Box<Decide> = match source {
            Source::Compact(p) => Box::new(move |obs, _| p.act(obs)),
            Source::Machine(snapshot) => {
                let mut scratch = snapshot.approximator.scratch();
                Box::new(move |obs, q| {
                    let machine = &snapshot.approximator;
                    q.resize(machine.n_actions(), 0.0);
                    machine
                        .q_values_with(obs, &mut scratch, q)
                        .expect("cells hold finite observations");
                    greedy(q)
                })
            }
        };
        let verdict = check(&pieces, cells, region, property, &mut *decide, cancelled)
            .ok_or(HubError::Cancelled)?;
        let action_name = verdict.failure.as_ref().map(|c| spec.actions[c.action]);
        Ok(VerifyReport {
            verdict,
            policy,
            episode,
            action_name,
        })
    }
}
