#!/usr/bin/env bash
# Lints the dashboard's own JavaScript (static/js, not the vendored uPlot) with ESLint's recommended
# rules (tests/lint/eslint.config.mjs). Installs ESLint on first use from npm into a cache folder
# outside the repo, as tests/browser/run.sh does for playwright-core.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
node_dir="${CLAUSAL_ESLINT_NODE:-${XDG_CACHE_HOME:-$HOME/.cache}/clausal-eslint}"
packages=(eslint@9.39.5 @eslint/js@9.39.5 globals@16.5.0)
stamp="$node_dir/.installed"
if [ ! -x "$node_dir/node_modules/.bin/eslint" ] || [ "$(cat "$stamp" 2>/dev/null)" != "${packages[*]}" ]; then
  mkdir -p "$node_dir"
  npm install --silent --no-audit --no-fund --no-save --prefix "$node_dir" "${packages[@]}" >/dev/null
  echo "${packages[*]}" >"$stamp"
fi
# The config loads @eslint/js and globals with require(), which looks in NODE_PATH.
cd "$repo"
NODE_PATH="$node_dir/node_modules" "$node_dir/node_modules/.bin/eslint" --max-warnings 0 \
  --config "$repo/tests/lint/eslint.config.mjs" static/js
