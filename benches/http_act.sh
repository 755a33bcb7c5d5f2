#!/usr/bin/env bash
# HTTP benchmark of POST /v1/agents/{id}/act on a trained 1000-clause Tsetlin-machine agent, with wrk
# on loopback: once with nothing training, once while another agent trains. Prints requests/s and the
# p50/p99 latency of each. Installs wrk from Debian's packages when missing.
#   benches/http_act.sh [--duration 10] [--connections 32] [--threads 1]
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
duration=10 connections=32 threads=1
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --connections) connections="$2"; shift 2 ;;
    --threads) threads="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
command -v wrk >/dev/null || { apt-get update -qq && apt-get install -y -qq wrk >/dev/null; }
# shellcheck source=benches/server.sh
. "$repo/benches/server.sh"
start_server --workers 1

ids="$(python3 - "$base" <<'PY'
import json, sys, time, urllib.request
base = sys.argv[1]
def call(method, path, body=None):
    req = urllib.request.Request(base + path, method=method, headers={"content-type": "application/json"},
                                 data=None if body is None else json.dumps(body).encode())
    return json.load(urllib.request.urlopen(req, timeout=60))
for _ in range(200):
    try:
        call("GET", "/v1/health"); break
    except OSError:
        time.sleep(0.05)
patch = {"approximator": {"tm": {"clauses": 1000}}}
served = call("POST", "/v1/agents", {"name": "served", "preset": "cartpole-tm", "config": patch})["id"]
trainer = call("POST", "/v1/agents", {"name": "background", "preset": "cartpole-tm", "config": patch})["id"]
call("POST", f"/v1/agents/{served}/train", {"steps": 20000, "eval_episodes": 5})
while call("GET", f"/v1/agents/{served}")["status"] != "finished":
    time.sleep(0.2)
print(served, trainer)
PY
)"
read -r served trainer <<<"$ids"
cat >"$work/act.lua" <<'LUA'
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = '{"observation": [0.01, -0.2, 0.03, 0.25]}'
LUA
run() {
  wrk -t"$threads" -c"$connections" -d"${duration}s" --latency -s "$work/act.lua" "$base/v1/agents/$served/act" >"$work/wrk.txt"
  python3 - "$1" "$work/wrk.txt" <<'PY'
import re, sys
label, text = sys.argv[1], open(sys.argv[2]).read()
rps = re.search(r"Requests/sec:\s+([\d.]+)", text).group(1)
def pct(p):
    m = re.search(rf"\s{p}%\s+([\d.]+)(us|ms|s)", text)
    v, unit = float(m.group(1)), m.group(2)
    return v / 1000 if unit == "us" else v * 1000 if unit == "s" else v
errors = re.search(r"Non-2xx or 3xx responses: (\d+)", text)
print(f"| {label} | {float(rps):,.0f} | {pct(50):.3f} | {pct(99):.3f} | {errors.group(1) if errors else 0} |")
PY
}
echo "| scenario | requests/s | p50 ms | p99 ms | non-2xx |"
echo "|---|---|---|---|---|"
run "act, nothing training"
curl -s -X POST -H 'content-type: application/json' -d '{"episodes": 100000000}' "$base/v1/agents/$trainer/train" >/dev/null
run "act, another agent training"
