#!/usr/bin/env bash
# The contract as client generators read it:
#   1. openapi.yaml lints clean with Spectral (tests/contract/spectral.yaml: its OpenAPI rules, all of
#      them, warnings failing too, but for four it names with the reason);
#   2. asyncapi.yaml (the WebSocket routes, its payloads referenced from openapi.yaml) validates with
#      the AsyncAPI CLI, warnings failing too;
#   3. a Python client generated with openapi-python-client type-checks with mypy --strict, and so
#      does tests/contract/roundtrip.py, which uses it;
#   4. TypeScript types generated with openapi-typescript type-check with tsc --strict, with
#      tests/contract/typescript/usage.ts using them;
#   5. against a live server, the generated Python client round-trips every preset's configuration
#      and an export file without losing a field (tests/contract/roundtrip.py).
# Installs the npm and PyPI tools (pinned) on first use into a cache folder outside the repo.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
tools="${CLAUSAL_CONTRACT_TOOLS:-${XDG_CACHE_HOME:-$HOME/.cache}/clausal-contract-tools}"
npm_packages=(@stoplight/spectral-cli@6.17.0 @asyncapi/cli@6.2.0 openapi-typescript@7.13.0 typescript@5.9.3)
pip_packages=(openapi-python-client==0.29.1 mypy==2.4.1 ruff==0.8.4 httpx==0.28.1)
stamp="$tools/.installed"
if [ "$(cat "$stamp" 2>/dev/null)" != "${npm_packages[*]} ${pip_packages[*]}" ]; then
  rm -rf "$tools"
  mkdir -p "$tools"
  npm install --silent --no-audit --no-fund --no-save --prefix "$tools" "${npm_packages[@]}" >/dev/null
  python3 -m venv "$tools/venv"
  "$tools/venv/bin/pip" install --quiet "${pip_packages[@]}"
  echo "${npm_packages[*]} ${pip_packages[*]}" >"$stamp"
fi
bin="$tools/node_modules/.bin"
work="$(mktemp -d)"
server=""
trap 'if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi; rm -rf "$work"' EXIT

echo "== Spectral: openapi.yaml"
"$bin/spectral" lint --quiet --fail-severity warn --ruleset "$repo/tests/contract/spectral.yaml" "$repo/openapi.yaml"

echo "== AsyncAPI: asyncapi.yaml"
# (The CLI's notes about its configuration folder and its usage metrics, which it cannot send from
# here, are left out of the output.)
status=0
ASYNCAPI_METRICS=false SUPPRESS_NO_CONFIG_WARNING=1 \
  "$bin/asyncapi" validate "$repo/asyncapi.yaml" --fail-severity warn >"$work/asyncapi.log" 2>&1 || status=$?
grep -v -e '^WARNING' -e 'anonymous metrics' -e '^$' "$work/asyncapi.log" || true
[ "$status" -eq 0 ]

echo "== openapi-python-client + mypy --strict"
(cd "$work" && PATH="$tools/venv/bin:$PATH" "$tools/venv/bin/openapi-python-client" generate \
  --path "$repo/openapi.yaml" --meta none --output-path clausal_api \
  --config "$repo/tests/contract/openapi-python-client.yaml" --fail-on-warning >/dev/null)
(cd "$work" && MYPYPATH="$work" "$tools/venv/bin/mypy" --strict --no-incremental clausal_api "$repo/tests/contract/roundtrip.py")

echo "== openapi-typescript + tsc --strict"
mkdir "$work/ts"
cp "$repo/tests/contract/typescript/usage.ts" "$repo/tests/contract/typescript/tsconfig.json" "$work/ts/"
"$bin/openapi-typescript" "$repo/openapi.yaml" -o "$work/ts/schema.d.ts" >/dev/null
"$bin/tsc" -p "$work/ts/tsconfig.json"

echo "== round trips through the generated Python client"
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"$repo/target/release/clausal" serve --addr "127.0.0.1:$port" --workers 1 --data-dir "$work/data" >"$work/server.log" 2>&1 &
server=$!
for _ in $(seq 600); do
  "$repo/target/release/clausal" health --addr "127.0.0.1:$port" >/dev/null 2>&1 && break
  sleep 0.05
done
PYTHONPATH="$work" "$tools/venv/bin/python" "$repo/tests/contract/roundtrip.py" "http://127.0.0.1:$port"
