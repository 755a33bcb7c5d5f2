//! The Q-learning loop: ε-greedy steps in the environment, n-step transitions into replay, batches of
//! targets from the target approximator, and greedy evaluation on separate seeds.
//!
//! Targets: y = R + d · max_a Q_target(s′, a), where R is the (n-step) return and d the stored
//! discount (0 after termination, γᵏ otherwise, so truncated episodes still bootstrap). With double Q
//! the online approximator picks a and the target values it. With `q_learning_rate` α < 1 the target is
//! softened to Q(s, a) + α·(y − Q(s, a)) as in the thesis's eq. 3.4.
//!
//! Everything random is drawn from seeded generators, so the same configuration gives the same
//! episodes, run after run.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::approximator::{Approximator, IntegrityError, greedy, warmup_observations};
use super::config::{AgentConfig, CONFIRM_SEED_OFFSET, ConfigError, ValidConfig};
use super::replay::{NStep, Replay, ReplayError, Sampled};
use crate::encode::EncoderConfig;
use crate::env::{self, EnvSnapshot, EnvSpec, Environment};
use crate::timestamp::Timestamp;
use crate::tm::Literals;
use crate::tm::random::TmRng;

/// One finished training episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeReport {
    /// 1-based episode number.
    pub episode: u64,
    /// Sum of rewards.
    #[serde(rename = "return")]
    pub episode_return: f64,
    /// Steps in the episode.
    pub steps: u32,
    /// Environment steps since training began.
    pub total_steps: u64,
    /// ε during the episode's last step.
    pub epsilon: f64,
    /// Whether the episode counts as a win for its environment.
    pub win: bool,
    /// Seconds since the trainer was created.
    pub wall_s: f64,
    /// When the episode ended (absent in records from before timestamps were kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<Timestamp>,
}

/// Greedy evaluation results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationReport {
    /// Training episodes completed before the evaluation.
    pub after_episode: u64,
    /// Environment steps completed before the evaluation.
    pub total_steps: u64,
    /// Mean return.
    pub mean_return: f64,
    /// Population standard deviation of the returns.
    pub std_return: f64,
    /// Fraction of episodes won.
    pub win_rate: f64,
    /// Episodes run.
    pub episodes: u32,
    /// When the evaluation finished (absent in records from before timestamps were kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<Timestamp>,
}

/// The outcome of greedy episodes, before it is tied to a point in training.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Return of each episode.
    pub returns: Vec<f64>,
    /// Wins.
    pub wins: u32,
}

impl EvaluationReport {
    /// A report of no episodes (a placeholder until one is run).
    pub fn empty() -> Self {
        Self {
            after_episode: 0,
            total_steps: 0,
            mean_return: 0.0,
            std_return: 0.0,
            win_rate: 0.0,
            episodes: 0,
            time: None,
        }
    }
}

impl Evaluation {
    /// The mean return (0 for no episodes).
    pub fn mean(&self) -> f64 {
        self.returns.iter().sum::<f64>() / self.returns.len().max(1) as f64
    }

    /// The report at a point in training.
    pub fn report(&self, after_episode: u64, total_steps: u64) -> EvaluationReport {
        let n = self.returns.len().max(1) as f64;
        let mean = self.returns.iter().sum::<f64>() / n;
        let var = self
            .returns
            .iter()
            .map(|r| (r - mean) * (r - mean))
            .sum::<f64>()
            / n;
        EvaluationReport {
            after_episode,
            total_steps,
            mean_return: mean,
            std_return: var.sqrt(),
            win_rate: f64::from(self.wins) / n,
            episodes: self.returns.len() as u32,
            time: Some(Timestamp::now()),
        }
    }
}

/// Runs `episodes` greedy episodes of `approximator` on `env_name`, episode i reset with
/// `first_seed + i`.
pub fn evaluate(
    approximator: &Approximator,
    spec: &'static EnvSpec,
    episodes: u32,
    first_seed: u64,
) -> Evaluation {
    evaluate_until(approximator, spec, episodes, first_seed, &|| false)
}

/// [`evaluate`] that stops early (with fewer episodes) once `cancelled` returns true.
pub fn evaluate_until(
    approximator: &Approximator,
    spec: &'static EnvSpec,
    episodes: u32,
    first_seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Evaluation {
    let mut scratch = approximator.scratch();
    let mut q = vec![0.0; spec.n_actions()];
    run_episodes_until(
        spec,
        episodes,
        first_seed,
        |obs| {
            approximator
                .q_values_with(obs, &mut scratch, &mut q)
                .expect("environment observations are valid");
            greedy(&q)
        },
        cancelled,
    )
}

/// A keep-best confirmation: the mean return of `episodes` greedy episodes from `first_seed` when it
/// is above `bar`, `None` when it is not. Stops as soon as the episodes left cannot lift the mean above
/// `bar` even at the environment's best possible return, so a policy that fails early costs few
/// episodes; the decision is the one the full run would make.
pub fn confirm(
    approximator: &Approximator,
    spec: &'static EnvSpec,
    episodes: u32,
    first_seed: u64,
    bar: Option<f64>,
) -> Option<f64> {
    confirm_by(episodes, spec.best_episode_return(), bar, |i| {
        let seed = first_seed.wrapping_add(u64::from(i));
        evaluate(approximator, spec, 1, seed).mean()
    })
}

/// [`confirm`] over the returns `episode(i)`, i in `0..episodes`, none above `best_episode`.
fn confirm_by(
    episodes: u32,
    best_episode: f64,
    bar: Option<f64>,
    mut episode: impl FnMut(u32) -> f64,
) -> Option<f64> {
    let mut total = 0.0;
    for i in 0..episodes {
        total += episode(i);
        let left = f64::from(episodes - i - 1);
        let best_mean = (total + left * best_episode) / f64::from(episodes);
        if bar.is_some_and(|bar| bar >= best_mean) {
            return None;
        }
    }
    Some(total / f64::from(episodes))
}

/// Runs `episodes` episodes of the policy `act` on `spec`'s environment, episode i reset with
/// `first_seed + i`.
pub fn run_episodes(
    spec: &'static EnvSpec,
    episodes: u32,
    first_seed: u64,
    act: impl FnMut(&[f32]) -> usize,
) -> Evaluation {
    run_episodes_until(spec, episodes, first_seed, act, &|| false)
}

/// [`run_episodes`] that stops early (checked every step; the episode under way is dropped) once
/// `cancelled` returns true.
pub fn run_episodes_until(
    spec: &'static EnvSpec,
    episodes: u32,
    first_seed: u64,
    mut act: impl FnMut(&[f32]) -> usize,
    cancelled: &dyn Fn() -> bool,
) -> Evaluation {
    let mut environment = env::make(spec.name).expect("a known environment");
    let mut evaluation = Evaluation {
        returns: Vec::with_capacity(episodes as usize),
        wins: 0,
    };
    for i in 0..episodes {
        environment.reset(Some(first_seed.wrapping_add(u64::from(i))));
        let mut total = 0.0;
        loop {
            if cancelled() {
                return evaluation;
            }
            let action = act(environment.observation());
            let outcome = environment.step(action).expect("a valid action");
            total += outcome.reward;
            if outcome.done() {
                evaluation.wins +=
                    u32::from(spec.win.is_win(outcome.terminated, outcome.truncated));
                break;
            }
        }
        evaluation.returns.push(total);
    }
    evaluation
}

/// Why a checkpoint cannot be resumed: a part that does not fit its configuration or itself.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// The approximator being trained is inconsistent.
    #[error("online approximator: {0}")]
    Online(IntegrityError),
    /// The target copy is inconsistent.
    #[error("target approximator: {0}")]
    Target(IntegrityError),
    /// The best kept policy is inconsistent.
    #[error("best policy: {0}")]
    Best(IntegrityError),
    /// The approximator is of another kind than the configuration names.
    #[error("the approximator is not of the configured kind")]
    Kind,
    /// The machines were built with other hyperparameters than the configuration's.
    #[error("the machines do not have the configured hyperparameters")]
    Hyperparameters,
    /// A target copy is present without a configured target, or missing with one.
    #[error("target approximator does not match the configuration")]
    TargetPresence,
    /// The replay memory or n-step buffer is inconsistent.
    #[error("{0}")]
    Replay(#[from] ReplayError),
    /// The current observation does not fit the environment.
    #[error("observation does not fit the environment")]
    Observation,
    /// The environment state cannot be restored.
    #[error("environment: {0}")]
    Environment(#[from] crate::env::EnvError),
}

/// The policy of the best evaluation so far, which an agent with `selection.keep_best` serves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestPolicy {
    /// The approximator as it was evaluated.
    pub approximator: Approximator,
    /// Its evaluation.
    pub evaluation: EvaluationReport,
    /// Mean return of its confirmation (with `selection.confirm_episodes`).
    #[serde(default)]
    pub confirmed_return: Option<f64>,
}

/// Everything a trainer needs to continue exactly where it was: approximators, replay (optional),
/// random streams, counters, the episode under way and the environment's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The agent's configuration (validated when a checkpoint is read).
    pub config: ValidConfig,
    /// The approximator being trained.
    pub online: Approximator,
    /// The target copy, when the configuration uses one.
    pub target: Option<Approximator>,
    /// The replay memory; without it a resumed run refills replay and diverges from an uninterrupted one.
    pub replay: Option<Replay>,
    /// Pending n-step transitions of the episode under way.
    pub nstep: NStep,
    /// Exploration and sampling stream.
    pub rng: TmRng,
    /// Completed episodes.
    pub episodes: u64,
    /// Environment steps.
    pub steps: u64,
    /// Training batches.
    pub updates: u64,
    /// Return so far of the episode under way.
    pub episode_return: f64,
    /// Steps so far of the episode under way.
    pub episode_steps: u32,
    /// The current observation.
    pub obs: Vec<f32>,
    /// The environment.
    pub env: EnvSnapshot,
    /// The best evaluated policy so far (kept with `selection.keep_best`).
    #[serde(default)]
    pub best: Option<BestPolicy>,
}

/// Why stored checkpoint bytes are not a checkpoint.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CheckpointDecodeError(String);

impl Checkpoint {
    /// The stored form: CBOR, with packed arrays as raw bytes (a quarter smaller than their base64 in
    /// JSON, and no text to parse).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        ciborium::into_writer(self, &mut bytes).expect("checkpoints serialize");
        bytes
    }

    /// Reads the stored form; a checkpoint stored as JSON (by earlier versions) reads too.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, CheckpointDecodeError> {
        if bytes.first() == Some(&b'{') {
            serde_json::from_slice(bytes).map_err(|e| CheckpointDecodeError(e.to_string()))
        } else {
            ciborium::from_reader(bytes).map_err(|e| CheckpointDecodeError(e.to_string()))
        }
    }
}

/// An agent in training: environment, approximators, replay and counters.
pub struct Trainer {
    config: ValidConfig,
    spec: &'static EnvSpec,
    env: Box<dyn Environment>,
    online: Approximator,
    target: Option<Approximator>,
    best: Option<BestPolicy>,
    replay: Replay,
    nstep: NStep,
    rng: TmRng,
    episodes: u64,
    steps: u64,
    updates: u64,
    episode_return: f64,
    episode_steps: u32,
    obs: Vec<f32>,
    next_obs: Vec<f32>,
    started: Instant,
    scratch: Literals,
    q: Vec<f64>,
    /// Bootstrap Q-values of a batch's next states, `n_actions` per sample.
    q_next: Vec<f64>,
    /// Online Q-values of a batch's next states (double Q).
    q_online: Vec<f64>,
    /// `updates` when the target was last synced by the step clock (`target_sync_steps`).
    synced_at: u64,
    sampled: Vec<Sampled>,
    targets: Vec<f64>,
    td: Vec<f64>,
}

impl Trainer {
    /// A trainer for a configuration (validated here), with the first episode reset.
    pub fn new(config: AgentConfig) -> Result<Self, ConfigError> {
        Self::build(ValidConfig::parse(config)?)
    }

    /// A trainer for a validated configuration, with the first episode reset.
    pub fn build(config: ValidConfig) -> Result<Self, ConfigError> {
        let spec = config.spec();
        let warmup = match config.approximator.tm_parts() {
            Some((EncoderConfig::QuantileThermometer { warmup_steps, .. }, _, _)) => {
                let mut env = env::make(spec.name).expect("a known environment");
                warmup_observations(env.as_mut(), *warmup_steps, config.seed.wrapping_add(7_777))
            }
            _ => Vec::new(),
        };
        let online = Approximator::build(&config, &warmup)?;
        let target = config.training.has_target().then(|| online.clone());
        let mut env = env::make(spec.name).expect("a known environment");
        env.reset(Some(config.seed));
        let dim = spec.obs_dim();
        let fresh = Checkpoint {
            nstep: NStep::new(config.training.n_step, config.gamma, dim),
            rng: TmRng::seed_from_u64(config.seed ^ 0x0c1a_05a1),
            episodes: 0,
            steps: 0,
            updates: 0,
            episode_return: 0.0,
            episode_steps: 0,
            obs: env.observation().to_vec(),
            env: env.snapshot(),
            best: None,
            replay: None,
            online,
            target,
            config,
        };
        let replay = Replay::new(fresh.config.replay.clone(), dim);
        Ok(Self::assemble(spec, fresh, replay, env))
    }

    /// A checkpoint of the whole trainer, with or without the replay memory.
    pub fn checkpoint(&self, include_replay: bool) -> Checkpoint {
        Checkpoint {
            config: self.config.clone(),
            online: self.online.clone(),
            target: self.target.clone(),
            replay: include_replay.then(|| self.replay.clone()),
            nstep: self.nstep.clone(),
            rng: self.rng.clone(),
            episodes: self.episodes,
            steps: self.steps,
            updates: self.updates,
            episode_return: self.episode_return,
            episode_steps: self.episode_steps,
            obs: self.obs.clone(),
            env: self.env.snapshot(),
            best: self.best.clone(),
        }
    }

    /// A trainer that continues from a checkpoint, after checking that every part fits the
    /// configuration (a corrupt checkpoint is an error, never a panic later).
    pub fn from_checkpoint(mut checkpoint: Checkpoint) -> Result<Self, CheckpointError> {
        let config = &checkpoint.config;
        let spec = config.spec();
        checkpoint
            .online
            .check_integrity(spec)
            .map_err(CheckpointError::Online)?;
        if checkpoint.online.kind() != config.approximator.kind() {
            return Err(CheckpointError::Kind);
        }
        if !checkpoint.online.machines_match(&config.approximator) {
            return Err(CheckpointError::Hyperparameters);
        }
        match (&checkpoint.target, config.training.has_target()) {
            (Some(target), true) => target
                .check_integrity(spec)
                .map_err(CheckpointError::Target)?,
            (None, false) => {}
            _ => return Err(CheckpointError::TargetPresence),
        }
        if let Some(best) = &checkpoint.best {
            best.approximator
                .check_integrity(spec)
                .map_err(CheckpointError::Best)?;
        }
        let dim = spec.obs_dim();
        let replay = match checkpoint.replay.take() {
            Some(replay) => {
                replay.check_integrity(dim)?;
                replay
            }
            None => Replay::new(config.replay.clone(), dim),
        };
        checkpoint
            .nstep
            .check_integrity(config.training.n_step, dim)?;
        if checkpoint.obs.len() != dim || checkpoint.obs.iter().any(|x| !x.is_finite()) {
            return Err(CheckpointError::Observation);
        }
        let mut env = env::make(spec.name).expect("a known environment");
        env.restore(&checkpoint.env)?;
        Ok(Self::assemble(spec, checkpoint, replay, env))
    }

    /// A trainer from a checked state (its replay memory given apart, its environment restored).
    fn assemble(
        spec: &'static EnvSpec,
        state: Checkpoint,
        replay: Replay,
        env: Box<dyn Environment>,
    ) -> Self {
        let dim = spec.obs_dim();
        Self {
            replay,
            nstep: state.nstep,
            rng: state.rng,
            episodes: state.episodes,
            steps: state.steps,
            updates: state.updates,
            episode_return: state.episode_return,
            episode_steps: state.episode_steps,
            obs: state.obs,
            next_obs: vec![0.0; dim],
            started: Instant::now(),
            scratch: state.online.scratch(),
            q: vec![0.0; spec.n_actions()],
            q_next: Vec::new(),
            q_online: Vec::new(),
            synced_at: u64::MAX,
            sampled: Vec::new(),
            targets: Vec::new(),
            td: Vec::new(),
            env,
            online: state.online,
            target: state.target,
            best: state.best,
            spec,
            config: state.config,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ValidConfig {
        &self.config
    }

    /// The environment's description.
    pub fn spec(&self) -> &'static EnvSpec {
        self.spec
    }

    /// The approximator being trained.
    pub fn online(&self) -> &Approximator {
        &self.online
    }

    /// The policy to serve: the best evaluated one with `selection.keep_best` (once there is one),
    /// else the one being trained.
    pub fn served(&self) -> &Approximator {
        match (&self.best, self.config.selection.keep_best) {
            (Some(best), true) => &best.approximator,
            _ => &self.online,
        }
    }

    /// The best evaluation so far, when the agent keeps its best policy.
    pub fn best(&self) -> Option<&EvaluationReport> {
        self.best
            .as_ref()
            .filter(|_| self.config.selection.keep_best)
            .map(|b| &b.evaluation)
    }

    /// The mean return that counts as solved: the configured one, else the environment's.
    pub fn solved_threshold(&self) -> f64 {
        self.config
            .selection
            .threshold
            .unwrap_or(self.spec.solved_threshold)
    }

    /// Offers an evaluation of the current policy: with `selection.keep_best`, a strictly better one
    /// becomes the served policy; with `selection.confirm_episodes`, better is judged by confirmations
    /// (the best's confirmed return is the bar the evaluation must pass before it is confirmed).
    /// Returns whether the served policy changed.
    pub fn consider(&mut self, evaluation: &EvaluationReport) -> bool {
        let selection = &self.config.selection;
        if !selection.keep_best {
            return false;
        }
        let bar = self
            .best
            .as_ref()
            .map(|b| b.confirmed_return.unwrap_or(b.evaluation.mean_return));
        if bar.is_some_and(|bar| bar >= evaluation.mean_return) {
            return false;
        }
        let confirmed_return = match selection.confirm_episodes {
            0 => None,
            episodes => {
                let seed = self.config.eval_seed.wrapping_add(CONFIRM_SEED_OFFSET);
                let Some(confirmed) = confirm(&self.online, self.spec, episodes, seed, bar) else {
                    return false;
                };
                Some(confirmed)
            }
        };
        self.best = Some(BestPolicy {
            approximator: self.online.clone(),
            evaluation: evaluation.clone(),
            confirmed_return,
        });
        true
    }

    /// The replay memory.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }

    /// Completed training episodes.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// Environment steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The current exploration rate.
    pub fn epsilon(&self) -> f64 {
        self.config.exploration.epsilon(self.episodes, self.steps)
    }

    /// Greedy evaluation of the current approximator on the configured evaluation seeds.
    pub fn evaluate(&self, episodes: u32) -> EvaluationReport {
        evaluate(&self.online, self.spec, episodes, self.config.eval_seed)
            .report(self.episodes, self.steps)
    }

    /// Takes one environment step (and trains when the cadence says so); returns the episode's report
    /// when this step ended it.
    pub fn step(&mut self) -> Option<EpisodeReport> {
        let training = &self.config.training;
        let epsilon =
            if training.random_until_learning_starts && self.steps < training.learning_starts {
                1.0
            } else {
                self.epsilon()
            };
        let n_actions = self.spec.n_actions();
        let action = if self.rng.random::<f64>() < epsilon {
            self.rng.random_range(0..n_actions)
        } else {
            self.online
                .q_values_with(&self.obs, &mut self.scratch, &mut self.q)
                .expect("environment observations are valid");
            greedy(&self.q)
        };
        let outcome = self
            .env
            .step(action)
            .expect("a valid action on a running episode");
        self.next_obs.copy_from_slice(self.env.observation());
        let Self {
            nstep,
            replay,
            obs,
            next_obs,
            ..
        } = self;
        nstep.push(
            obs,
            action,
            outcome.reward,
            outcome.terminated,
            outcome.truncated,
            |t| replay.push(t.obs, t.action, t.ret, next_obs, t.discount),
        );
        self.steps += 1;
        self.episode_return += outcome.reward;
        self.episode_steps += 1;
        let training = &self.config.training;
        let warm = self.steps >= training.learning_starts;
        if !training.per_episode && warm && self.steps.is_multiple_of(training.train_every) {
            self.train_round();
        }
        // Synced by the step clock, skipping copies of an online approximator unchanged since the last.
        let sync_steps = self.config.training.target_sync_steps;
        if sync_steps > 0 && self.steps.is_multiple_of(sync_steps) && self.synced_at != self.updates
        {
            self.target = Some(self.online.clone());
            self.synced_at = self.updates;
        }
        std::mem::swap(&mut self.obs, &mut self.next_obs);
        if !outcome.done() {
            return None;
        }
        self.episodes += 1;
        let report = EpisodeReport {
            episode: self.episodes,
            episode_return: self.episode_return,
            steps: self.episode_steps,
            total_steps: self.steps,
            epsilon,
            win: self.spec.win.is_win(outcome.terminated, outcome.truncated),
            wall_s: self.started.elapsed().as_secs_f64(),
            time: Some(Timestamp::now()),
        };
        if self.config.training.per_episode && warm {
            self.train_round();
        }
        self.episode_return = 0.0;
        self.episode_steps = 0;
        self.env.reset(None);
        self.obs.copy_from_slice(self.env.observation());
        Some(report)
    }

    /// Runs steps until the current episode ends.
    pub fn run_episode(&mut self) -> EpisodeReport {
        loop {
            if let Some(report) = self.step() {
                return report;
            }
        }
    }

    fn train_round(&mut self) {
        for _ in 0..self.config.training.updates_per_train {
            self.train_batch();
        }
    }

    fn train_batch(&mut self) {
        let Self {
            config,
            online,
            target,
            replay,
            rng,
            steps,
            scratch,
            q_next,
            q_online,
            sampled,
            targets,
            td,
            ..
        } = self;
        let training = &config.training;
        replay.sample(rng, training.batch_size, *steps, sampled);
        if sampled.is_empty() {
            return;
        }
        let n = online.n_actions();
        let valid = "replayed observations are valid";
        // Q-values of every sampled next state in one pass (one GEMM per layer for the MLP).
        let next_states = || sampled.iter().map(|s| replay.next_obs(s.index));
        let bootstrap = target.as_ref().unwrap_or(online);
        bootstrap
            .q_values_batch(next_states(), scratch, q_next)
            .expect(valid);
        if training.double_q {
            online
                .q_values_batch(next_states(), scratch, q_online)
                .expect(valid);
        }
        targets.clear();
        for (k, s) in sampled.iter().enumerate() {
            let discount = replay.discount(s.index);
            let mut y = replay.ret(s.index);
            if discount > 0.0 {
                let values = &q_next[k * n..(k + 1) * n];
                let value = if training.double_q {
                    values[greedy(&q_online[k * n..(k + 1) * n])]
                } else {
                    values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                };
                y += discount * value;
            }
            targets.push(y);
        }
        if training.q_learning_rate < 1.0 {
            online
                .q_values_batch(sampled.iter().map(|s| replay.obs(s.index)), scratch, q_next)
                .expect(valid);
            for (k, (s, y)) in sampled.iter().zip(targets.iter_mut()).enumerate() {
                let q = q_next[k * n + replay.action(s.index)];
                *y = q + training.q_learning_rate * (*y - q);
            }
        }
        let batch = sampled
            .iter()
            .zip(targets.iter())
            .map(|(s, &y)| (replay.obs(s.index), replay.action(s.index), y, s.weight));
        online.train(batch, scratch, td);
        for (s, &error) in sampled.iter().zip(td.iter()) {
            replay.update_priority(s.index, error);
        }
        self.updates += 1;
        let sync = self.config.training.target_sync_every;
        if sync > 0 && self.updates.is_multiple_of(sync) {
            self.target = Some(self.online.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_confirmation_stops_at_the_first_episode_after_which_the_bar_is_out_of_reach() {
        // 100 episodes of at most 500 against a bar of 490: a shortfall of 1000 in all is allowed, so
        // two episodes returning 0 settle it, and a policy returning 500 runs all 100.
        let mut run = 0;
        let failing = confirm_by(100, 500.0, Some(490.0), |_| {
            run += 1;
            0.0
        });
        assert_eq!((failing, run), (None, 2));
        let mut run = 0;
        let passing = confirm_by(100, 500.0, Some(490.0), |_| {
            run += 1;
            500.0
        });
        assert_eq!((passing, run), (Some(500.0), 100));
    }
}
