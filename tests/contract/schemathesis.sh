#!/usr/bin/env bash
# Contract test: runs schemathesis against a live `clausal serve` with openapi.yaml and every check
# (`--checks all`: no server error, every status, content type, header and body as the contract says,
# schema-valid requests accepted and schema-violating ones rejected) on every route. Where a request
# the schema allows can still be refused, tests/contract/schemathesis.toml says which and why.
# Then, with agents of every kind present and every route requested, `promtool check metrics`
# (Debian's prometheus package) checks and lints GET /metrics, and the OpenMetrics variant a
# Prometheus scraper negotiates is checked to end as that format requires.
# Installs schemathesis into a virtualenv outside the repo, and promtool, on first use.
#   tests/contract/schemathesis.sh [extra schemathesis args]
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
venv="${CLAUSAL_CONTRACT_VENV:-${XDG_CACHE_HOME:-$HOME/.cache}/clausal-contract-venv}"
if [ ! -x "$venv/bin/schemathesis" ]; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet 'schemathesis==4.32.5'
fi
if ! command -v promtool >/dev/null; then
  (DEBIAN_FRONTEND=noninteractive apt-get install -y -qq prometheus >/dev/null 2>&1) ||
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq prometheus >/dev/null)
fi
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
base="http://127.0.0.1:$port"
log="$(mktemp)"
data="$(mktemp -d)"
"$repo/target/release/clausal" serve --addr "127.0.0.1:$port" --workers 1 --data-dir "$data" >"$log" 2>&1 &
server=$!
trap 'kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -rf "$log" "$data"' EXIT
# Agents of every kind for schemathesis to find (tests/contract/agents.py says which).
python3 "$repo/tests/contract/agents.py" "$base" before
# A greedy evaluation may be asked for up to 1000 episodes (500 steps each on Acrobot), longer than
# schemathesis's default 10 s wait on two cores; the server answers every request within its own 60 s
# limit (408 at worst), so waiting 90 s never cuts a request the server is still allowed to serve, and
# a response is held to that 60 s limit rather than to schemathesis's default of 10 s.
"$venv/bin/schemathesis" --config-file "$repo/tests/contract/schemathesis.toml" \
  run "$repo/openapi.yaml" --url "$base" --checks all --request-timeout 90 --max-response-time 60 \
  --max-examples 25 --seed 1 --phases examples,coverage,fuzzing \
  --no-color "$@"

# Every route has been requested: the metrics as a scraper reads them, with a finished agent among
# them (schemathesis may have retrained or deleted the ones made before).
python3 "$repo/tests/contract/agents.py" "$base" after
curl -fsS "$base/metrics" | promtool check metrics
curl -fsS -H 'Accept: application/openmetrics-text;version=1.0.0,text/plain;version=0.0.4;q=0.5' \
  -D "$data/headers" "$base/metrics" >"$data/openmetrics"
fail() { echo "metrics: $*" >&2; exit 1; }
grep -qi '^content-type: application/openmetrics-text' "$data/headers" ||
  fail "a scraper asking for OpenMetrics got $(grep -i '^content-type' "$data/headers")"
[ "$(tail -n 1 "$data/openmetrics")" = "# EOF" ] || fail "the OpenMetrics page does not end with # EOF"
grep -q '^clausal_agents{status="finished"} [1-9]' "$data/openmetrics" ||
  fail "no finished agent counted: $(grep '^clausal_agents{' "$data/openmetrics" | tr '\n' ' ')"
echo "metrics: promtool check metrics passed; OpenMetrics served to a scraper that asks for it"
