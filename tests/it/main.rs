//! Clausal's one integration-test binary: each module tests one layer through its public interface.

mod env;
mod rl;
mod support;
mod tm;
