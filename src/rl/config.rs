//! An agent's full configuration: environment, approximator, encoder, replay, exploration, targets and
//! cadence. This is the JSON the REST API and `clausal train --config` take; every field has a default
//! except the environment and approximator, and [`AgentConfig::validate`] explains what is wrong.
//!
//! [`ValidConfig`] is a configuration that passed validation, parsed once at the edge: the trainer,
//! the hub and checkpoints hold only that type, so nothing validates twice and nothing runs on a
//! configuration that was never checked.

use serde::{Deserialize, Serialize};

use super::replay::{MAX_CAPACITY, ReplayConfig, TerminalReservoir};
use super::schedule::Schedule;
use crate::encode::EncoderConfig;
use crate::env::{self, EnvSource, EnvSpec, RemoteDecl, RemoteLink};
use crate::tm::{FeedbackRule, MAX_CLAUSES, MAX_THRESHOLD, TmConfig};

pub use super::config_error::ConfigError;

fn error(field: &str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field: field.to_string(),
        message: message.into(),
    }
}

/// Tsetlin-machine hyperparameters of an agent (the Q range, seed and weighting come from the agent).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TmParams {
    /// Clauses per machine.
    pub clauses: usize,
    /// Vote threshold T.
    #[serde(rename = "T")]
    pub threshold: u32,
    /// Specificity.
    pub s: f64,
    /// Automaton states (a power of two).
    pub states: u32,
    /// Boost true-positive feedback.
    pub boost_true_positive: bool,
    /// Literal budget per clause.
    pub max_included_literals: Option<u32>,
    /// Feedback probability rule.
    pub feedback: FeedbackRule,
    /// Cap on the feedback probability.
    pub feedback_cap: f64,
    /// Largest weight magnitude.
    pub weight_cap: u32,
    /// Votes count down from the top of the Q range, so that an untrained machine predicts the
    /// highest Q-value (optimistic initialization: actions not yet tried look best, which is what
    /// makes the agent try them); a firing clause then lowers Q.
    pub optimistic: bool,
    /// The feedback error is the one of the predicted value (see the machine's `predicted_error`):
    /// bootstrapped targets read predictions, so the machine is fit in the same terms.
    pub predicted_error: bool,
}

impl Default for TmParams {
    fn default() -> Self {
        let d = TmConfig::default();
        Self {
            clauses: d.clauses,
            threshold: d.threshold,
            s: d.s,
            states: d.states,
            boost_true_positive: d.boost_true_positive,
            max_included_literals: d.max_included_literals,
            feedback: d.feedback,
            feedback_cap: d.feedback_cap,
            weight_cap: d.weight_cap,
            optimistic: false,
            predicted_error: d.predicted_error,
        }
    }
}

impl TmParams {
    /// The machine configuration for a Q range, weighting and seed.
    pub fn machine(&self, q_range: [f64; 2], weighted: bool, seed: u64) -> TmConfig {
        TmConfig {
            clauses: self.clauses,
            threshold: self.threshold,
            s: self.s,
            states: self.states,
            boost_true_positive: self.boost_true_positive,
            max_included_literals: self.max_included_literals,
            feedback: self.feedback,
            feedback_cap: self.feedback_cap,
            weighted,
            weight_cap: self.weight_cap,
            predicted_error: self.predicted_error,
            y_min: q_range[usize::from(self.optimistic)],
            y_max: q_range[usize::from(!self.optimistic)],
            seed,
        }
    }
}

/// Which Q-function approximator, with its own settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ApproximatorConfig {
    /// One plain RTM per action.
    Rtm {
        /// Observation binarizer.
        encoder: EncoderConfig,
        /// Machine hyperparameters.
        #[serde(default)]
        tm: TmParams,
        /// Q range the votes map onto; eq. 4.1 when absent.
        #[serde(default)]
        q_range: Option<[f64; 2]>,
    },
    /// One integer-weighted RTM per action.
    IwRtm {
        /// Observation binarizer.
        encoder: EncoderConfig,
        /// Machine hyperparameters.
        #[serde(default)]
        tm: TmParams,
        /// Q range the votes map onto; eq. 4.1 when absent.
        #[serde(default)]
        q_range: Option<[f64; 2]>,
    },
    /// One clause bank shared by all actions, a signed weight per clause and action.
    MultiOutput {
        /// Observation binarizer.
        encoder: EncoderConfig,
        /// Machine hyperparameters.
        #[serde(default)]
        tm: TmParams,
        /// Q range the votes map onto; eq. 4.1 when absent.
        #[serde(default)]
        q_range: Option<[f64; 2]>,
    },
    /// Q(s, a) = V(s) + A(s, a): a state-value machine, and one clause bank shared by all actions for
    /// bounded advantages. The value machine learns the (n-step) target itself; the advantage bank
    /// learns what the value leaves, on its own narrow range, so the small differences between
    /// actions that decide the greedy action get the advantage bank's whole vote resolution.
    Dueling {
        /// Observation binarizer.
        encoder: EncoderConfig,
        /// The advantage bank's hyperparameters.
        #[serde(default)]
        tm: TmParams,
        /// The value machine's Q range; eq. 4.1 when absent.
        #[serde(default)]
        q_range: Option<[f64; 2]>,
        /// The value machine's hyperparameters.
        #[serde(default)]
        value: TmParams,
        /// Advantages lie in [−advantage_range, advantage_range].
        #[serde(default = "default_advantage_range")]
        advantage_range: f64,
    },
    /// An MLP Q-network (the DQN baseline).
    Mlp {
        /// Hidden layer widths.
        #[serde(default = "default_hidden")]
        hidden: Vec<usize>,
        /// Adam learning rate.
        #[serde(default = "default_lr")]
        learning_rate: f64,
        /// Gradient-norm clip.
        #[serde(default = "default_grad_norm")]
        max_grad_norm: f64,
        /// How observations are scaled before the first layer.
        #[serde(default)]
        input_scaling: InputScaling,
    },
}

/// How an MLP scales observations before its first layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputScaling {
    /// Raw observations, as Stable-Baselines3's DQN sees them (the rl-zoo settings use no
    /// normalisation).
    #[default]
    None,
    /// Each feature divided by the largest magnitude of its default encoder range.
    Ranges,
}

fn default_advantage_range() -> f64 {
    20.0
}

fn default_hidden() -> Vec<usize> {
    vec![64, 64]
}
fn default_lr() -> f64 {
    1e-3
}
fn default_grad_norm() -> f64 {
    10.0
}

impl ApproximatorConfig {
    /// A short name of the approximator kind (`rtm`, `iw_rtm`, `multi_output`, `dueling`, `mlp`).
    pub fn kind(&self) -> &'static str {
        match self {
            ApproximatorConfig::Rtm { .. } => "rtm",
            ApproximatorConfig::IwRtm { .. } => "iw_rtm",
            ApproximatorConfig::MultiOutput { .. } => "multi_output",
            ApproximatorConfig::Dueling { .. } => "dueling",
            ApproximatorConfig::Mlp { .. } => "mlp",
        }
    }

    /// The value machine's hyperparameters and the advantage range of a dueling approximator.
    pub fn dueling_parts(&self) -> Option<(&TmParams, f64)> {
        match self {
            ApproximatorConfig::Dueling {
                value,
                advantage_range,
                ..
            } => Some((value, *advantage_range)),
            _ => None,
        }
    }

    /// The hyperparameters of each Tsetlin machine an agent of `n_actions` actions builds (one per
    /// action, one shared bank, or the value and advantage machines); none for the MLP.
    pub fn machine_params(&self, n_actions: usize) -> Vec<&TmParams> {
        match self {
            ApproximatorConfig::Rtm { tm, .. } | ApproximatorConfig::IwRtm { tm, .. } => {
                vec![tm; n_actions]
            }
            ApproximatorConfig::MultiOutput { tm, .. } => vec![tm],
            ApproximatorConfig::Dueling { tm, value, .. } => vec![tm, value],
            ApproximatorConfig::Mlp { .. } => Vec::new(),
        }
    }

    /// The most snapshots of this approximator's machines one pool may hold
    /// (`selection.average_snapshots`): K copies keep each machine within [`MAX_CLAUSES`] clauses
    /// and T ≤ [`MAX_THRESHOLD`], and the agent within [`MAX_CLAUSES_TIMES_ACTIONS`] clauses in all;
    /// none for the MLP, which has no clauses to pool.
    pub fn max_pooled_snapshots(&self, n_actions: usize) -> Option<usize> {
        let machines = self.machine_params(n_actions);
        if machines.is_empty() {
            return None;
        }
        let total: usize = machines.iter().map(|m| m.clauses).sum();
        machines
            .iter()
            .map(|m| {
                (MAX_CLAUSES / m.clauses.max(1)).min((MAX_THRESHOLD / m.threshold.max(1)) as usize)
            })
            .fold(MAX_CLAUSES_TIMES_ACTIONS / total.max(1), usize::min)
            .into()
    }

    /// The encoder, mutable, when this is a Tsetlin machine.
    pub fn encoder_mut(&mut self) -> Option<&mut EncoderConfig> {
        match self {
            ApproximatorConfig::Rtm { encoder, .. }
            | ApproximatorConfig::IwRtm { encoder, .. }
            | ApproximatorConfig::MultiOutput { encoder, .. }
            | ApproximatorConfig::Dueling { encoder, .. } => Some(encoder),
            ApproximatorConfig::Mlp { .. } => None,
        }
    }

    /// The Tsetlin-machine hyperparameters, mutable, when this is a Tsetlin machine.
    pub fn tm_params_mut(&mut self) -> Option<&mut TmParams> {
        match self {
            ApproximatorConfig::Rtm { tm, .. }
            | ApproximatorConfig::IwRtm { tm, .. }
            | ApproximatorConfig::MultiOutput { tm, .. }
            | ApproximatorConfig::Dueling { tm, .. } => Some(tm),
            ApproximatorConfig::Mlp { .. } => None,
        }
    }

    /// The Tsetlin-machine parts, when this is a Tsetlin machine.
    pub fn tm_parts(&self) -> Option<(&EncoderConfig, &TmParams, Option<[f64; 2]>)> {
        match self {
            ApproximatorConfig::Rtm {
                encoder,
                tm,
                q_range,
            }
            | ApproximatorConfig::IwRtm {
                encoder,
                tm,
                q_range,
            }
            | ApproximatorConfig::MultiOutput {
                encoder,
                tm,
                q_range,
            }
            | ApproximatorConfig::Dueling {
                encoder,
                tm,
                q_range,
                ..
            } => Some((encoder, tm, *q_range)),
            ApproximatorConfig::Mlp { .. } => None,
        }
    }
}

/// When and how learning happens.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainingConfig {
    /// Environment steps before the first update.
    pub learning_starts: u64,
    /// Environment steps between training rounds.
    pub train_every: u64,
    /// Transitions per sampled batch.
    pub batch_size: usize,
    /// Batches per training round.
    pub updates_per_train: usize,
    /// Train once after each episode instead of every `train_every` steps (thesis Algorithm 2).
    pub per_episode: bool,
    /// n of n-step returns.
    pub n_step: usize,
    /// Copy the online approximator to the target one every this many batches (0: no target copy,
    /// bootstrap from the online approximator, unless `target_sync_steps` is set).
    pub target_sync_every: u64,
    /// Or copy it every this many environment steps, as Stable-Baselines3's `target_update_interval`
    /// does (checked after every step); at most one of the two is non-zero.
    pub target_sync_steps: u64,
    /// Act uniformly at random until `learning_starts` steps, as Stable-Baselines3 does, instead of
    /// following the ε schedule from the first step.
    pub random_until_learning_starts: bool,
    /// Double Q-learning: the online approximator picks the bootstrap action, the target values it.
    pub double_q: bool,
    /// α of eq. 3.4: the target is Q + α·(y − Q); 1 regresses straight onto y.
    pub q_learning_rate: f64,
    /// κ of advantage learning (Bellemare et al., 2016, "Increasing the action gap"): the target is
    /// lowered by κ·(max_b Q_target(s, b) − Q_target(s, a)), so an action worse than the greedy one
    /// settles 1/(1 − κ) times further below it and approximation noise flips fewer greedy choices.
    /// 0 is plain Q-learning.
    pub action_gap: f64,
    /// Terminal transitions (their return ends in a termination) kept in a reservoir beside the
    /// replay memory, so they stay after the main memory has overwritten them (0: no reservoir).
    pub terminal_reservoir: usize,
    /// Share of each batch drawn from the terminal reservoir once it holds any, in [0, 1).
    pub terminal_share: f64,
    /// Train a step's round before its environment step instead of after it, so the round's batches
    /// cannot hold that step's transition (they are drawn from the memory as it was): a remote
    /// client then steps while the server learns, instead of one waiting for the other. The action
    /// is still chosen by the learner as it stands after the previous step's round.
    pub overlap_env_step: bool,
    /// Copies of the environment stepped together as one vector, as Gymnasium's `SyncVectorEnv`
    /// steps them: each vector step acts on every copy, puts their transitions into replay, and
    /// counts once for `train_every` (as Stable-Baselines3 counts `train_freq`); copy i's first reset
    /// takes seed + i. An episode that ends resets at the next vector step, so every copy acts at
    /// every step (Gymnasium's `SAME_STEP` autoreset). 1: one environment. A remote agent with
    /// K > 1 is served a vector of K by its client, one call per vector step.
    pub envs: usize,
}

impl TrainingConfig {
    /// The replay memory's terminal reservoir.
    pub fn reservoir(&self) -> TerminalReservoir {
        TerminalReservoir {
            capacity: self.terminal_reservoir,
            share: self.terminal_share,
        }
    }

    /// Whether targets come from a periodically synced target copy.
    pub fn has_target(&self) -> bool {
        self.target_sync_every > 0 || self.target_sync_steps > 0
    }
}

impl Default for TrainingConfig {
    fn default() -> Self {
        Self {
            learning_starts: 1000,
            train_every: 1,
            batch_size: 32,
            updates_per_train: 1,
            per_episode: false,
            n_step: 1,
            target_sync_every: 500,
            target_sync_steps: 0,
            random_until_learning_starts: false,
            double_q: false,
            q_learning_rate: 1.0,
            action_gap: 0.0,
            terminal_reservoir: 0,
            terminal_share: 0.0,
            overlap_env_step: false,
            envs: 1,
        }
    }
}

/// Everything that defines an agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentConfig {
    /// Gymnasium environment id of an embedded environment, or the name of a remote one.
    pub env: String,
    /// A remote environment's declaration: the agent's episodes are stepped by a client over its
    /// WebSocket instead of an embedded simulator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remote: Option<RemoteDecl>,
    /// Seed of everything random: environment resets, exploration, sampling, machines.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Discount γ.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// The Q-function approximator.
    pub approximator: ApproximatorConfig,
    /// Replay memory.
    #[serde(default = "default_replay")]
    pub replay: ReplayConfig,
    /// ε schedule.
    #[serde(default = "default_exploration")]
    pub exploration: Schedule,
    /// Learning cadence and targets.
    #[serde(default)]
    pub training: TrainingConfig,
    /// First seed of greedy evaluation episodes (episode i uses eval_seed + i).
    #[serde(default = "default_eval_seed")]
    pub eval_seed: u64,
    /// What evaluations decide: which policy is served and when training stops.
    #[serde(default)]
    pub selection: Selection,
}

/// What the greedy evaluations during training decide (rl-zoo's evaluation callback and SB3's
/// `StopTrainingOnRewardThreshold`). Both are off by default: the agent serves its latest policy and
/// trains its whole budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Selection {
    /// Serve the policy of the best evaluation so far (strictly better replaces it, as rl-zoo's best
    /// model), across training requests and restarts, while training goes on from the latest.
    pub keep_best: bool,
    /// End a training request as finished when an evaluation reaches the threshold.
    pub stop_when_solved: bool,
    /// The mean return that counts as solved; the environment's own threshold when absent.
    pub threshold: Option<f64>,
    /// With `keep_best` or `stop_when_solved`: evaluate every this many episodes (of the request's
    /// `eval_episodes` each) when a training request sets no cadence of its own (`eval_every` 0), as
    /// rl-zoo's evaluation callback does.
    pub eval_every: u64,
    /// With `keep_best`: an evaluation that beats the best so far is confirmed over this many more
    /// episodes on seeds of their own (from `eval_seed` + [`CONFIRM_SEED_OFFSET`]) and replaces the best
    /// only if its confirmation beats the best's (0: no confirmation); a confirmation stops as soon as
    /// it can no longer beat it. Periodic evaluations reuse the same start states, so the best of many
    /// of them overrates its policy; the confirmation does not.
    pub confirm_episodes: u32,
    /// Without `keep_best`: act greedily (evaluate and serve) with the pooled votes of the Tsetlin
    /// machines as they were at the last this many snapshots, one taken every `snapshot_every`
    /// episodes, instead of the machine being trained alone (0 or 1: the machine being trained).
    /// Training and its exploration still use the machine being trained; only the policy acting on
    /// its behalf is the pool, whose moves from one snapshot to the next are smaller than the
    /// learner's. With `keep_best` the agent serves its best evaluated machine instead (one
    /// machine, not K times its clauses) and takes no snapshots, so this applies only once
    /// `keep_best` is off.
    pub average_snapshots: u32,
    /// Episodes between the snapshots that `average_snapshots` pools.
    pub snapshot_every: u64,
    /// Serve a compact rule policy instead of the machine when it plays at least as well: after
    /// every training request that spends its budget (or ends solved), the served machine is
    /// distilled within these limits (as `POST …/policy` does, seeded by the agent's `seed`) and
    /// both are evaluated over the same 100 greedy episodes from `eval_seed` + 3 000 000. The agent
    /// then acts with the rules while they come from the machine it serves and scored at least as
    /// well as it there; otherwise with the machine. Absent: always the machine.
    pub distill: Option<Distill>,
    /// Bounds what evaluating costs training: the greedy steps of its evaluations (periodic, final,
    /// and keep-best confirmations) may be at most this share of its training steps so far, counted
    /// over the agent's life (and kept in its checkpoint); an evaluation the cadence asks for runs
    /// only while they are within it, and is skipped otherwise. Absent: every evaluation the cadence
    /// asks for runs. Through a remote client a greedy step costs a round trip, as a training step
    /// does, so this is what bounds the time evaluating takes there, at the price of fewer
    /// evaluations to choose the served policy from.
    pub eval_share: Option<f64>,
}
/// The largest `selection.eval_share`.
pub const MAX_EVAL_SHARE: f64 = 1000.0;

/// The limits of `selection.distill`'s compact policy (each field defaults as `POST …/policy`'s; its
/// defaults, checks and [`crate::rl::compact::Limits`] live with the compact policies).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Distill {
    /// Rules listed for each action, in 1..=1000.
    pub max_rules_per_action: usize,
    /// Interval conditions in each rule, in 1..=1000.
    pub max_conditions: usize,
    /// The narrowest interval a rule may give a feature, as a share of its range, in [0, 0.5).
    pub min_interval_share: f64,
}

/// How far the seeds of keep-best confirmations are from the agent's `eval_seed`.
pub const CONFIRM_SEED_OFFSET: u64 = 2_000_000;
/// Most episodes a keep-best confirmation runs.
pub const MAX_CONFIRM_EPISODES: u32 = 1000;

/// The most copies of an environment stepped together (`training.envs`).
pub const MAX_ENVS: usize = 256;
/// Most snapshots `selection.average_snapshots` may pool.
pub const MAX_AVERAGE_SNAPSHOTS: u32 = 16;

impl Default for Selection {
    fn default() -> Self {
        Self {
            keep_best: false,
            stop_when_solved: false,
            threshold: None,
            eval_every: 10,
            confirm_episodes: 0,
            average_snapshots: 0,
            snapshot_every: 5,
            distill: None,
            eval_share: None,
        }
    }
}

impl Selection {
    /// Whether evaluations decide anything (which policy is served, or when training stops).
    pub fn is_active(&self) -> bool {
        self.keep_best || self.stop_when_solved
    }

    /// How many snapshots the acting policy pools: `average_snapshots`, or 0 when it is 0 or 1 (a
    /// single snapshot is no averaging: the learner acts itself) or when `keep_best` serves the best
    /// evaluated machine instead.
    pub fn pooled_snapshots(&self) -> usize {
        if self.keep_best || self.average_snapshots <= 1 {
            0
        } else {
            self.average_snapshots as usize
        }
    }
}

fn default_seed() -> u64 {
    1
}
fn default_gamma() -> f64 {
    0.99
}
fn default_replay() -> ReplayConfig {
    ReplayConfig::Uniform { capacity: 50_000 }
}
fn default_exploration() -> Schedule {
    Schedule::Linear {
        start: 1.0,
        end: 0.05,
        duration: 10_000,
        per: super::schedule::Per::Step,
    }
}
fn default_eval_seed() -> u64 {
    1_000_000
}

/// Largest clauses × actions an agent may have (the server's limit too).
pub const MAX_CLAUSES_TIMES_ACTIONS: usize = 200_000;

/// The description of the environment named `env`: the embedded one, or the one `remote` declares
/// (validated; errors name the configuration field).
pub fn env_spec(env: &str, remote: Option<&RemoteDecl>) -> Result<&'static EnvSpec, ConfigError> {
    match remote {
        Some(decl) => {
            decl.validate(env).map_err(|e| {
                let field = if e.field == "env" {
                    "env".to_string()
                } else {
                    format!("remote.{}", e.field)
                };
                error(&field, e.message)
            })?;
            Ok(decl.spec(env))
        }
        None => env::spec(env).map_err(|e| error("env", e.to_string())),
    }
}

impl AgentConfig {
    /// The environment's description: the embedded environment of that name, or the declared remote
    /// one.
    pub fn spec(&self) -> Result<&'static EnvSpec, ConfigError> {
        env_spec(&self.env, self.remote.as_ref())
    }

    /// The Q range an RTM maps its votes onto: the explicit one, else eq. 4.1.
    pub fn q_range(&self) -> Result<[f64; 2], ConfigError> {
        let spec = self.spec()?;
        let parts = self.approximator.tm_parts();
        if let Some((_, _, Some(range))) = parts {
            return Ok(range);
        }
        let undeclared = !spec.reward_per_step.is_finite() || spec.max_episode_steps == u32::MAX;
        if undeclared && parts.is_none() {
            // An MLP maps its outputs onto no range.
            return Ok([0.0, 0.0]);
        }
        if undeclared {
            return Err(error(
                "approximator.q_range",
                format!(
                    "{} declares no reward_per_step and max_episode_steps to derive a Q range from: \
                     give the approximator a q_range",
                    spec.name
                ),
            ));
        }
        Ok(q_range_eq_4_1(spec, self.gamma))
    }

    /// Checks every field, naming the first one that is wrong.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let spec = self.spec()?;
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(error(
                "gamma",
                format!("must be in (0, 1], got {}", self.gamma),
            ));
        }
        self.replay.validate()?;
        if let Some(threshold) = self.selection.threshold
            && !threshold.is_finite()
        {
            return Err(error("selection.threshold", "must be a finite number"));
        }
        if self.selection.eval_every == 0 {
            return Err(error("selection.eval_every", "must be at least 1"));
        }
        if let Some(share) = self.selection.eval_share
            && !(share > 0.0 && share <= MAX_EVAL_SHARE)
        {
            return Err(error(
                "selection.eval_share",
                format!("must be in (0, {MAX_EVAL_SHARE}], got {share}"),
            ));
        }
        self.validate_averaging()?;
        if let Some(distill) = &self.selection.distill {
            distill.validate()?;
        }
        if self.selection.confirm_episodes > MAX_CONFIRM_EPISODES {
            return Err(error(
                "selection.confirm_episodes",
                format!("must be at most {MAX_CONFIRM_EPISODES}"),
            ));
        }
        self.exploration.validate()?;
        let t = &self.training;
        if !(1..=MAX_ENVS).contains(&t.envs) {
            return Err(error(
                "training.envs",
                format!("must be in 1..={MAX_ENVS}, got {}", t.envs),
            ));
        }
        if !(1..=4096).contains(&t.batch_size) {
            return Err(error(
                "training.batch_size",
                format!("must be in 1..=4096, got {}", t.batch_size),
            ));
        }
        if !(1..=1024).contains(&t.updates_per_train) {
            return Err(error(
                "training.updates_per_train",
                format!("must be in 1..=1024, got {}", t.updates_per_train),
            ));
        }
        if t.train_every == 0 {
            return Err(error("training.train_every", "must be at least 1"));
        }
        if !(1..=100).contains(&t.n_step) {
            return Err(error(
                "training.n_step",
                format!("must be in 1..=100, got {}", t.n_step),
            ));
        }
        if !(t.q_learning_rate > 0.0 && t.q_learning_rate <= 1.0) {
            return Err(error(
                "training.q_learning_rate",
                format!("must be in (0, 1], got {}", t.q_learning_rate),
            ));
        }
        if !(0.0..1.0).contains(&t.action_gap) {
            return Err(error(
                "training.action_gap",
                format!("must be in [0, 1), got {}", t.action_gap),
            ));
        }
        if t.terminal_reservoir > MAX_CAPACITY {
            return Err(error(
                "training.terminal_reservoir",
                format!(
                    "must be at most {MAX_CAPACITY}, got {}",
                    t.terminal_reservoir
                ),
            ));
        }
        if !(0.0..1.0).contains(&t.terminal_share) {
            return Err(error(
                "training.terminal_share",
                format!("must be in [0, 1), got {}", t.terminal_share),
            ));
        }
        if (t.terminal_reservoir > 0) != (t.terminal_share > 0.0) {
            return Err(error(
                "training.terminal_share",
                "a terminal reservoir needs a share of each batch, and a share needs a reservoir: set both or neither",
            ));
        }
        if t.target_sync_every > 0 && t.target_sync_steps > 0 {
            return Err(error(
                "training.target_sync_steps",
                "give target_sync_every (batches) or target_sync_steps (environment steps), not both",
            ));
        }
        if t.double_q && !t.has_target() {
            return Err(error(
                "training.double_q",
                "needs a target approximator (target_sync_every or target_sync_steps > 0)",
            ));
        }
        match &self.approximator {
            ApproximatorConfig::Mlp {
                hidden,
                learning_rate,
                max_grad_norm,
                ..
            } => {
                if hidden.is_empty()
                    || hidden.len() > 8
                    || hidden.iter().any(|&h| !(1..=4096).contains(&h))
                {
                    return Err(error(
                        "approximator.hidden",
                        "1 to 8 layers of 1..=4096 units",
                    ));
                }
                if !(*learning_rate > 0.0 && *learning_rate < 1.0) {
                    return Err(error("approximator.learning_rate", "must be in (0, 1)"));
                }
                if !(*max_grad_norm > 0.0 && max_grad_norm.is_finite()) {
                    return Err(error("approximator.max_grad_norm", "must be positive"));
                }
            }
            approximator => {
                let (encoder, tm, q_range) = approximator.tm_parts().expect("a Tsetlin machine");
                encoder
                    .validate(spec)
                    .map_err(|e| error("approximator.encoder", e.to_string()))?;
                if let Some([lo, hi]) = q_range
                    && !(lo.is_finite() && hi.is_finite() && lo < hi)
                {
                    return Err(error("approximator.q_range", "need finite low < high"));
                }
                let check = |params: &TmParams, prefix: &str| {
                    params
                        .machine(self.q_range()?, true, self.seed)
                        .validate()
                        .map_err(|e| match e {
                            crate::tm::TmError::InvalidConfig { field, message } => {
                                error(&format!("{prefix}.{field}"), message)
                            }
                            other => error(prefix, other.to_string()),
                        })
                };
                check(tm, "approximator.tm")?;
                if let Some((value, range)) = approximator.dueling_parts() {
                    check(value, "approximator.value")?;
                    if !(range.is_finite() && range > 0.0) {
                        return Err(error(
                            "approximator.advantage_range",
                            format!("must be a positive number, got {range}"),
                        ));
                    }
                }
                let total: usize = approximator
                    .machine_params(spec.n_actions())
                    .iter()
                    .map(|m| m.clauses)
                    .sum();
                if total > MAX_CLAUSES_TIMES_ACTIONS {
                    return Err(error(
                        "approximator.tm.clauses",
                        format!(
                            "clauses × machines is {total}, at most {MAX_CLAUSES_TIMES_ACTIONS}"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

impl AgentConfig {
    /// Checks `selection.average_snapshots` and `selection.snapshot_every`: the pool must be of
    /// Tsetlin machines and no larger than one agent's machines may be.
    fn validate_averaging(&self) -> Result<(), ConfigError> {
        let selection = &self.selection;
        let k = selection.average_snapshots;
        if k > MAX_AVERAGE_SNAPSHOTS {
            return Err(error(
                "selection.average_snapshots",
                format!("must be at most {MAX_AVERAGE_SNAPSHOTS}, got {k}"),
            ));
        }
        let k = selection.pooled_snapshots();
        if k == 0 {
            return Ok(());
        }
        if selection.snapshot_every == 0 {
            return Err(error("selection.snapshot_every", "must be at least 1"));
        }
        let Some(most) = self
            .approximator
            .max_pooled_snapshots(self.spec()?.n_actions())
        else {
            return Err(error(
                "selection.average_snapshots",
                "pools Tsetlin machines; the MLP has none",
            ));
        };
        if k > most {
            return Err(error(
                "selection.average_snapshots",
                format!(
                    "pooling {k} snapshots makes machines too large: at most {MAX_CLAUSES} clauses \
                     and T ≤ {MAX_THRESHOLD} per machine, {MAX_CLAUSES_TIMES_ACTIONS} clauses in all"
                ),
            ));
        }
        Ok(())
    }
}

/// A configuration that passed [`AgentConfig::validate`], with its environment and Q range resolved.
/// Deserializing one validates it.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(try_from = "AgentConfig", into = "AgentConfig")]
pub struct ValidConfig {
    config: AgentConfig,
    spec: &'static EnvSpec,
    q_range: [f64; 2],
}

impl PartialEq for ValidConfig {
    fn eq(&self, other: &Self) -> bool {
        self.config == other.config
    }
}

impl ValidConfig {
    /// Validates `config`, naming the first field that is wrong.
    pub fn parse(config: AgentConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        let spec = config.spec()?;
        let q_range = config.q_range()?;
        Ok(Self {
            config,
            spec,
            q_range,
        })
    }

    /// The environment's description.
    pub fn spec(&self) -> &'static EnvSpec {
        self.spec
    }

    /// A new source of this agent's environments: the embedded simulator, or a new link for a
    /// remote environment's client to attach to.
    pub fn new_env_source(&self) -> EnvSource {
        match &self.config.remote {
            Some(decl) => EnvSource::Remote(RemoteLink::new(
                self.spec,
                std::time::Duration::from_millis(decl.timeout_ms),
            )),
            None => EnvSource::Embedded(self.spec),
        }
    }

    /// The Q range an RTM maps its votes onto (the explicit one, else eq. 4.1).
    pub fn q_range(&self) -> [f64; 2] {
        self.q_range
    }

    /// The configuration itself.
    pub fn into_inner(self) -> AgentConfig {
        self.config
    }
}

impl std::ops::Deref for ValidConfig {
    type Target = AgentConfig;

    fn deref(&self) -> &AgentConfig {
        &self.config
    }
}

impl TryFrom<AgentConfig> for ValidConfig {
    type Error = ConfigError;

    fn try_from(config: AgentConfig) -> Result<Self, ConfigError> {
        Self::parse(config)
    }
}

impl From<ValidConfig> for AgentConfig {
    fn from(valid: ValidConfig) -> Self {
        valid.config
    }
}

/// Eq. 4.1: Q ∈ [r, r·(1 − γⁿ)/(1 − γ)] for a per-step reward r and n steps (n·r when γ = 1), with the
/// ends swapped when r < 0.
pub fn q_range_eq_4_1(spec: &EnvSpec, gamma: f64) -> [f64; 2] {
    let r = spec.reward_per_step;
    let n = f64::from(spec.max_episode_steps);
    let sum = if gamma == 1.0 {
        n * r
    } else {
        r * (1.0 - gamma.powf(n)) / (1.0 - gamma)
    };
    [r.min(sum), r.max(sum)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_optimistic_machine_counts_down_from_the_top_of_the_q_range() {
        let params = TmParams {
            optimistic: true,
            predicted_error: true,
            ..TmParams::default()
        };
        let machine = params.machine([-300.0, 0.0], true, 1);
        assert_eq!((machine.y_min, machine.y_max), (0.0, -300.0));
        assert!(machine.predicted_error);
        let plain = TmParams::default().machine([-300.0, 0.0], true, 1);
        assert_eq!((plain.y_min, plain.y_max), (-300.0, 0.0));
        assert!(!plain.predicted_error);
    }

    #[test]
    fn eq_4_1_gives_the_known_ranges() {
        let cart = env::spec("CartPole-v0").unwrap();
        let [lo, hi] = q_range_eq_4_1(cart, 0.99);
        assert_eq!(lo, 1.0);
        assert!((hi - 86.602).abs() < 1e-3);
        let [_, hi] = q_range_eq_4_1(env::spec("CartPole-v1").unwrap(), 0.99);
        assert!((hi - 99.343).abs() < 1e-3);
        let [lo, hi] = q_range_eq_4_1(env::spec("MountainCar-v0").unwrap(), 0.99);
        assert!((lo + 86.602).abs() < 1e-3);
        assert_eq!(hi, -1.0);
        assert_eq!(q_range_eq_4_1(cart, 1.0), [1.0, 200.0]);
    }
}
