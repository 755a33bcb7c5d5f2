//! Clausal: a server that trains and serves interpretable reinforcement-learning agents built on
//! Regression Tsetlin Machines.
//!
//! # Layout
//!
//! Each layer only uses the ones below it; nothing here knows about async, HTTP or storage.
//!
//! * [`env`]: CartPole and MountainCar, step-for-step identical to Gymnasium 1.x, with
//!   Gymnasium-compatible seeding.
//! * [`api`]: the axum HTTP API and WebSocket streams over the hub.
//! * [`encode`]: binarizers from observations to input bits, each bit with a readable meaning.
//! * [`hub`]: the agent registry: lifecycle, worker threads, event bus, policy snapshots.
//! * [`rl`]: Q-learning: configuration, presets, replay, schedules, approximators, the trainer.
//! * [`store`]: SQLite persistence of agents, history and checkpoints.
//! * [`tm`]: the Tsetlin-machine core: clause banks, feedback, plain, weighted and multi-output
//!   regression machines, explanations.

pub mod api;
pub mod encode;
pub mod env;
pub mod hub;
pub mod rl;
pub mod store;
pub mod tm;
