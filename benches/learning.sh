#!/usr/bin/env bash
# Learning results over seeds no tuning saw: trains PRESET on each seed through the same hub and
# worker loop as the server, evaluates the policy each agent serves (100 greedy episodes on evaluation
# seeds apart from training and from the agent's own evaluations), optionally trains N steps more
# (a second train request) and evaluates again, and prints one row per seed and a summary.
#   benches/learning.sh PRESET --seeds 101-110 --steps N [--again N] [--patch JSON] [--workers W] [--json]
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
exec "$repo/target/release/clausal" bench learning "$@"
