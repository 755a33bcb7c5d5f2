//! Experience replay: a ring buffer of transitions with uniform or proportional prioritized sampling,
//! and the n-step accumulator that turns single steps into n-step transitions.
//!
//! Transitions live in flat preallocated arrays, so pushing never allocates. A transition stores its
//! (n-step) return and the discount to apply to the bootstrap value: γᵏ after k rewards, or 0 when the
//! episode terminated inside those k steps (a truncated episode still bootstraps).
//!
//! **Prioritized replay** (Schaul et al. 2016, proportional variant): priorities pᵢ = (|δᵢ| + ε)^α in a
//! sum tree, new transitions at the largest priority seen so far, stratified sampling (one draw per
//! equal slice of the total), importance weights wᵢ = (N·P(i))^−β normalised by the largest weight in
//! the batch, β annealed linearly to 1. A Tsetlin machine has no gradient to scale, so its trainer
//! multiplies each sample's feedback probability by wᵢ instead (see `rl::approximator`).
//!
//! **Terminal reservoir** (optional): a second, smaller ring keeps a copy of every transition whose
//! return ends in a termination (discount 0), and a fixed share of each batch is drawn from it
//! uniformly. Once an agent stops failing, its last failures would otherwise leave the memory, and
//! nothing would hold the values of the states before them down (Lipton et al., "Combating RL's
//! Sisyphean curse with intrinsic fear", 2016; de Bruin et al., JMLR 19, 2018).

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::config_error::ConfigError;
use crate::tm::random::TmRng;

/// Why a deserialized replay memory or n-step buffer does not fit its configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The stored replay configuration is invalid.
    #[error("replay configuration: {0}")]
    Config(ConfigError),
    /// The memory's arrays do not match its capacity or observation size.
    #[error("replay memory arrays do not match its capacity")]
    Arrays,
    /// The n-step buffer does not match n or the observation size.
    #[error("n-step buffer does not match the configuration")]
    NStep,
}

/// Replay configuration as it appears in an agent's JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReplayConfig {
    /// Uniform sampling with replacement.
    Uniform {
        /// Transitions kept.
        capacity: usize,
    },
    /// Proportional prioritized replay.
    Prioritized {
        /// Transitions kept.
        capacity: usize,
        /// Priority exponent α.
        #[serde(default = "default_alpha")]
        alpha: f64,
        /// Initial importance exponent β₀ (annealed to 1).
        #[serde(default = "default_beta0")]
        beta0: f64,
        /// Environment steps over which β reaches 1.
        #[serde(default = "default_beta_steps")]
        beta_steps: u64,
        /// Added to |δ| so no transition has zero priority.
        #[serde(default = "default_priority_eps")]
        epsilon: f64,
    },
}

fn default_alpha() -> f64 {
    0.6
}
fn default_beta0() -> f64 {
    0.4
}
fn default_beta_steps() -> u64 {
    100_000
}
fn default_priority_eps() -> f64 {
    1e-3
}

/// Largest replay capacity.
pub const MAX_CAPACITY: usize = 10_000_000;

impl ReplayConfig {
    /// The capacity.
    pub fn capacity(&self) -> usize {
        match self {
            ReplayConfig::Uniform { capacity } | ReplayConfig::Prioritized { capacity, .. } => {
                *capacity
            }
        }
    }

    /// Checks every parameter, naming the field (`replay.…`) that is wrong.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let invalid = |name: &str, message: String| ConfigError {
            field: format!("replay.{name}"),
            message,
        };
        let capacity = self.capacity();
        if !(1..=MAX_CAPACITY).contains(&capacity) {
            return Err(invalid(
                "capacity",
                format!("must be in 1..={MAX_CAPACITY}, got {capacity}"),
            ));
        }
        if let ReplayConfig::Prioritized {
            alpha,
            beta0,
            epsilon,
            ..
        } = self
        {
            if !(0.0..=1.0).contains(alpha) {
                return Err(invalid("alpha", format!("must be in [0, 1], got {alpha}")));
            }
            if !(0.0..=1.0).contains(beta0) {
                return Err(invalid("beta0", format!("must be in [0, 1], got {beta0}")));
            }
            if !(epsilon.is_finite() && *epsilon > 0.0) {
                return Err(invalid(
                    "epsilon",
                    format!("must be positive, got {epsilon}"),
                ));
            }
        }
        Ok(())
    }
}

/// A binary tree whose leaves hold priorities and whose inner nodes hold the sums below them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SumTree {
    /// Leaves start at `capacity.next_power_of_two()`; node i has children 2i and 2i+1; node 1 is the root.
    #[serde(with = "crate::tm::packed")]
    nodes: Vec<f64>,
    leaves: usize,
}

impl SumTree {
    /// A tree of `capacity` zero priorities.
    pub fn new(capacity: usize) -> Self {
        let leaves = capacity.next_power_of_two();
        Self {
            nodes: vec![0.0; 2 * leaves],
            leaves,
        }
    }

    /// Sum of all priorities.
    pub fn total(&self) -> f64 {
        self.nodes[1]
    }

    /// Priority of leaf `i`.
    pub fn get(&self, i: usize) -> f64 {
        self.nodes[self.leaves + i]
    }

    /// Sets leaf `i` and updates the sums above it.
    pub fn set(&mut self, i: usize, priority: f64) {
        let mut node = self.leaves + i;
        self.nodes[node] = priority;
        while node > 1 {
            node /= 2;
            self.nodes[node] = self.nodes[2 * node] + self.nodes[2 * node + 1];
        }
    }

    /// The leaf where the running sum of priorities passes `mass` (in [0, total)).
    pub fn find(&self, mut mass: f64) -> usize {
        let mut node = 1;
        while node < self.leaves {
            let left = self.nodes[2 * node];
            if mass < left || self.nodes[2 * node + 1] <= 0.0 {
                node *= 2;
            } else {
                mass -= left;
                node = 2 * node + 1;
            }
        }
        node - self.leaves
    }
}

/// One sampled transition: its slot and its importance weight (1 for uniform replay).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampled {
    /// Slot in the buffer.
    pub index: usize,
    /// Importance-sampling weight in (0, 1].
    pub weight: f64,
}

/// The terminal reservoir of a memory: how many terminal transitions it keeps, and the share of each
/// batch drawn from it. Capacity 0 is no reservoir.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TerminalReservoir {
    /// Terminal transitions kept (the oldest overwritten first).
    pub capacity: usize,
    /// Share of each batch drawn from the reservoir once it holds any, in [0, 1); the count is rounded
    /// down, so at least one transition of a batch comes from the main memory.
    pub share: f64,
}

/// The replay memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Replay {
    config: ReplayConfig,
    dim: usize,
    len: usize,
    next: usize,
    /// Slots `capacity..capacity + reservoir.capacity` of the arrays below.
    #[serde(default)]
    reservoir: TerminalReservoir,
    #[serde(default)]
    reservoir_len: usize,
    #[serde(default)]
    reservoir_next: usize,
    #[serde(with = "crate::tm::packed")]
    obs: Vec<f32>,
    #[serde(with = "crate::tm::packed")]
    next_obs: Vec<f32>,
    #[serde(with = "crate::tm::packed")]
    actions: Vec<u32>,
    #[serde(with = "crate::tm::packed")]
    returns: Vec<f64>,
    #[serde(with = "crate::tm::packed")]
    discounts: Vec<f64>,
    /// Present for prioritized replay.
    tree: Option<SumTree>,
    max_priority: f64,
}

impl Replay {
    /// An empty memory for observations of `dim` values, with `reservoir` beside it.
    pub fn new(config: ReplayConfig, dim: usize, reservoir: TerminalReservoir) -> Self {
        let capacity = config.capacity();
        let tree =
            matches!(config, ReplayConfig::Prioritized { .. }).then(|| SumTree::new(capacity));
        let slots = capacity + reservoir.capacity;
        Self {
            config,
            dim,
            len: 0,
            next: 0,
            reservoir,
            reservoir_len: 0,
            reservoir_next: 0,
            obs: vec![0.0; slots * dim],
            next_obs: vec![0.0; slots * dim],
            actions: vec![0; slots],
            returns: vec![0.0; slots],
            discounts: vec![0.0; slots],
            tree,
            max_priority: 1.0,
        }
    }

    /// Checks that a deserialized memory is consistent for observations of `dim` values and has the
    /// configured `reservoir`.
    pub fn check_integrity(
        &self,
        dim: usize,
        reservoir: TerminalReservoir,
    ) -> Result<(), ReplayError> {
        self.config.validate().map_err(ReplayError::Config)?;
        let capacity = self.config.capacity();
        let slots = capacity + self.reservoir.capacity;
        let reservoir_ok = self.reservoir == reservoir
            && self.reservoir_len <= reservoir.capacity
            && self.reservoir_next < reservoir.capacity.max(1);
        let sized = self.dim == dim
            && self.len <= capacity
            && self.next < capacity
            && reservoir_ok
            && self.obs.len() == slots * dim
            && self.next_obs.len() == slots * dim
            && self.actions.len() == slots
            && self.returns.len() == slots
            && self.discounts.len() == slots;
        let tree_ok = match (&self.config, &self.tree) {
            (ReplayConfig::Prioritized { .. }, Some(t)) => {
                t.leaves >= capacity && t.nodes.len() == 2 * t.leaves
            }
            (ReplayConfig::Uniform { .. }, None) => true,
            _ => false,
        };
        if sized && tree_ok {
            Ok(())
        } else {
            Err(ReplayError::Arrays)
        }
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores a transition, overwriting the oldest when full; a terminal one (discount 0) is also
    /// copied into the reservoir, when there is one.
    pub fn push(&mut self, obs: &[f32], action: usize, ret: f64, next_obs: &[f32], discount: f64) {
        let i = self.next;
        self.write(i, obs, action, ret, next_obs, discount);
        if let Some(tree) = &mut self.tree {
            tree.set(i, self.max_priority);
        }
        self.next = (i + 1) % self.config.capacity();
        self.len = (self.len + 1).min(self.config.capacity());
        if discount == 0.0 && self.reservoir.capacity > 0 {
            let slot = self.config.capacity() + self.reservoir_next;
            self.write(slot, obs, action, ret, next_obs, discount);
            self.reservoir_next = (self.reservoir_next + 1) % self.reservoir.capacity;
            self.reservoir_len = (self.reservoir_len + 1).min(self.reservoir.capacity);
        }
    }

    fn write(
        &mut self,
        slot: usize,
        obs: &[f32],
        action: usize,
        ret: f64,
        next_obs: &[f32],
        discount: f64,
    ) {
        let d = self.dim;
        self.obs[slot * d..(slot + 1) * d].copy_from_slice(obs);
        self.next_obs[slot * d..(slot + 1) * d].copy_from_slice(next_obs);
        self.actions[slot] = action as u32;
        self.returns[slot] = ret;
        self.discounts[slot] = discount;
    }

    /// Terminal transitions the reservoir holds.
    pub fn reservoir_len(&self) -> usize {
        self.reservoir_len
    }

    /// The observations of the last `n` transitions pushed (fewer while the memory holds fewer), oldest
    /// first, whether or not the ring has wrapped.
    pub fn recent_obs(&self, n: usize) -> impl Iterator<Item = &[f32]> {
        let capacity = self.config.capacity();
        let count = n.min(self.len);
        (1..=count)
            .rev()
            .map(move |k| self.obs((self.next + capacity - k) % capacity))
    }

    /// Observation of slot `i`.
    pub fn obs(&self, i: usize) -> &[f32] {
        &self.obs[i * self.dim..(i + 1) * self.dim]
    }

    /// Observation after the transition's steps, to bootstrap from.
    pub fn next_obs(&self, i: usize) -> &[f32] {
        &self.next_obs[i * self.dim..(i + 1) * self.dim]
    }

    /// Action of slot `i`.
    pub fn action(&self, i: usize) -> usize {
        self.actions[i] as usize
    }

    /// (n-step) return of slot `i`.
    pub fn ret(&self, i: usize) -> f64 {
        self.returns[i]
    }

    /// Discount applied to the bootstrap value of slot `i` (0 after termination).
    pub fn discount(&self, i: usize) -> f64 {
        self.discounts[i]
    }

    /// Samples `batch` transitions into `out` (cleared first): the reservoir's share of them
    /// uniformly from the reservoir (weight 1), the rest from the main memory. `step` drives β's
    /// annealing.
    pub fn sample(&self, rng: &mut TmRng, batch: usize, step: u64, out: &mut Vec<Sampled>) {
        out.clear();
        if self.len == 0 {
            return;
        }
        let from_reservoir = if self.reservoir_len > 0 {
            ((self.reservoir.share * batch as f64) as usize).min(batch.saturating_sub(1))
        } else {
            0
        };
        self.sample_main(rng, batch - from_reservoir, step, out);
        let first = self.config.capacity();
        for _ in 0..from_reservoir {
            let index = first + rng.random_range(0..self.reservoir_len);
            out.push(Sampled { index, weight: 1.0 });
        }
    }

    fn sample_main(&self, rng: &mut TmRng, batch: usize, step: u64, out: &mut Vec<Sampled>) {
        match (&self.config, &self.tree) {
            (
                ReplayConfig::Prioritized {
                    beta0, beta_steps, ..
                },
                Some(tree),
            ) => {
                let total = tree.total();
                let segment = total / batch as f64;
                let beta =
                    beta0 + (1.0 - beta0) * (step as f64 / (*beta_steps).max(1) as f64).min(1.0);
                for k in 0..batch {
                    let mass = segment * (k as f64 + rng.random::<f64>());
                    let index = tree.find(mass.min(total * (1.0 - 1e-12))).min(self.len - 1);
                    let probability = tree.get(index) / total;
                    let weight = (self.len as f64 * probability).powf(-beta);
                    out.push(Sampled { index, weight });
                }
                let max = out.iter().map(|s| s.weight).fold(0.0, f64::max);
                for s in out.iter_mut() {
                    s.weight /= max;
                }
            }
            _ => {
                for _ in 0..batch {
                    let index = rng.random_range(0..self.len);
                    out.push(Sampled { index, weight: 1.0 });
                }
            }
        }
    }

    /// Updates a sampled transition's priority from its TD error (no-op for uniform replay and for
    /// the reservoir's transitions).
    pub fn update_priority(&mut self, index: usize, td_error: f64) {
        if index >= self.config.capacity() {
            return;
        }
        if let (ReplayConfig::Prioritized { alpha, epsilon, .. }, Some(tree)) =
            (&self.config, &mut self.tree)
        {
            let priority = (td_error.abs() + epsilon).powf(*alpha);
            self.max_priority = self.max_priority.max(priority);
            tree.set(index, priority);
        }
    }
}

/// Turns single steps into n-step transitions: R = Σᵢ γⁱ rᵢ over up to n rewards, bootstrapped from the
/// state after them with γᵏ, or not at all when the episode terminated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NStep {
    n: usize,
    gamma: f64,
    dim: usize,
    /// Ring of pending (observation, action, reward), oldest at `head`.
    obs: Vec<f32>,
    actions: Vec<usize>,
    rewards: Vec<f64>,
    head: usize,
    len: usize,
}

/// One finished n-step transition, handed to a sink.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NStepTransition<'a> {
    /// Starting observation.
    pub obs: &'a [f32],
    /// Action taken there.
    pub action: usize,
    /// Discounted sum of the rewards that followed.
    pub ret: f64,
    /// Discount on the bootstrap value (0 after termination).
    pub discount: f64,
}

impl NStep {
    /// An accumulator for n-step returns (n ≥ 1).
    pub fn new(n: usize, gamma: f64, dim: usize) -> Self {
        Self {
            n,
            gamma,
            dim,
            obs: vec![0.0; n * dim],
            actions: vec![0; n],
            rewards: vec![0.0; n],
            head: 0,
            len: 0,
        }
    }

    /// Checks that a deserialized accumulator is consistent for observations of `dim` values.
    pub fn check_integrity(&self, n: usize, dim: usize) -> Result<(), ReplayError> {
        let ok = self.n == n
            && self.dim == dim
            && self.obs.len() == n * dim
            && self.actions.len() == n
            && self.rewards.len() == n
            && self.head < n
            && self.len < n.max(1) + 1
            && self.len <= n;
        if ok { Ok(()) } else { Err(ReplayError::NStep) }
    }

    /// Adds a step and emits every transition it completes, each bootstrapping from `next_obs`.
    pub fn push(
        &mut self,
        obs: &[f32],
        action: usize,
        reward: f64,
        terminated: bool,
        truncated: bool,
        mut emit: impl FnMut(NStepTransition<'_>),
    ) {
        let slot = (self.head + self.len) % self.n;
        self.obs[slot * self.dim..(slot + 1) * self.dim].copy_from_slice(obs);
        self.actions[slot] = action;
        self.rewards[slot] = reward;
        self.len += 1;
        if terminated || truncated {
            while self.len > 0 {
                self.emit_oldest(terminated, &mut emit);
            }
            self.head = 0;
        } else if self.len == self.n {
            self.emit_oldest(false, &mut emit);
        }
    }

    /// Drops the pending steps of an episode that ended without an outcome (a lost remote client).
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    fn emit_oldest(&mut self, terminated: bool, emit: &mut impl FnMut(NStepTransition<'_>)) {
        let mut ret = 0.0;
        let mut discount = 1.0;
        for k in 0..self.len {
            ret += discount * self.rewards[(self.head + k) % self.n];
            discount *= self.gamma;
        }
        let h = self.head;
        emit(NStepTransition {
            obs: &self.obs[h * self.dim..(h + 1) * self.dim],
            action: self.actions[h],
            ret,
            discount: if terminated { 0.0 } else { discount },
        });
        self.head = (self.head + 1) % self.n;
        self.len -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recent_observations_are_the_last_pushed_even_after_the_ring_wraps() {
        let mut replay = Replay::new(
            ReplayConfig::Uniform { capacity: 5 },
            1,
            TerminalReservoir::default(),
        );
        for i in 0..3 {
            replay.push(&[i as f32], 0, 0.0, &[0.0], 1.0);
        }
        let recent: Vec<f32> = replay.recent_obs(10).map(|o| o[0]).collect();
        assert_eq!(recent, [0.0, 1.0, 2.0]);
        for i in 3..12 {
            replay.push(&[i as f32], 0, 0.0, &[0.0], 1.0);
        }
        let recent: Vec<f32> = replay.recent_obs(3).map(|o| o[0]).collect();
        assert_eq!(recent, [9.0, 10.0, 11.0]);
        let all: Vec<f32> = replay.recent_obs(100).map(|o| o[0]).collect();
        assert_eq!(all, [7.0, 8.0, 9.0, 10.0, 11.0]);
    }
    use rand::SeedableRng;

    #[test]
    fn sum_tree_sums_and_finds() {
        let mut t = SumTree::new(5);
        for (i, p) in [1.0, 2.0, 3.0, 4.0, 0.0].into_iter().enumerate() {
            t.set(i, p);
        }
        assert_eq!(t.total(), 10.0);
        assert_eq!(t.find(0.5), 0);
        assert_eq!(t.find(1.5), 1);
        assert_eq!(t.find(5.99), 2);
        assert_eq!(t.find(9.99), 3);
        t.set(1, 10.0);
        assert_eq!(t.total(), 18.0);
        assert_eq!(t.find(5.0), 1);
    }

    #[test]
    fn prioritized_sampling_follows_priorities() {
        let config = ReplayConfig::Prioritized {
            capacity: 4,
            alpha: 1.0,
            beta0: 1.0,
            beta_steps: 1,
            epsilon: 1e-9,
        };
        let mut replay = Replay::new(config, 1, TerminalReservoir::default());
        for i in 0..4 {
            replay.push(&[i as f32], 0, 0.0, &[0.0], 0.0);
        }
        for (i, p) in [1.0, 2.0, 3.0, 4.0].into_iter().enumerate() {
            replay.update_priority(i, p);
        }
        let mut rng = TmRng::seed_from_u64(0);
        let mut counts = [0usize; 4];
        let mut batch = Vec::new();
        for _ in 0..5000 {
            replay.sample(&mut rng, 8, 0, &mut batch);
            batch.iter().for_each(|s| counts[s.index] += 1);
        }
        let total: usize = counts.iter().sum();
        for (i, &c) in counts.iter().enumerate() {
            let expected = (i + 1) as f64 / 10.0;
            let got = c as f64 / total as f64;
            assert!(
                (got - expected).abs() < 0.01,
                "slot {i}: {got} vs {expected}"
            );
        }
    }

    #[test]
    fn importance_weights_are_inverse_to_probability_and_normalised() {
        let config = ReplayConfig::Prioritized {
            capacity: 2,
            alpha: 1.0,
            beta0: 1.0,
            beta_steps: 1,
            epsilon: 1e-9,
        };
        let mut replay = Replay::new(config, 1, TerminalReservoir::default());
        replay.push(&[0.0], 0, 0.0, &[0.0], 0.0);
        replay.push(&[1.0], 0, 0.0, &[0.0], 0.0);
        replay.update_priority(0, 1.0);
        replay.update_priority(1, 3.0);
        let mut rng = TmRng::seed_from_u64(1);
        let mut batch = Vec::new();
        replay.sample(&mut rng, 64, 0, &mut batch);
        for s in &batch {
            // P = 1/4 → w ∝ 2; P = 3/4 → w ∝ 2/3; normalised by the max (2): 1 and 1/3.
            let expected = if s.index == 0 { 1.0 } else { 1.0 / 3.0 };
            assert!((s.weight - expected).abs() < 1e-6);
        }
    }

    #[test]
    fn new_transitions_get_the_largest_priority_seen() {
        let config = ReplayConfig::Prioritized {
            capacity: 3,
            alpha: 1.0,
            beta0: 0.4,
            beta_steps: 10,
            epsilon: 1e-9,
        };
        let mut replay = Replay::new(config, 1, TerminalReservoir::default());
        replay.push(&[0.0], 0, 0.0, &[0.0], 0.0);
        replay.update_priority(0, 7.0);
        replay.push(&[1.0], 0, 0.0, &[0.0], 0.0);
        assert!((replay.tree.as_ref().unwrap().get(1) - 7.0).abs() < 1e-6);
    }

    #[test]
    fn uniform_replay_overwrites_the_oldest() {
        let mut replay = Replay::new(
            ReplayConfig::Uniform { capacity: 2 },
            1,
            TerminalReservoir::default(),
        );
        for i in 0..3 {
            replay.push(&[i as f32], i, i as f64, &[0.0], 1.0);
        }
        assert_eq!(replay.len(), 2);
        assert_eq!(replay.obs(0), &[2.0]);
        assert_eq!(replay.obs(1), &[1.0]);
    }

    #[test]
    fn the_reservoir_keeps_terminal_transitions_and_serves_its_share_of_each_batch() {
        let reservoir = TerminalReservoir {
            capacity: 2,
            share: 0.25,
        };
        let mut replay = Replay::new(ReplayConfig::Uniform { capacity: 4 }, 1, reservoir);
        let mut rng = TmRng::seed_from_u64(3);
        let mut out = Vec::new();
        // No terminal transition yet: the whole batch comes from the main memory.
        replay.push(&[0.5], 0, 1.0, &[0.0], 0.9);
        replay.sample(&mut rng, 8, 0, &mut out);
        assert!(out.iter().all(|s| s.index < 4));
        // Three terminal transitions: the reservoir keeps the last two, the main ring all of them
        // until ten ordinary ones overwrite them there.
        for t in 1..=3 {
            replay.push(&[-(t as f32)], 1, 0.0, &[0.0], 0.0);
        }
        assert_eq!(replay.reservoir_len(), 2);
        for t in 0..10 {
            replay.push(&[t as f32], 0, 1.0, &[0.0], 0.9);
        }
        assert!((0..4).all(|i| replay.discount(i) > 0.0));
        replay.sample(&mut rng, 8, 0, &mut out);
        assert_eq!(out.len(), 8);
        let kept: Vec<&Sampled> = out.iter().filter(|s| s.index >= 4).collect();
        assert_eq!(kept.len(), 2, "a quarter of 8, rounded down");
        for s in kept {
            assert_eq!(replay.discount(s.index), 0.0);
            assert!([-2.0, -3.0].contains(&replay.obs(s.index)[0]));
            assert_eq!(s.weight, 1.0);
        }
        // At least one transition of a batch comes from the main memory.
        replay.sample(&mut rng, 1, 0, &mut out);
        assert!(out[0].index < 4);
        assert!(replay.check_integrity(1, reservoir).is_ok());
        assert_eq!(
            replay.check_integrity(1, TerminalReservoir::default()),
            Err(ReplayError::Arrays)
        );
    }

    fn collect(nstep: &mut NStep, steps: &[(f64, bool, bool)]) -> Vec<(f32, f64, f64)> {
        let mut out = Vec::new();
        for (t, &(r, term, trunc)) in steps.iter().enumerate() {
            nstep.push(&[t as f32], 0, r, term, trunc, |tr| {
                out.push((tr.obs[0], tr.ret, tr.discount))
            });
        }
        out
    }

    #[test]
    fn n_step_returns_with_termination_and_truncation() {
        let mut nstep = NStep::new(3, 0.5, 1);
        let out = collect(
            &mut nstep,
            &[
                (1.0, false, false),
                (2.0, false, false),
                (4.0, false, false),
                (8.0, true, false),
            ],
        );
        // t0: 1 + 0.5·2 + 0.25·4 = 3, bootstrap γ³; then termination flushes t1, t2, t3 without bootstrap.
        assert_eq!(
            out,
            vec![
                (0.0, 3.0, 0.125),
                (1.0, 2.0 + 2.0 + 2.0, 0.0),
                (2.0, 4.0 + 4.0, 0.0),
                (3.0, 8.0, 0.0)
            ]
        );
        let out = collect(&mut nstep, &[(1.0, false, false), (1.0, false, true)]);
        // Truncation flushes with bootstrapping: γ² after two rewards, γ after one.
        assert_eq!(out, vec![(0.0, 1.5, 0.25), (1.0, 1.0, 0.5)]);
        let mut one = NStep::new(1, 0.9, 1);
        let out = collect(&mut one, &[(1.0, false, false), (1.0, true, false)]);
        assert_eq!(out, vec![(0.0, 1.0, 0.9), (1.0, 1.0, 0.0)]);
    }
}
