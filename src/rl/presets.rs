//! Named agent configurations. Names start with the environment family; the thesis's agents contain
//! `thesis`, the MLP baselines `dqn`.
//!
//! * `*-thesis-{rtm,iwrtm}-{er,per}`: the four agents of the thesis's Table 6.1 (RTM with 2000 clauses,
//!   IW-RTM with 1000, T = 1, s = 5, unsigned binning with 32 input bits over the Table 5.1/5.2 ranges,
//!   stretched-exponential ε with α = 0.4, β = 0.3, δ = 0.3 over 300 episodes, one replay batch after
//!   each episode, no target network), implemented correctly (terminal steps do not bootstrap, targets
//!   are not truncated, automata start on exclude).
//! * `*-dqn`: an rl-zoo-like MLP DQN.
//! * `*-tm`: Clausal's best Tsetlin-machine agent for the environment.
//! * `auto-tm`: a Tsetlin-machine agent derived from an environment's description alone (see
//!   [`auto_tm`]), for environments no preset was made for.

use serde_json::Value;

use super::config::{
    AgentConfig, ApproximatorConfig, ConfigError, Distill, InputScaling, Selection, TmParams,
    TrainingConfig, ValidConfig, env_spec,
};
use super::replay::ReplayConfig;
use super::schedule::{Per, Schedule};
use crate::encode::{EncoderConfig, RangeSpec};
use crate::env::{self, EnvSpec, RemoteDecl};

/// The name of the preset derived from the environment's description.
pub const AUTO_TM: &str = "auto-tm";

/// A named configuration with a one-line description.
#[derive(Debug, Clone)]
pub struct Preset {
    /// The name, e.g. `cartpole-tm`.
    pub name: String,
    /// What it is.
    pub description: String,
    /// The configuration.
    pub config: AgentConfig,
}

fn thesis(env: &str, weighted: bool, prioritized: bool) -> AgentConfig {
    let bins = if env.starts_with("CartPole") { 8 } else { 16 };
    let encoder = EncoderConfig::ThesisUnsigned {
        bins,
        ranges: RangeSpec::Thesis,
    };
    let tm = TmParams {
        clauses: if weighted { 1000 } else { 2000 },
        threshold: 1,
        s: 5.0,
        ..TmParams::default()
    };
    let approximator = if weighted {
        ApproximatorConfig::IwRtm {
            encoder,
            tm,
            q_range: None,
        }
    } else {
        ApproximatorConfig::Rtm {
            encoder,
            tm,
            q_range: None,
        }
    };
    let capacity = 10_000;
    AgentConfig {
        env: env.to_string(),
        remote: None,
        seed: 1,
        gamma: 0.99,
        approximator,
        replay: if prioritized {
            ReplayConfig::Prioritized {
                capacity,
                alpha: 0.6,
                beta0: 0.4,
                beta_steps: 60_000,
                epsilon: 1e-3,
            }
        } else {
            ReplayConfig::Uniform { capacity }
        },
        exploration: Schedule::StretchedExponential {
            alpha: 0.4,
            beta: 0.3,
            delta: 0.3,
            eps_min: 0.01,
            eps_max: 1.0,
            horizon: 300,
            per: Per::Episode,
        },
        training: TrainingConfig {
            learning_starts: 25,
            batch_size: 25,
            per_episode: true,
            target_sync_every: 0,
            ..TrainingConfig::default()
        },
        eval_seed: 1_000_000,
        selection: Selection::default(),
    }
}

/// Stable-Baselines3's DQN with the rl-baselines3-zoo settings for CartPole-v1 (`hyperparams/dqn.yml`)
/// but for the replay buffer: 256×256 ReLU, Adam 2.3e-3, batch 64, a buffer of 10 000 (the zoo's is
/// 100 000; training seeds 1–20 solved 20/20 at 50 000 steps with it, every one at 500.0, against
/// 19/20), learning starts at 1000 with random actions before, γ 0.99, 128 gradient steps every 256
/// environment steps, the target copied every 10 environment steps (so once per round), ε from 1 to
/// 0.04 over the first 16 % of 50 000 steps; the best evaluated policy served (rl-zoo's best model), a
/// new best confirmed over 100 more episodes (measured better on training seeds 1–20 with the zoo's
/// buffer: 19/20 solved at 50 000 steps against 18/20 without).
fn cartpole_dqn() -> AgentConfig {
    AgentConfig {
        env: "CartPole-v1".into(),
        remote: None,
        seed: 1,
        gamma: 0.99,
        approximator: ApproximatorConfig::Mlp {
            hidden: vec![256, 256],
            learning_rate: 2.3e-3,
            max_grad_norm: 10.0,
            input_scaling: InputScaling::None,
        },
        replay: ReplayConfig::Uniform { capacity: 10_000 },
        exploration: Schedule::Linear {
            start: 1.0,
            end: 0.04,
            duration: 8_000,
            per: Per::Step,
        },
        training: TrainingConfig {
            learning_starts: 1000,
            train_every: 256,
            batch_size: 64,
            updates_per_train: 128,
            n_step: 1,
            target_sync_every: 0,
            target_sync_steps: 10,
            random_until_learning_starts: true,
            ..TrainingConfig::default()
        },
        eval_seed: 1_000_000,
        selection: Selection {
            keep_best: true,
            confirm_episodes: 100,
            ..Selection::default()
        },
    }
}

/// The rl-zoo's MountainCar-v0 DQN settings: 256×256, Adam 4e-3, batch 128, buffer 10 000, γ 0.98,
/// 8 gradient steps every 16 environment steps, the target copied every 600 environment steps, ε from
/// 1 to 0.07 over the first 20 % of 120 000 steps; the best evaluated policy served.
fn mountaincar_dqn() -> AgentConfig {
    AgentConfig {
        env: "MountainCar-v0".into(),
        remote: None,
        gamma: 0.98,
        approximator: ApproximatorConfig::Mlp {
            hidden: vec![256, 256],
            learning_rate: 4e-3,
            max_grad_norm: 10.0,
            input_scaling: InputScaling::None,
        },
        replay: ReplayConfig::Uniform { capacity: 10_000 },
        exploration: Schedule::Linear {
            start: 1.0,
            end: 0.07,
            duration: 24_000,
            per: Per::Step,
        },
        training: TrainingConfig {
            learning_starts: 1000,
            train_every: 16,
            batch_size: 128,
            updates_per_train: 8,
            target_sync_steps: 600,
            ..cartpole_dqn().training
        },
        selection: Selection {
            keep_best: true,
            ..Selection::default()
        },
        ..cartpole_dqn()
    }
}

/// rl-baselines3-zoo's DQN for Acrobot-v1 (`hyperparams/dqn.yml`): 256×256, Adam 6.3e-4, batch 128,
/// a buffer of 50 000, learning from the first step (`learning_starts: 0`), γ 0.99, a gradient step
/// per environment step four at a time (`train_freq: 4` with `gradient_steps: -1`, which SB3 reads as
/// one gradient step per environment step collected), the target copied every 250 environment
/// steps, ε from 1 to 0.1 over the first 12 % of 100 000 steps; the best evaluated policy served.
fn acrobot_dqn() -> AgentConfig {
    AgentConfig {
        env: "Acrobot-v1".into(),
        approximator: ApproximatorConfig::Mlp {
            hidden: vec![256, 256],
            learning_rate: 6.3e-4,
            max_grad_norm: 10.0,
            input_scaling: InputScaling::None,
        },
        replay: ReplayConfig::Uniform { capacity: 50_000 },
        exploration: Schedule::Linear {
            start: 1.0,
            end: 0.1,
            duration: 12_000,
            per: Per::Step,
        },
        training: TrainingConfig {
            learning_starts: 0,
            train_every: 4,
            batch_size: 128,
            updates_per_train: 4,
            target_sync_steps: 250,
            ..cartpole_dqn().training
        },
        selection: Selection {
            keep_best: true,
            ..Selection::default()
        },
        ..cartpole_dqn()
    }
}

/// `cartpole-tm`: a dueling pair — a value machine on [0, 130] (T = 5000) and a bank of advantages in
/// [−10, 10] (T = 3000), 500 clauses each, 32 thermometer bits per feature — with 5-step returns, a
/// target synced every 100 updates, a replay memory of the last 5000 transitions, and the best
/// evaluated policy served (rl-zoo's best model). Tuned on training seeds 1–20 only; the tuning runs
/// are in docs/learning.md ("Why the presets are as they are").
fn cartpole_tm() -> AgentConfig {
    let value = TmParams {
        clauses: 500,
        threshold: 5000,
        s: 2.0,
        ..TmParams::default()
    };
    let advantage = TmParams {
        threshold: 3000,
        ..value.clone()
    };
    AgentConfig {
        env: "CartPole-v1".into(),
        remote: None,
        seed: 1,
        gamma: 0.99,
        approximator: ApproximatorConfig::Dueling {
            encoder: EncoderConfig::Thermometer {
                bins: 32,
                ranges: RangeSpec::Default,
            },
            tm: advantage,
            q_range: Some([0.0, 130.0]),
            value,
            advantage_range: 10.0,
        },
        replay: ReplayConfig::Uniform { capacity: 5_000 },
        exploration: Schedule::Linear {
            start: 1.0,
            end: 0.05,
            duration: 10_000,
            per: Per::Step,
        },
        training: TrainingConfig {
            learning_starts: 1000,
            train_every: 1,
            batch_size: 16,
            updates_per_train: 1,
            target_sync_every: 100,
            n_step: 5,
            ..TrainingConfig::default()
        },
        eval_seed: 1_000_000,
        selection: averaged_keep_best(),
    }
}

/// Found by a random search over 50 configurations and refined one change at a time (see the README's
/// learning results): a discount of 0.995 with Q in [−300, 0], linear feedback, 20-step returns and
/// little exploration; machines whose votes count down from Q = 0 (optimistic: an untried action looks
/// best) and learn from the error of the value they predict (docs/learning.md, "Why the presets are
/// as they are", has the tuning runs behind those two).
fn mountaincar_tm() -> AgentConfig {
    AgentConfig {
        env: "MountainCar-v0".into(),
        remote: None,
        seed: 1,
        gamma: 0.995,
        approximator: ApproximatorConfig::IwRtm {
            encoder: EncoderConfig::Thermometer {
                bins: 24,
                ranges: RangeSpec::Default,
            },
            tm: TmParams {
                clauses: 2000,
                threshold: 10_000,
                s: 3.0,
                feedback: crate::tm::FeedbackRule::Linear,
                optimistic: true,
                predicted_error: true,
                ..TmParams::default()
            },
            q_range: Some([-300.0, 0.0]),
        },
        replay: ReplayConfig::Uniform { capacity: 50_000 },
        exploration: Schedule::Linear {
            start: 0.1,
            end: 0.0,
            duration: 50_000,
            per: Per::Step,
        },
        training: TrainingConfig {
            learning_starts: 1000,
            train_every: 1,
            batch_size: 16,
            updates_per_train: 1,
            n_step: 20,
            target_sync_every: 1000,
            ..TrainingConfig::default()
        },
        eval_seed: 1_000_000,
        selection: averaged_keep_best(),
    }
}

/// The best evaluated policy served, confirmed over 100 episodes, and, once `keep_best` is turned
/// off, the learner acting with the pool of its last 10 snapshots, one every 10 episodes (chosen on
/// `cartpole-tm`'s tuning seeds 1–20 and `mountaincar-tm`'s 1–10, see docs/learning.md: with
/// `keep_best` off, `cartpole-tm` solved 10/10 after 50 000 and 100 000 steps on seeds 1–10, and on
/// every seed at least 93 % of the evaluations after the first at 475 stayed there, against 4/10,
/// 3/10 and at least 23 % without it). A kept-best agent takes no snapshots, so its served policy
/// is the one it would be without them.
fn averaged_keep_best() -> Selection {
    Selection {
        keep_best: true,
        confirm_episodes: 100,
        average_snapshots: AVERAGED_SNAPSHOTS,
        snapshot_every: 10,
        ..Selection::default()
    }
}

/// The snapshots [`averaged_keep_best`] pools.
const AVERAGED_SNAPSHOTS: u32 = 10;

/// `acrobot-tm`: [`auto_tm`]'s derivation for Acrobot-v1 (1500 clauses per action, T = 7500, s = 3,
/// linear feedback, optimistic, learning from predicted error, Q in [−99.3, 0], 20-step returns,
/// advantage learning with κ = 0.9, a target copy every 250 batches), with three changes found on
/// training seeds 1–8 only (docs/learning.md has the runs, under "Why the presets are as they are"
/// and the acrobot-tm sections):
///
/// * its 48 thermometer bits per velocity span [`ACROBOT_TM_VELOCITY_RANGES`], the swings a
///   swinging-up policy makes, instead of the declared ±4π and ±9π, so the bits sit where the
///   decisions are (the angles keep their declared [−1, 1]);
/// * exploration ends at ε = 0.05 instead of 0.01;
/// * it serves a compact policy of at most 4 rules per action (`selection.distill`) when that plays
///   at least as well as its machine.
///
/// Everything else is [`auto_tm`]'s, so a change to the derivation changes this preset too: re-measure it.
fn acrobot_tm() -> AgentConfig {
    let spec = env::spec("Acrobot-v1").expect("embedded");
    let mut config = auto_tm("Acrobot-v1", None, spec, AUTO_GAMMA);
    let ApproximatorConfig::IwRtm {
        encoder: EncoderConfig::Thermometer { ranges, .. },
        ..
    } = &mut config.approximator
    else {
        unreachable!("auto-tm gives Acrobot-v1, whose features are all bounded, a thermometer RTM");
    };
    let mut explicit = RangeSpec::Default
        .resolve(spec)
        .expect("Acrobot-v1 declares every bound");
    // θ̇1 and θ̇2 are the last two of its six features.
    explicit[4..].copy_from_slice(&ACROBOT_TM_VELOCITY_RANGES);
    *ranges = RangeSpec::Explicit(explicit);
    let Schedule::Linear { end, .. } = &mut config.exploration else {
        unreachable!("auto-tm explores on a linear schedule");
    };
    *end = 0.05;
    config.selection.distill = Some(Distill {
        max_rules_per_action: 4,
        ..Distill::default()
    });
    config
}

/// The ranges of `acrobot-tm`'s thermometer bits for θ̇1 and θ̇2: the 5 % and 95 % quantiles of
/// each velocity, rounded out, over 200 Gymnasium episodes of the one-rule policy torque = −sign(θ̇1)
/// (reset seeds 0–199; the script is in docs/learning.md). Faster swings read as the range's ends.
const ACROBOT_TM_VELOCITY_RANGES: [[f64; 2]; 2] = [[-4.0, 4.0], [-6.0, 6.0]];

/// The discount `auto-tm` uses.
const AUTO_GAMMA: f64 = 0.99;

/// The range of Q-values an environment's description allows: with a constant reward r per step,
/// from 0 to r·(1 − γᴴ)/(1 − γ) for an episode limit H (1/(1 − γ) steps without one); for rewards
/// the environment does not declare, the same span on both sides of 0, as for |r| = 1.
pub fn derived_q_range(spec: &EnvSpec, gamma: f64) -> [f64; 2] {
    let horizon = f64::from(spec.max_episode_steps);
    let discounted_steps = (1.0 - gamma.powf(horizon)) / (1.0 - gamma);
    let r = spec.reward_per_step;
    if r.is_finite() {
        let sum = r * discounted_steps;
        [sum.min(0.0), sum.max(0.0)]
    } else {
        [-discounted_steps, discounted_steps]
    }
}

/// `auto-tm`: a configuration read off an environment's description and nothing else — no
/// environment is named in it, so an environment nobody tuned for (a remote one) gets the same
/// derivation as the embedded ones.
///
/// * Encoder: 48 thermometer bits per feature over the declared bounds when every feature has
///   both; otherwise 24 bits per feature at the quantiles of 5000 warm-up observations. Bits spread
///   evenly over declared bounds also cover what is never visited (Acrobot-v1's velocity bounds are
///   far wider than its swings), so they get twice as many; quantile bits sit where the observations
///   are.
/// * Machines: an integer-weighted RTM per action of 250 clauses per observation feature (1000 to
///   2000), T = 5 × clauses, s = 3, linear feedback, counting down from the top of the Q range
///   (optimistic) and learning from the error of the value they predict, as `mountaincar-tm` does.
/// * Q range: [`derived_q_range`] for the discount (0.99 unless the request gives its own).
/// * Learning: 20-step returns, advantage learning with an action gap of 0.9 (targets lowered by
///   0.9 × what an action loses against the greedy one, so the small differences between actions'
///   Q-values that decide the action are widened tenfold), replay of the last 20 000 transitions,
///   batches of 16 every step, a target synced every 250 batches; ε from 0.1 to 0.01 over 20 000
///   steps (the optimistic machines explore the rest); each step's round trained before the step
///   (`overlap_env_step`), so a remote client steps while the server learns.
/// * Selection: the best evaluated policy served (a new best confirmed over 100 more episodes); once
///   `keep_best` is off, the learner acts with the pool of its last 10 snapshots, one every 10
///   episodes, as `cartpole-tm` and `mountaincar-tm` do (fewer when ten would outgrow an agent's
///   clause limits, [`ApproximatorConfig::max_pooled_snapshots`]: an environment with many actions;
///   1 is no averaging).
///
/// The tuning runs behind each choice (seeds 1–20 only) are in docs/learning.md, "Why the presets
/// are as they are".
///
/// `gamma` is the discount the Q range is derived for (the configuration's own).
pub fn auto_tm(env: &str, remote: Option<RemoteDecl>, spec: &EnvSpec, gamma: f64) -> AgentConfig {
    let bounded = spec
        .observations
        .iter()
        .all(|f| f.low.is_some() && f.high.is_some());
    let encoder = if bounded {
        EncoderConfig::Thermometer {
            bins: 48,
            ranges: RangeSpec::Default,
        }
    } else {
        EncoderConfig::QuantileThermometer {
            bins: 24,
            warmup_steps: 5000,
        }
    };
    let clauses = (250 * spec.obs_dim()).clamp(1000, 2000);
    let mut config = AgentConfig {
        env: env.to_string(),
        remote,
        seed: 1,
        gamma,
        approximator: ApproximatorConfig::IwRtm {
            encoder,
            tm: TmParams {
                clauses,
                threshold: 5 * clauses as u32,
                s: 3.0,
                feedback: crate::tm::FeedbackRule::Linear,
                optimistic: true,
                predicted_error: true,
                ..TmParams::default()
            },
            q_range: Some(derived_q_range(spec, gamma)),
        },
        replay: ReplayConfig::Uniform { capacity: 20_000 },
        exploration: Schedule::Linear {
            start: 0.1,
            end: 0.01,
            duration: 20_000,
            per: Per::Step,
        },
        training: TrainingConfig {
            learning_starts: 1000,
            train_every: 1,
            batch_size: 16,
            updates_per_train: 1,
            n_step: 20,
            target_sync_every: 250,
            action_gap: 0.9,
            overlap_env_step: true,
            ..TrainingConfig::default()
        },
        eval_seed: 1_000_000,
        selection: averaged_keep_best(),
    };
    let fit = config
        .approximator
        .max_pooled_snapshots(spec.n_actions())
        .unwrap_or(0);
    config.selection.average_snapshots =
        AVERAGED_SNAPSHOTS.min(u32::try_from(fit).unwrap_or(u32::MAX));
    config
}

/// `auto-tm` for the environment a creation request's configuration names: its `env` and, for a
/// remote environment, its `remote` declaration (`CartPole-v1` when it names none).
fn auto_tm_for(target: Option<&Value>) -> Result<AgentConfig, ResolveError> {
    let name = match target.and_then(|t| t.get("env")) {
        None => "CartPole-v1".to_string(),
        Some(Value::String(name)) => name.clone(),
        Some(other) => {
            return Err(ResolveError::Shape(format!(
                "env must be a string, got {other}"
            )));
        }
    };
    let remote = match target.and_then(|t| t.get("remote")) {
        None | Some(Value::Null) => None,
        Some(decl) => Some(
            serde_json::from_value::<RemoteDecl>(decl.clone())
                .map_err(|e| ResolveError::Shape(format!("remote: {e}")))?,
        ),
    };
    let spec = env_spec(&name, remote.as_ref())?;
    // A discount the request sets is the one the Q range is for; one out of (0, 1) is left to
    // validation to refuse.
    let gamma = target
        .and_then(|t| t.get("gamma"))
        .and_then(Value::as_f64)
        .filter(|g| *g > 0.0 && *g < 1.0)
        .unwrap_or(AUTO_GAMMA);
    Ok(auto_tm(&name, remote, spec, gamma))
}

/// The configuration of the preset `name`; `auto-tm` is derived for the environment `target` (a
/// configuration patch) names.
pub fn preset_config(name: &str, target: Option<&Value>) -> Result<AgentConfig, ResolveError> {
    if name == AUTO_TM {
        return auto_tm_for(target);
    }
    get(name)
        .map(|p| p.config)
        .ok_or_else(|| ResolveError::UnknownPreset(name.to_string()))
}

/// Every preset.
pub fn all() -> Vec<Preset> {
    let mut presets = Vec::new();
    for (family, env) in [
        ("cartpole", "CartPole-v0"),
        ("mountaincar", "MountainCar-v0"),
    ] {
        for (weighted, w_name) in [(false, "rtm"), (true, "iwrtm")] {
            for (prioritized, r_name) in [(false, "er"), (true, "per")] {
                let name = format!("{family}-thesis-{w_name}-{r_name}");
                let description = format!(
                    "Thesis Table 6.1 agent on {env}: {} with {}, T = 1, s = 5, 32 unsigned-binned bits, SED ε, one batch per episode",
                    if weighted {
                        "IW-RTM, 1000 clauses"
                    } else {
                        "RTM, 2000 clauses"
                    },
                    if prioritized {
                        "prioritized replay"
                    } else {
                        "uniform replay"
                    },
                );
                presets.push(Preset {
                    name,
                    description,
                    config: thesis(env, weighted, prioritized),
                });
            }
        }
    }
    presets.push(Preset {
        name: "cartpole-dqn".into(),
        description: "MLP DQN baseline on CartPole-v1 with the rl-baselines3-zoo settings but a 10 000-transition replay buffer (256x256 ReLU, Adam 2.3e-3, Huber, 128 gradient steps every 256 env steps, target every 10 env steps), serves its best evaluated policy (a new best confirmed over 100 more episodes)".into(),
        config: cartpole_dqn(),
    });
    presets.push(Preset {
        name: "mountaincar-dqn".into(),
        description: "MLP DQN baseline on MountainCar-v0 with the rl-baselines3-zoo settings (256x256 ReLU, Adam 4e-3, Huber, 8 gradient steps every 16 env steps, target every 600 env steps)".into(),
        config: mountaincar_dqn(),
    });
    presets.push(Preset {
        name: "acrobot-dqn".into(),
        description: "MLP DQN baseline on Acrobot-v1 with the rl-baselines3-zoo settings (256x256 ReLU, Adam 6.3e-4, Huber, batch 128, buffer 50 000, 4 gradient steps every 4 env steps, target every 250 env steps, epsilon 1 to 0.1 over 12 000 steps)".into(),
        config: acrobot_dqn(),
    });
    presets.push(Preset {
        name: "cartpole-tm".into(),
        description: "Clausal's Tsetlin-machine agent for CartPole-v1: a dueling pair (value machine and advantage bank, 500 clauses each), 32 thermometer bits per feature, 5-step returns, serves its best evaluated policy (a new best confirmed over 100 more episodes); with keep_best off, acts with the pool of its last 10 snapshots, one every 10 episodes".into(),
        config: cartpole_tm(),
    });
    presets.push(Preset {
        name: "mountaincar-tm".into(),
        description: "Clausal's Tsetlin-machine agent for MountainCar-v0: an IW-RTM of 2000 clauses per action, 24 thermometer bits per feature, 20-step returns, Q in [-300, 0] counted down from 0 (optimistic), serves its best evaluated policy (a new best confirmed over 100 more episodes); with keep_best off, acts with the pool of its last 10 snapshots, one every 10 episodes".into(),
        config: mountaincar_tm(),
    });
    presets.push(Preset {
        name: "acrobot-tm".into(),
        description: "Clausal's Tsetlin-machine agent for Acrobot-v1: auto-tm's derivation for it with exploration ending at ε 0.05: an IW-RTM of 1500 clauses per action, 48 thermometer bits per feature (the velocities' over the swings a swing-up makes, |θ̇1| ≤ 4 and |θ̇2| ≤ 6), 20-step returns, advantage learning (action gap 0.9), a target every 250 batches, Q in [-99.3, 0] counted down from 0 (optimistic), serves its best evaluated policy (a new best confirmed over 100 more episodes), or the compact policy of at most 4 rules per action distilled from it after training when that plays at least as well; with keep_best off, acts with the pool of its last 10 snapshots, one every 10 episodes".into(),
        config: acrobot_tm(),
    });
    presets.push(Preset {
        name: AUTO_TM.into(),
        description: "A Tsetlin-machine agent derived from the environment's description alone (bounds or warm-up quantiles for the encoder, Q range from reward, discount and limit, clauses from the observation size), serving its best evaluated policy or, with keep_best off, the pool of its last 10 snapshots: for any environment, embedded or remote; the configuration shown is the one derived for CartPole-v1".into(),
        config: auto_tm(
            "CartPole-v1",
            None,
            env::spec("CartPole-v1").expect("embedded"),
            AUTO_GAMMA,
        ),
    });
    presets
}

/// Looks a preset up by name.
pub fn get(name: &str) -> Option<Preset> {
    all().into_iter().find(|p| p.name == name)
}

/// Why a preset and a configuration patch do not make a valid configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ResolveError {
    /// No preset has this name.
    #[error("unknown preset {0:?}; GET /v1/presets lists them")]
    UnknownPreset(String),
    /// Neither a preset nor a configuration was given.
    #[error("give a preset, a config, or both")]
    Nothing,
    /// The patch given with a preset is not a JSON object.
    #[error("config must be a JSON object")]
    NotAnObject,
    /// The merged document is not an agent configuration.
    #[error("config: {0}")]
    Shape(String),
    /// A field of the merged document does not fit the configuration's schema.
    #[error("config: {field}: {message}")]
    Mistyped {
        /// Its path in the configuration, e.g. `approximator.tm.clauses`.
        field: String,
        /// What does not fit.
        message: String,
    },
    /// The configuration has an invalid value.
    #[error("{0}")]
    Invalid(#[from] ConfigError),
}

/// RFC 7386 JSON merge patch: objects merge key by key, `null` removes, anything else replaces.
pub fn merge_patch(target: &mut Value, patch: &Value) {
    match (target, patch) {
        (Value::Object(t), Value::Object(p)) => {
            for (k, v) in p {
                if v.is_null() {
                    t.remove(k);
                } else {
                    merge_patch(t.entry(k.clone()).or_insert(Value::Null), v);
                }
            }
        }
        (t, p) => *t = p.clone(),
    }
}

/// The configuration a creation request describes: a preset with an optional merge patch over it, or a
/// whole configuration; validated.
pub fn resolve(preset: Option<&str>, config: Option<&Value>) -> Result<ValidConfig, ResolveError> {
    let value = match (preset, config) {
        (None, None) => return Err(ResolveError::Nothing),
        (Some(name), patch) => {
            if patch.is_some_and(|p| !p.is_object()) {
                return Err(ResolveError::NotAnObject);
            }
            let preset = preset_config(name, patch)?;
            let mut value = serde_json::to_value(preset).expect("presets serialize");
            if let Some(patch) = patch {
                merge_patch(&mut value, patch);
            }
            value
        }
        (None, Some(config)) => config.clone(),
    };
    let mut config: AgentConfig = serde_path_to_error::deserialize(value).map_err(|e| {
        let field = e.path().to_string();
        let message = e.into_inner().to_string();
        if field == "." {
            ResolveError::Shape(message)
        } else {
            ResolveError::Mistyped { field, message }
        }
    })?;
    if preset.is_some() {
        adopt_embedded_ranges(&mut config);
    }
    Ok(ValidConfig::parse(config)?)
}

/// A remote environment that declares an embedded one's id and shape (a Gymnasium `CartPole-v1`
/// through the client) encodes with that environment's default ranges where the configuration leaves
/// them at their default (its declared bounds, often unbounded): the preset then works as it was
/// made, and the configuration says so (`"ranges": {"embedded": "CartPole-v1"}`).
fn adopt_embedded_ranges(config: &mut AgentConfig) {
    let Some(decl) = &config.remote else { return };
    let same_shape = env::spec(&config.env).is_ok_and(|embedded| {
        embedded.kind != env::EnvKind::Remote
            && embedded.obs_dim() == decl.observations.len()
            && embedded.n_actions() == decl.actions.len()
    });
    if !same_shape {
        return;
    }
    if let Some(ranges) = config
        .approximator
        .encoder_mut()
        .and_then(EncoderConfig::ranges_mut)
        .filter(|r| **r == RangeSpec::Default)
    {
        *ranges = RangeSpec::Embedded(config.env.clone());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_is_valid_and_named_by_convention() {
        for p in all() {
            p.config
                .validate()
                .unwrap_or_else(|e| panic!("{}: {e}", p.name));
            let family = crate::env::spec(&p.config.env).unwrap().family;
            assert!(
                p.name.starts_with(family) || p.name == AUTO_TM,
                "{}",
                p.name
            );
            assert!(
                p.name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
            );
        }
        assert_eq!(
            all().iter().filter(|p| p.name.contains("thesis")).count(),
            8
        );
        assert!(get("cartpole-dqn").is_some());
    }

    fn auto(patch: Value) -> ValidConfig {
        resolve(Some(AUTO_TM), Some(&patch)).unwrap()
    }

    #[test]
    fn auto_tm_reads_encoder_q_range_and_clauses_off_the_spec() {
        let cartpole = auto(serde_json::json!({"env": "CartPole-v1"}));
        let ApproximatorConfig::IwRtm {
            encoder,
            tm,
            q_range,
        } = &cartpole.approximator
        else {
            panic!("auto-tm is an IW-RTM");
        };
        // Two of CartPole's features are unbounded: thresholds come from warm-up quantiles.
        assert!(matches!(
            encoder,
            EncoderConfig::QuantileThermometer { bins: 24, .. }
        ));
        let [lo, hi] = q_range.unwrap();
        assert_eq!(lo, 0.0);
        assert!((hi - (1.0 - 0.99_f64.powi(500)) / 0.01).abs() < 1e-9);
        assert_eq!(tm.clauses, 1000);
        let acrobot = auto(serde_json::json!({"env": "Acrobot-v1", "seed": 7}));
        assert_eq!(acrobot.seed, 7);
        let ApproximatorConfig::IwRtm {
            encoder,
            tm,
            q_range,
        } = &acrobot.approximator
        else {
            panic!("auto-tm is an IW-RTM");
        };
        assert!(matches!(
            encoder,
            EncoderConfig::Thermometer { bins: 48, .. }
        ));
        assert_eq!(q_range.unwrap()[1], 0.0);
        assert!(q_range.unwrap()[0] < -99.0);
        assert_eq!(tm.clauses, 1500);
        // acrobot-tm is auto-tm's derivation for Acrobot-v1, seed aside, with its own velocity
        // ranges, final exploration rate and compact policy of 4 rules per action.
        let mut derived = AgentConfig {
            seed: 1,
            ..acrobot.clone().into()
        };
        let preset = get("acrobot-tm").unwrap().config;
        assert!(matches!(
            &preset.approximator,
            ApproximatorConfig::IwRtm {
                encoder: EncoderConfig::Thermometer {
                    bins: 48,
                    ranges: RangeSpec::Explicit(ranges),
                },
                ..
            } if ranges[..4] == [[-1.0, 1.0]; 4] && ranges[4..] == ACROBOT_TM_VELOCITY_RANGES
        ));
        assert!((preset.exploration.epsilon(0, u64::MAX) - 0.05).abs() < 1e-12);
        let distill = preset
            .selection
            .distill
            .expect("acrobot-tm serves its rules");
        assert_eq!(distill.max_rules_per_action, 4);
        assert_eq!(distill.max_conditions, Distill::default().max_conditions);
        derived.approximator = preset.approximator.clone();
        derived.exploration = preset.exploration.clone();
        derived.selection.distill = Some(distill);
        assert_eq!(derived, preset);
        // A discount given in the request is the one the Q range is derived for.
        let patient = auto(serde_json::json!({"env": "Acrobot-v1", "gamma": 0.995}));
        let ApproximatorConfig::IwRtm { q_range, .. } = &patient.approximator else {
            panic!("auto-tm is an IW-RTM");
        };
        assert!((q_range.unwrap()[0] + (1.0 - 0.995_f64.powi(500)) / 0.005).abs() < 1e-9);
    }

    #[test]
    fn auto_tm_derives_for_a_declared_remote_environment() {
        let config = auto(serde_json::json!({
            "env": "Queue-v0",
            "remote": {"observations": [{"name": "length", "low": 0.0}, {"name": "rate"}],
                       "actions": ["wait", "serve", "drop"]}
        }));
        assert_eq!(config.spec().n_actions(), 3);
        let ApproximatorConfig::IwRtm { q_range, tm, .. } = &config.approximator else {
            panic!("auto-tm is an IW-RTM");
        };
        // No reward declared: the span of a unit reward on both sides of 0, over 1/(1 - γ) steps.
        let [lo, hi] = q_range.unwrap();
        assert!((hi - 100.0).abs() < 1e-6 && lo == -hi, "{lo} {hi}");
        assert_eq!(tm.clauses, 1000);
        assert!(config.selection.keep_best);
        assert_eq!(config.selection.average_snapshots, 10);
    }

    #[test]
    fn auto_tm_pools_only_as_many_snapshots_as_fit_an_agent() {
        // 8 features make 2000 clauses per action; 60 actions hold 120 000 of the 200 000 an agent
        // may have, so a pool of two would not fit: with keep_best off the learner acts alone.
        let remote = |actions: usize| {
            let observations: Vec<Value> = (0..8)
                .map(|i| serde_json::json!({"name": format!("x{i}")}))
                .collect();
            let actions: Vec<String> = (0..actions).map(|a| format!("a{a}")).collect();
            serde_json::json!({
                "env": "Wide-v0",
                "remote": {"observations": observations, "actions": actions},
                "selection": {"keep_best": false}
            })
        };
        let wide = auto(remote(60));
        assert_eq!(wide.selection.average_snapshots, 1);
        assert_eq!(wide.selection.pooled_snapshots(), 0);
        // 20 actions: 40 000 clauses, a pool of five fits.
        let five = auto(remote(20));
        assert_eq!(five.selection.pooled_snapshots(), 5);
    }

    #[test]
    fn auto_tm_refuses_what_names_no_environment_it_knows() {
        let unknown = resolve(Some(AUTO_TM), Some(&serde_json::json!({"env": "Pong-v5"})));
        assert!(
            matches!(&unknown, Err(ResolveError::Invalid(e)) if e.field == "env"),
            "{unknown:?}"
        );
        let bad_remote = resolve(
            Some(AUTO_TM),
            Some(
                &serde_json::json!({"env": "Mine", "remote": {"observations": [], "actions": ["a", "b"]}}),
            ),
        );
        assert!(
            matches!(&bad_remote, Err(ResolveError::Invalid(e)) if e.field.starts_with("remote.")),
            "{bad_remote:?}"
        );
        assert!(matches!(
            resolve(Some(AUTO_TM), Some(&serde_json::json!({"env": 3}))),
            Err(ResolveError::Shape(_))
        ));
    }
}
