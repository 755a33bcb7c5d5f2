#!/usr/bin/env bash
# Contract test: runs schemathesis against a live `clausal serve` with openapi.yaml and every check
# (`--checks all`: no server error, every status, content type, header and body as the contract says,
# schema-valid requests accepted and schema-violating ones rejected) on every route. Where a request
# the schema allows can still be refused, tests/contract/schemathesis.toml says which and why.
# Installs schemathesis into a virtualenv outside the repo on first use.
#   tests/contract/schemathesis.sh [extra schemathesis args]
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
venv="${CLAUSAL_CONTRACT_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/clausal-contract-venv}"
if [ ! -x "$venv/bin/schemathesis" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet 'schemathesis==4.32.5'
fi
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
base="http://127.0.0.1:$port"
log="$(mktemp)"
data="$(mktemp -d)"
"$repo/target/release/clausal" serve --addr "127.0.0.1:$port" --workers 1 --data-dir "$data" >"$log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$log" "$data"' EXIT
# Wait for the listener (bounded), then give the run agents to find: one Tsetlin machine, one MLP.
python3 - "$base" <<'PY'
import json, sys, time, urllib.request
base = sys.argv[1]
for _ in range(200):
    try:
        urllib.request.urlopen(base + "/v1/health", timeout=1)
        break
    except OSError:
        time.sleep(0.05)
else:
    sys.exit("server did not start")
for preset in ("cartpole-tm", "cartpole-dqn"):
    req = urllib.request.Request(base + "/v1/agents", data=json.dumps({"preset": preset}).encode(),
                                 headers={"content-type": "application/json"})
    urllib.request.urlopen(req, timeout=30)
PY
# A greedy evaluation may be asked for up to 1000 episodes (500 steps each on Acrobot), longer than
# schemathesis's default 10 s wait on two cores; the server answers every request within its own 60 s
# limit (408 at worst), so waiting 90 s never cuts a request the server is still allowed to serve, and
# a response is held to that 60 s limit rather than to schemathesis's default of 10 s.
"$venv/bin/schemathesis" --config-file "$repo/tests/contract/schemathesis.toml" \
  run "$repo/openapi.yaml" --url "$base" --checks all --request-timeout 90 --max-response-time 60 \
  --max-examples 25 --seed 1 --phases examples,coverage,fuzzing \
  --no-color "$@"
