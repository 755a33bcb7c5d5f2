//! The Q-learning loop: ε-greedy steps in the environment, n-step transitions into replay, batches of
//! targets from the target approximator, and the learning statistics of each episode. Greedy
//! evaluation runs through [`super::eval`]; checkpoints are [`super::checkpoint`]'s.
//!
//! Targets: y = R + d · max_a Q_target(s′, a), where R is the (n-step) return and d the stored
//! discount (0 after termination, γᵏ otherwise, so truncated episodes still bootstrap). With double Q
//! the online approximator picks a and the target values it. With `q_learning_rate` α < 1 the target is
//! softened to Q(s, a) + α·(y − Q(s, a)) as in the thesis's eq. 3.4. With `action_gap` κ > 0 (advantage
//! learning) y is first lowered by κ·(max_b Q_target(s, b) − Q_target(s, a)).
//!
//! Everything random is drawn from seeded generators, so the same configuration gives the same
//! episodes, run after run.

use std::collections::VecDeque;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use super::approximator::{Approximator, greedy};
pub use super::checkpoint::{BestPolicy, Checkpoint, CheckpointDecodeError, CheckpointError};
use super::config::{AgentConfig, CONFIRM_SEED_OFFSET, ConfigError, ValidConfig};
use super::eval::{self, EvaluationReport, confirm, warmup_observations};
use super::lane::{Lane, LaneState};
use super::replay::{NStep, Replay, Sampled};
use super::snapshots::SnapshotPool;
use crate::encode::EncoderConfig;
use crate::env::{EnvError, EnvKind, EnvSource, EnvSpec, Environment, StepOutcome};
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
    /// The sub-environment it ran on, with several (`training.envs`); absent with one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sub_env: Option<u32>,
    /// What the learner did during the episode (absent in records from before they were kept).
    #[serde(default, flatten)]
    pub learning: LearningStats,
}

/// The scalars people debug learning with (CleanRL's and TensorBoard's habit), per episode.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct LearningStats {
    /// Mean |TD error| (target − Q, in return units) of the samples of the episode's updates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub td_error: Option<f64>,
    /// Mean of max_a Q(s, a) at the states where the agent acted greedily.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_max_q: Option<f64>,
    /// Tsetlin machines: mean literals a clause includes, at the episode's end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub literals_per_clause: Option<f64>,
    /// Tsetlin machines: share of clauses firing on the last observations, at the episode's end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub firing_share: Option<f64>,
}

/// Sums behind an episode's [`LearningStats`].
#[derive(Debug, Clone, Copy, Default)]
struct LearningSums {
    td: f64,
    td_samples: u64,
    max_q: f64,
    greedy_steps: u64,
}

/// Observations the clause statistics of an episode are measured on (the last ones in replay).
const CLAUSE_STATS_OBSERVATIONS: usize = 32;

/// An agent in training: environment, approximators, replay and counters.
pub struct Trainer {
    config: ValidConfig,
    spec: &'static EnvSpec,
    /// Where the training and evaluation episodes run.
    source: EnvSource,
    /// The sub-environments stepped together (`training.envs`; one lane without a vector).
    lanes: Vec<Lane>,
    /// Episodes a vector step ended that [`Self::step`] has not returned yet.
    pending: VecDeque<EpisodeReport>,
    /// The machines still wait for the warm-up observations their encoder is fitted on (a remote
    /// environment's, drawn at the first step, when a client is there to give them).
    needs_warmup: bool,
    online: Approximator,
    target: Option<Approximator>,
    best: Option<BestPolicy>,
    /// The learner's snapshots the acting policy pools (`selection.average_snapshots`).
    snapshots: SnapshotPool,
    /// Greedy steps of its evaluations and confirmations so far (`selection.eval_share`).
    greedy_steps: u64,
    replay: Replay,
    rng: TmRng,
    episodes: u64,
    steps: u64,
    updates: u64,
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
    /// What the learner did in the episode under way.
    learning: LearningSums,
    /// The actions of the vector step under way, one per lane (kept to reuse its allocation).
    actions: Vec<usize>,
    /// The lanes whose episodes the vector step under way ended, with their last outcome.
    ended: Vec<(usize, StepOutcome)>,
}

impl Trainer {
    /// A trainer for a configuration (validated here) of an embedded environment.
    pub fn new(config: AgentConfig) -> Result<Self, ConfigError> {
        let config = ValidConfig::parse(config)?;
        let source = EnvSource::Embedded(config.spec());
        Self::build(config, source)
    }

    /// A trainer for a validated configuration whose episodes run on `source`. An encoder fitted on
    /// warm-up observations is fitted now for an embedded environment, and at the first step for a
    /// remote one (its client may not be connected yet).
    pub fn build(config: ValidConfig, source: EnvSource) -> Result<Self, ConfigError> {
        let spec = config.spec();
        let remote = spec.kind == EnvKind::Remote;
        let warmup = if remote {
            Vec::new()
        } else {
            Self::warmup(&config, &source).map_err(|e| ConfigError {
                field: "env".into(),
                message: e.to_string(),
            })?
        };
        let online = Approximator::build(&config, &warmup)?;
        let target = config.training.has_target().then(|| online.clone());
        let envs = source
            .make_training(config.training.envs)
            .map_err(|e| ConfigError {
                field: "env".into(),
                message: e.to_string(),
            })?;
        let dim = spec.obs_dim();
        let fresh_lane = |env: &dyn Environment| LaneState {
            nstep: NStep::new(config.training.n_step, config.gamma, dim),
            episode_return: 0.0,
            episode_steps: 0,
            obs: vec![0.0; dim],
            env: env.snapshot(),
        };
        let lanes = envs[1..]
            .iter()
            .map(|env| fresh_lane(env.as_ref()))
            .collect();
        let fresh = Checkpoint {
            nstep: NStep::new(config.training.n_step, config.gamma, dim),
            rng: TmRng::seed_from_u64(config.seed ^ 0x0c1a_05a1),
            episodes: 0,
            steps: 0,
            updates: 0,
            episode_return: 0.0,
            episode_steps: 0,
            obs: vec![0.0; dim],
            env: envs[0].snapshot(),
            lanes,
            best: None,
            snapshots: Vec::new(),
            greedy_steps: 0,
            replay: None,
            online,
            target,
            config,
        };
        let replay = Replay::new(
            fresh.config.replay.clone(),
            dim,
            fresh.config.training.reservoir(),
        );
        let mut trainer = Self::assemble(spec, fresh, replay, envs, source);
        trainer.needs_warmup = remote && trainer.fits_on_warmup();
        Ok(trainer)
    }

    /// Whether the configured encoder is fitted on warm-up observations.
    fn fits_on_warmup(&self) -> bool {
        matches!(
            self.config.approximator.tm_parts(),
            Some((EncoderConfig::QuantileThermometer { .. }, _, _))
        )
    }

    /// The warm-up observations the configured encoder is fitted on (none for other encoders).
    fn warmup(config: &ValidConfig, source: &EnvSource) -> Result<Vec<Vec<f32>>, EnvError> {
        match config.approximator.tm_parts() {
            Some((EncoderConfig::QuantileThermometer { warmup_steps, .. }, _, _)) => {
                warmup_observations(source, *warmup_steps, config.seed.wrapping_add(7_777))
            }
            _ => Ok(Vec::new()),
        }
    }

    /// A checkpoint of the whole trainer, with or without the replay memory.
    pub fn checkpoint(&self, include_replay: bool) -> Checkpoint {
        Checkpoint {
            config: self.config.clone(),
            online: self.online.clone(),
            target: self.target.clone(),
            replay: include_replay.then(|| self.replay.clone()),
            nstep: self.lanes[0].nstep.clone(),
            rng: self.rng.clone(),
            episodes: self.episodes,
            steps: self.steps,
            updates: self.updates,
            episode_return: self.lanes[0].episode_return,
            episode_steps: self.lanes[0].episode_steps,
            obs: self.lanes[0].obs.clone(),
            env: self.lanes[0].env.snapshot(),
            lanes: self.lanes[1..].iter().map(Lane::state).collect(),
            best: self.best.clone(),
            snapshots: self.snapshots.members().to_vec(),
            greedy_steps: self.greedy_steps,
        }
    }

    /// A trainer that continues from a checkpoint, after checking that every part fits the
    /// configuration (a corrupt checkpoint is an error, never a panic later).
    pub fn from_checkpoint(
        mut checkpoint: Checkpoint,
        source: EnvSource,
    ) -> Result<Self, CheckpointError> {
        let config = &checkpoint.config;
        let spec = config.spec();
        if source.spec() != spec {
            return Err(CheckpointError::Environment(EnvError::InvalidState {
                env: spec.name,
                reason: format!("the checkpoint is of {}", source.spec().name),
            }));
        }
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
        for snapshot in &checkpoint.snapshots {
            snapshot
                .check_integrity(spec)
                .map_err(CheckpointError::Snapshot)?;
            if snapshot.kind() != config.approximator.kind()
                || !snapshot.machines_match(&config.approximator)
                || snapshot.encoder() != checkpoint.online.encoder()
            {
                return Err(CheckpointError::SnapshotMachines);
            }
        }
        let dim = spec.obs_dim();
        let replay = match checkpoint.replay.take() {
            Some(replay) => {
                replay.check_integrity(dim, config.training.reservoir())?;
                replay
            }
            None => Replay::new(config.replay.clone(), dim, config.training.reservoir()),
        };
        if checkpoint.lanes.len() + 1 != config.training.envs {
            return Err(CheckpointError::Lanes);
        }
        let mut envs = source.make_training(config.training.envs)?;
        let lane_zero = (&checkpoint.nstep, &checkpoint.obs, &checkpoint.env);
        let others = checkpoint.lanes.iter().map(|l| (&l.nstep, &l.obs, &l.env));
        for ((nstep, obs, snapshot), env) in std::iter::once(lane_zero).chain(others).zip(&mut envs)
        {
            nstep.check_integrity(config.training.n_step, dim)?;
            if obs.len() != dim || obs.iter().any(|x| !x.is_finite()) {
                return Err(CheckpointError::Observation);
            }
            env.restore(snapshot)?;
        }
        let mut trainer = Self::assemble(spec, checkpoint, replay, envs, source);
        for lane in &mut trainer.lanes {
            if !lane.env.is_running() && lane.episode_steps > 0 {
                // A remote episode cannot be continued: it ends here, unrecorded.
                lane.abandon();
            }
        }
        trainer.needs_warmup =
            spec.kind == EnvKind::Remote && trainer.steps == 0 && trainer.fits_on_warmup();
        Ok(trainer)
    }

    /// A trainer from a checked state (its replay memory given apart, its environments restored:
    /// one per lane, lane 0's state at the checkpoint's top level). Sub-environment i's first reset
    /// takes seed + i, as Gymnasium seeds a vector's reset.
    fn assemble(
        spec: &'static EnvSpec,
        state: Checkpoint,
        replay: Replay,
        envs: Vec<Box<dyn Environment>>,
        source: EnvSource,
    ) -> Self {
        let first = state.steps == 0 && state.episodes == 0;
        let lane_zero = LaneState {
            nstep: state.nstep,
            episode_return: state.episode_return,
            episode_steps: state.episode_steps,
            obs: state.obs,
            env: state.env,
        };
        let lanes = std::iter::once(lane_zero)
            .chain(state.lanes)
            .zip(envs)
            .enumerate()
            .map(|(i, (lane, env))| {
                Lane::restore(lane, env, first, state.config.seed.wrapping_add(i as u64))
            })
            .collect();
        Self {
            source,
            lanes,
            pending: VecDeque::new(),
            needs_warmup: false,
            replay,
            rng: state.rng,
            episodes: state.episodes,
            steps: state.steps,
            updates: state.updates,
            started: Instant::now(),
            scratch: state.online.scratch(),
            q: vec![0.0; spec.n_actions()],
            q_next: Vec::new(),
            q_online: Vec::new(),
            synced_at: u64::MAX,
            sampled: Vec::new(),
            targets: Vec::new(),
            td: Vec::new(),
            learning: LearningSums::default(),
            actions: Vec::new(),
            ended: Vec::new(),
            online: state.online,
            target: state.target,
            best: state.best,
            snapshots: SnapshotPool::restore(state.snapshots, &state.config.selection),
            greedy_steps: state.greedy_steps,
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
            _ => self.acting(),
        }
    }

    /// The policy acting greedily on the learner's behalf (evaluated, confirmed and, without a kept
    /// best, served): the pool of its last snapshots with `selection.average_snapshots`, else the
    /// approximator being trained.
    pub fn acting(&self) -> &Approximator {
        self.snapshots.acting(&self.online)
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
    pub fn consider(&mut self, evaluation: &EvaluationReport) -> Result<bool, EnvError> {
        let selection = &self.config.selection;
        if !selection.keep_best {
            return Ok(false);
        }
        let bar = self
            .best
            .as_ref()
            .map(|b| b.confirmed_return.unwrap_or(b.evaluation.mean_return));
        if bar.is_some_and(|bar| bar >= evaluation.mean_return) {
            return Ok(false);
        }
        let confirmed_return = match selection.confirm_episodes {
            0 => None,
            episodes => {
                let seed = self.config.eval_seed.wrapping_add(CONFIRM_SEED_OFFSET);
                let confirmation = confirm(self.acting(), &self.source, episodes, seed, bar)?;
                self.greedy_steps += confirmation.steps;
                let Some(confirmed) = confirmation.mean_return else {
                    return Ok(false);
                };
                Some(confirmed)
            }
        };
        self.best = Some(BestPolicy {
            approximator: self.acting().clone(),
            evaluation: evaluation.clone(),
            confirmed_return,
        });
        Ok(true)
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

    /// Greedy evaluation of the acting policy ([`Self::acting`]) on the configured evaluation seeds;
    /// its steps count against `selection.eval_share`.
    pub fn evaluate(&mut self, episodes: u32) -> Result<EvaluationReport, EnvError> {
        let seed = self.config.eval_seed;
        let evaluation = eval::evaluate(self.acting(), &self.source, episodes, seed, &|| false)?;
        self.greedy_steps += evaluation.steps;
        Ok(evaluation.report(self.episodes, self.steps))
    }

    /// Whether an evaluation fits `selection.eval_share`: the greedy steps so far are within the
    /// share of the training steps (always without a share). An evaluation may overdraw the budget;
    /// the next one then waits until training has earned it back.
    pub fn evaluation_affordable(&self) -> bool {
        self.config
            .selection
            .eval_share
            .is_none_or(|share| self.greedy_steps as f64 <= share * self.steps as f64)
    }

    /// Greedy steps its evaluations and confirmations have taken.
    pub fn greedy_steps(&self) -> u64 {
        self.greedy_steps
    }

    /// Where this trainer's episodes run.
    pub fn source(&self) -> &EnvSource {
        &self.source
    }

    /// Ends the episodes under way without reports (see [`Lane::abandon`]); the next step resets.
    fn abandon_episodes(&mut self) {
        self.lanes.iter_mut().for_each(Lane::abandon);
    }

    /// Prepares a training job: an episode under way that cannot go on (its remote client left, and
    /// the job steps through another one) ends here unrecorded, as a lost client's does, so the job's
    /// first step resets on the connection it has.
    pub fn begin_job(&mut self) {
        for lane in &mut self.lanes {
            if lane.next_reset.is_none() && !lane.env.is_running() {
                lane.abandon();
            }
        }
    }

    /// Starts the next episode on every lane whose last one ended, and fits a remote encoder first
    /// if it waits for its warm-up.
    fn ensure_episodes(&mut self) -> Result<(), EnvError> {
        if self.needs_warmup {
            let warmup = Self::warmup(&self.config, &self.source)?;
            let online = Approximator::build(&self.config, &warmup)
                .expect("the configuration was built once");
            self.target = self.config.training.has_target().then(|| online.clone());
            self.scratch = online.scratch();
            self.online = online;
            self.needs_warmup = false;
        }
        for lane in &mut self.lanes {
            if let Some(seed) = lane.next_reset {
                lane.env.begin_reset(seed);
            }
        }
        self.lanes.iter_mut().try_for_each(Lane::ensure_episode)
    }

    /// Whether episodes a vector step ended are still to be returned by [`Self::step`] (a job neither
    /// ends nor checkpoints before they are).
    pub fn has_pending_episodes(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Takes one environment step (and trains when the cadence says so); returns the episode's report
    /// when this step ended it. With several sub-environments (`training.envs`) one vector step
    /// steps them all, and the episodes it ended are returned one per call before the next vector
    /// step. An environment that fails (a remote client that left or stopped answering) ends the
    /// episodes under way unrecorded; the next step starts new ones.
    pub fn step(&mut self) -> Result<Option<EpisodeReport>, EnvError> {
        if let Some(report) = self.pending.pop_front() {
            return Ok(Some(report));
        }
        // A reset that failed leaves the pending one as it was (the first episode keeps its seed).
        self.ensure_episodes()?;
        let training = &self.config.training;
        let epsilon =
            if training.random_until_learning_starts && self.steps < training.learning_starts {
                1.0
            } else {
                self.epsilon()
            };
        let n_actions = self.spec.n_actions();
        let width = self.lanes.len() as u64;
        let mut actions = std::mem::take(&mut self.actions);
        actions.clear();
        for lane in &self.lanes {
            if lane.idle {
                // Its environment ignores this step's action (it starts the next episode).
                actions.push(0);
                continue;
            }
            let action = if self.rng.random::<f64>() < epsilon {
                self.rng.random_range(0..n_actions)
            } else {
                self.online
                    .q_values_with(&lane.obs, &mut self.scratch, &mut self.q)
                    .expect("environment observations are valid");
                let action = greedy(&self.q);
                self.learning.max_q += self.q[action];
                self.learning.greedy_steps += 1;
                action
            };
            actions.push(action);
        }
        // Training rounds are counted in vector steps, as Stable-Baselines3 counts `train_freq` with
        // a vector of environments; `learning_starts` in environment steps.
        let training = &self.config.training;
        let vector_steps = self.steps / width + 1;
        let trains = !training.per_episode
            && self.steps + width >= training.learning_starts
            && vector_steps.is_multiple_of(training.train_every);
        let overlap = training.overlap_env_step;
        // Every step is begun before any is awaited, so a remote vector's are sent as one call.
        for (lane, &action) in self.lanes.iter_mut().zip(&actions) {
            lane.env.begin_step(action);
        }
        if overlap && trains {
            self.train_round();
        }
        let steps_before = self.steps;
        let mut ended = std::mem::take(&mut self.ended);
        ended.clear();
        for (index, (lane, &action)) in self.lanes.iter_mut().zip(&actions).enumerate() {
            let outcome = match lane.env.step(action) {
                Ok(outcome) => outcome,
                Err(e) => {
                    self.actions = actions;
                    self.ended = ended;
                    self.abandon_episodes();
                    return Err(e);
                }
            };
            self.steps += 1;
            if std::mem::take(&mut lane.idle) {
                // The step that started the lane's next episode: nothing to learn from.
                lane.obs.copy_from_slice(lane.env.observation());
                continue;
            }
            lane.next_obs.copy_from_slice(lane.env.observation());
            let Lane {
                nstep,
                obs,
                next_obs,
                ..
            } = lane;
            let replay = &mut self.replay;
            nstep.push(
                obs,
                action,
                outcome.reward,
                outcome.terminated,
                outcome.truncated,
                |t| replay.push(t.obs, t.action, t.ret, next_obs, t.discount),
            );
            lane.episode_return += outcome.reward;
            lane.episode_steps += 1;
            std::mem::swap(&mut lane.obs, &mut lane.next_obs);
            if outcome.done() {
                ended.push((index, outcome));
            }
        }
        self.actions = actions;
        if trains && !overlap {
            self.train_round();
        }
        // Synced by the step clock (when a vector step passes a multiple of it), skipping copies of
        // an online approximator unchanged since the last.
        let sync_steps = self.config.training.target_sync_steps;
        if sync_steps > 0
            && self.steps / sync_steps != steps_before / sync_steps
            && self.synced_at != self.updates
        {
            self.target = Some(self.online.clone());
            self.synced_at = self.updates;
        }
        for &(index, outcome) in &ended {
            let report = self.end_episode(index, outcome, epsilon);
            self.pending.push_back(report);
        }
        self.ended = ended;
        Ok(self.pending.pop_front())
    }

    /// Records the end of lane `index`'s episode (its last step's `outcome`): the report, a training
    /// round for per-episode training, the snapshot pool; the lane resets at the next step.
    fn end_episode(&mut self, index: usize, outcome: StepOutcome, epsilon: f64) -> EpisodeReport {
        self.episodes += 1;
        let lane = &self.lanes[index];
        let mut report = EpisodeReport {
            episode: self.episodes,
            episode_return: lane.episode_return,
            steps: lane.episode_steps,
            total_steps: self.steps,
            epsilon,
            win: self.spec.win.is_win(
                self.spec,
                outcome.terminated,
                outcome.truncated,
                lane.episode_return,
            ),
            wall_s: self.started.elapsed().as_secs_f64(),
            time: Some(Timestamp::now()),
            sub_env: (self.lanes.len() > 1).then_some(index as u32),
            learning: LearningStats::default(),
        };
        let training = &self.config.training;
        if training.per_episode && self.steps >= training.learning_starts {
            self.train_round();
        }
        report.learning = self.learning_stats();
        self.snapshots
            .after_episode(self.episodes, &self.online, &self.config.selection);
        let lane = &mut self.lanes[index];
        lane.episode_return = 0.0;
        lane.episode_steps = 0;
        lane.next_reset = Some(None);
        report
    }

    /// Runs steps until the current episode ends.
    pub fn run_episode(&mut self) -> Result<EpisodeReport, EnvError> {
        loop {
            if let Some(report) = self.step()? {
                return Ok(report);
            }
        }
    }

    /// The episode's [`LearningStats`], starting the sums afresh.
    fn learning_stats(&mut self) -> LearningStats {
        let sums = std::mem::take(&mut self.learning);
        let mean = |sum: f64, n: u64| (n > 0).then(|| sum / n as f64);
        let clauses = super::interpret::clause_stats(
            &self.online,
            self.replay.recent_obs(CLAUSE_STATS_OBSERVATIONS),
        );
        LearningStats {
            td_error: mean(sums.td, sums.td_samples),
            mean_max_q: mean(sums.max_q, sums.greedy_steps),
            literals_per_clause: clauses.map(|c| c.literals_per_clause),
            firing_share: clauses.map(|c| c.firing_share),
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
        if training.action_gap > 0.0 {
            // Advantage learning: an action is held below the greedy one by what the target
            // approximator says it loses there.
            bootstrap
                .q_values_batch(
                    sampled.iter().map(|s| replay.obs(s.index)),
                    scratch,
                    q_online,
                )
                .expect(valid);
            for (k, (s, y)) in sampled.iter().zip(targets.iter_mut()).enumerate() {
                let here = &q_online[k * n..(k + 1) * n];
                *y = widen_action_gap(*y, here, replay.action(s.index), training.action_gap);
            }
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
        self.learning.td += td.iter().map(|e| e.abs()).sum::<f64>();
        self.learning.td_samples += td.len() as u64;
        self.updates += 1;
        let sync = self.config.training.target_sync_every;
        if sync > 0 && self.updates.is_multiple_of(sync) {
            self.target = Some(self.online.clone());
        }
    }
}

/// Advantage learning's target: `y` lowered by `kappa` times what `action` loses against the best
/// action in `values` (the target approximator's values of the transition's state).
fn widen_action_gap(y: f64, values: &[f64], action: usize, kappa: f64) -> f64 {
    let best = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    y - kappa * (best - values[action])
}

#[cfg(test)]
mod tests {
    use super::widen_action_gap;

    #[test]
    fn advantage_learning_lowers_only_what_the_greedy_action_beats() {
        let values = [2.0, 5.0, 4.0];
        // The greedy action's target is untouched; the others lose κ times their gap.
        assert_eq!(widen_action_gap(7.0, &values, 1, 0.5), 7.0);
        assert_eq!(widen_action_gap(7.0, &values, 0, 0.5), 5.5);
        assert_eq!(widen_action_gap(7.0, &values, 2, 0.5), 6.5);
        assert_eq!(widen_action_gap(7.0, &values, 0, 0.0), 7.0);
    }

    #[test]
    fn at_its_fixed_point_a_worse_action_sits_one_over_one_minus_kappa_further_below() {
        // Iterating Q(a) ← r(a) − κ·(max_b Q(b) − Q(a)) for a one-step bandit whose better action
        // pays 1 more than the other: the gap settles at 1/(1 − κ) instead of 1.
        let kappa = 0.8;
        let rewards = [0.0, 1.0];
        let mut q = [0.0, 0.0];
        for _ in 0..500 {
            q = [0, 1].map(|a| widen_action_gap(rewards[a], &q, a, kappa));
        }
        assert!((q[1] - q[0] - 1.0 / (1.0 - kappa)).abs() < 1e-9, "{q:?}");
    }
}
