//! Q-learning with Tsetlin-machine (and MLP) approximators: the thesis's Algorithm 2 done right.
//!
//! * [`config`]: the agent configuration (JSON), its validation and eq. 4.1's Q range;
//!   [`config_error`]: the error its parts report.
//! * [`presets`]: named configurations (the thesis's agents, the DQN baseline, Clausal's best).
//! * [`schedule`]: ε schedules (eq. 3.5, eq. 3.6, linear).
//! * [`replay`]: uniform and prioritized replay, n-step returns.
//! * [`approximator`]: per-action RTMs, the shared multi-output machine, the MLP.
//! * [`interpret`]: clauses as readable rules, explained decisions, feature importance.
//! * [`mlp`]: the MLP Q-network with Adam and Huber loss.
//! * [`compact`]: compact policies, a few interval rules per action distilled from a trained agent.
//! * [`margin`]: a decision's margin over the runner-up, split into the fired clauses' parts.
//! * [`prune`]: a trained Tsetlin-machine agent cut to a clause budget, re-weighted to act alike.
//! * [`program`]: a served policy (compact rules or a machine) as float32 tests and the arithmetic
//!   over them, written out as dependency-free C, `no_std` Rust or Python deciding exactly as the
//!   server does.
//! * [`verify`]: a property of a policy checked exactly over a box of observations, cell by cell.
//! * [`policy_map`]: the action a policy picks over a grid of two features, with a greedy episode's
//!   trajectory; [`policy_svg`] draws one as an SVG image.
//! * [`snapshots`]: policy averaging, the pooled votes of the last few snapshots of the machines.
//! * [`trainer`]: the training loop.
//! * [`drift`]: the share of a Tsetlin-machine approximator's automata and weights that changed.
//! * [`checkpoint`]: a trainer's checkpoint and its stored form.
//! * [`eval`]: the episode runners behind every episode that is not training's: evaluations and
//!   confirmations side by side, rollouts and policy builds one at a time, the warm-up.
//! * [`rollout`]: one greedy episode frame by frame, for replay.

pub mod approximator;
pub mod checkpoint;
pub mod compact;
pub mod config;
pub mod config_error;
pub mod drift;
pub mod eval;
pub mod interpret;
pub mod lane;
pub mod margin;
pub mod mlp;
pub mod policy_map;
pub mod policy_svg;
pub mod presets;
pub mod program;
pub mod prune;
pub mod replay;
pub mod rollout;
pub mod schedule;
pub mod snapshots;
pub mod trainer;
pub mod verify;

pub use approximator::Approximator;
pub use config::{AgentConfig, ConfigError, ValidConfig};
pub use eval::{Evaluation, EvaluationReport};
pub use trainer::{BestPolicy, Checkpoint, CheckpointError, EpisodeReport, LearningStats, Trainer};
