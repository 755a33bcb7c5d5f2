//! Clausal's one integration-test binary: each module tests one layer through its public interface.

mod api;
mod bad_input;
mod contract;
mod dashboard;
mod env;
mod fuzz;
mod keys;
mod lifecycle;
mod openapi;
mod persist;
mod policy;
mod prune;
mod remote;
mod remote_vector;
mod rl;
mod selection;
mod ship;
mod stalled_store;
mod support;
mod sweeps;
mod tm;
mod vector;
