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
# Wait for the listener (bounded), then give the run agents of every kind to find (each approximator,
# a remote environment), the embedded ones trained for a few episodes so that every per-agent metric
# has a value.
python3 - "$base" <<'PY'
import json, sys, time, urllib.request
base = sys.argv[1]
def call(path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, headers={"content-type": "application/json"})
    return json.load(urllib.request.urlopen(req, timeout=30))
for _ in range(200):
    try:
        urllib.request.urlopen(base + "/v1/health", timeout=1)
        break
    except OSError:
        time.sleep(0.05)
else:
    sys.exit("server did not start")
small = {"clauses": 40, "T": 80}
agents = [
    {"preset": "cartpole-tm"},
    {"preset": "cartpole-dqn"},
    {"preset": "cartpole-thesis-rtm-er", "config": {"approximator": {"tm": small}}},
    {"preset": "auto-tm", "config": {"env": "Acrobot-v1", "approximator": {"tm": small}}},
    {"preset": "auto-tm", "config": {"approximator": {
        "kind": "multi_output",
        "encoder": {"kind": "thermometer", "bins": 8, "ranges": "default", "warmup_steps": None},
        "tm": small}}},
]
trained = [call("/v1/agents", a)["id"] for a in agents]
call("/v1/agents", {"preset": "auto-tm", "config": {"env": "Drift-v0", "remote": {
    "observations": [{"name": "x", "low": -1.0, "high": 1.0}, {"name": "v"}],
    "actions": ["left", "right"], "max_episode_steps": 200}}})
for agent in trained:
    call(f"/v1/agents/{agent}/train", {"episodes": 3, "eval_every": 3, "eval_episodes": 2})
deadline = time.monotonic() + 300
while any(call(f"/v1/agents/{a}")["status"] != "finished" for a in trained):
    if time.monotonic() > deadline:
        sys.exit("the agents did not finish their few episodes")
    time.sleep(0.1)
PY
# A greedy evaluation may be asked for up to 1000 episodes (500 steps each on Acrobot), longer than
# schemathesis's default 10 s wait on two cores; the server answers every request within its own 60 s
# limit (408 at worst), so waiting 90 s never cuts a request the server is still allowed to serve, and
# a response is held to that 60 s limit rather than to schemathesis's default of 10 s.
"$venv/bin/schemathesis" --config-file "$repo/tests/contract/schemathesis.toml" \
  run "$repo/openapi.yaml" --url "$base" --checks all --request-timeout 90 --max-response-time 60 \
  --max-examples 25 --seed 1 --phases examples,coverage,fuzzing \
  --no-color "$@"

# Every route has been requested: the metrics as a scraper reads them. Schemathesis learns agent ids
# from the answers it gets (Location, lists) and may have retrained or deleted the agents made above,
# so one more is trained to the end first, for the finished count checked below.
python3 - "$base" <<'PY'
import json, sys, time, urllib.request
base = sys.argv[1]
def call(path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, headers={"content-type": "application/json"})
    return json.load(urllib.request.urlopen(req, timeout=30))
if not call("/v1/agents?status=finished")["items"]:
    # Room for one more agent, in case the fuzzing filled the server.
    for other in call("/v1/agents?limit=1")["items"]:
        req = urllib.request.Request(f"{base}/v1/agents/{other['id']}", method="DELETE")
        urllib.request.urlopen(req, timeout=30)
    agent = call("/v1/agents", {"preset": "cartpole-dqn"})["id"]
    call(f"/v1/agents/{agent}/train", {"episodes": 2})
else:
    agent = call("/v1/agents?status=finished")["items"][0]["id"]
deadline = time.monotonic() + 300
while call(f"/v1/agents/{agent}")["status"] != "finished":
    if time.monotonic() > deadline:
        sys.exit("the metrics agent did not finish its episodes")
    time.sleep(0.1)
PY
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
