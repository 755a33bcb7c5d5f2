//! Policy averaging (`selection.average_snapshots`): the machines being trained are copied every
//! `selection.snapshot_every` episodes, the last few copies are kept, and the agent acts greedily
//! with one approximator that pools their clauses ([`Approximator::pooled`]) instead of with the
//! learner alone. The learner's policy can swing from one batch to the next; the pool moves by one
//! snapshot in several, so what the agent evaluates and serves changes more slowly than what it
//! learns. Training and exploration are untouched.

use super::approximator::Approximator;
use super::config::Selection;

/// The last snapshots of the learner and the approximator pooling them.
#[derive(Debug, Clone, Default)]
pub struct SnapshotPool {
    /// Oldest first, at most `selection.pooled_snapshots()`.
    members: Vec<Approximator>,
    /// The pool of `members`, when there are any.
    pooled: Option<Approximator>,
}

impl SnapshotPool {
    /// A pool of stored snapshots (a checkpoint's), keeping the newest `selection` allows.
    pub fn restore(mut members: Vec<Approximator>, selection: &Selection) -> Self {
        let keep = selection.pooled_snapshots();
        if members.len() > keep {
            members.drain(..members.len() - keep);
        }
        let pooled = pool(&members);
        Self { members, pooled }
    }

    /// After episode `episode`: takes a snapshot of `online` when one is due, dropping the oldest
    /// beyond the configured number, and pools them afresh.
    pub fn after_episode(&mut self, episode: u64, online: &Approximator, selection: &Selection) {
        let keep = selection.pooled_snapshots();
        if keep == 0 || !episode.is_multiple_of(selection.snapshot_every) {
            return;
        }
        if self.members.len() >= keep {
            self.members.drain(..=self.members.len() - keep);
        }
        self.members.push(online.clone());
        self.pooled = pool(&self.members);
    }

    /// The approximator acting greedily: the pool once there is one, else `online`.
    pub fn acting<'a>(&'a self, online: &'a Approximator) -> &'a Approximator {
        self.pooled.as_ref().unwrap_or(online)
    }

    /// The snapshots, oldest first (what a checkpoint stores).
    pub fn members(&self) -> &[Approximator] {
        &self.members
    }
}

/// The pool of `members` (none for no members, or for an MLP, which configuration validation rules
/// out).
fn pool(members: &[Approximator]) -> Option<Approximator> {
    let refs: Vec<&Approximator> = members.iter().collect();
    Approximator::pooled(&refs)
}
