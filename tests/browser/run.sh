#!/usr/bin/env bash
# Browser test of the dashboard in real headless Chromium (Debian's package) driven by playwright-core.
# Installs what it needs on first use: the chromium package (apt) and playwright-core (npm, into a
# cache folder outside the repo). Screenshots go to artifacts/ (ignored by git).
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
if [ ! -x /usr/bin/chromium ]; then
  (apt-get install -y -qq chromium >/dev/null 2>&1) || (apt-get update -qq && apt-get install -y -qq chromium >/dev/null)
fi
node_dir="${CLAUSAL_BROWSER_NODE:-${XDG_CACHE_HOME:-$HOME/.cache}/clausal-browser-node}"
if [ ! -d "$node_dir/node_modules/playwright-core" ]; then
  mkdir -p "$node_dir"
  npm install --silent --no-audit --no-fund --prefix "$node_dir" playwright-core@1.64.1 >/dev/null
fi
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
mkdir -p "$repo/artifacts"
NODE_PATH="$node_dir/node_modules" CLAUSAL_BIN="$repo/target/release/clausal" \
  CLAUSAL_ARTIFACTS="$repo/artifacts" node --test "$repo/tests/browser/dashboard.test.mjs"
