//! Clausal: a server that trains and serves interpretable reinforcement-learning agents built on
//! Regression Tsetlin Machines.
//!
//! # Layout
//!
//! Each layer only uses the ones below it; nothing below `hub` knows about HTTP or storage, and the
//! one piece of async below it is the channel [`env::remote`] hands the API's WebSocket handler.
//!
//! * [`server`]: the server wired together (store, hub, API): `serve(listener, config, shutdown)`.
//! * [`api`]: the axum HTTP API, the WebSocket streams and the remote environment's WebSocket over
//!   the hub (thin: parse, call, render).
//! * [`store`]: SQLite persistence of agents, history and checkpoints, implementing the hub's
//!   [`hub::Repository`] port.
//! * [`hub`]: the agent registry: lifecycle, the one worker loop, event bus, policy snapshots, the
//!   export format, and the repository port persistence plugs into.
//! * [`rl`]: Q-learning: configuration, presets, replay, schedules, approximators, the trainer, the
//!   episode runners, readable explanations, compact policies, exports and verification.
//! * [`env`]: CartPole, MountainCar and Acrobot, step-for-step identical to Gymnasium 1.x, with
//!   Gymnasium-compatible seeding, and the remote environment a client steps over an agent's link.
//! * [`encode`]: binarizers from observations to input bits, each bit with a readable meaning.
//! * [`timestamp`]: RFC 3339 points in time, as every API and stream field writes them.
//! * [`count`]: the counts a request may ask for (1 to 1000), checked in one place.
//! * [`tm`]: the Tsetlin-machine core: clause banks, feedback, plain, weighted and multi-output
//!   regression machines, explanations.

pub mod api;
pub mod count;
pub mod encode;
pub mod env;
pub mod hub;
pub mod rl;
pub mod server;
pub mod store;
pub mod timestamp;
pub mod tm;

pub use server::{ServerConfig, serve};
