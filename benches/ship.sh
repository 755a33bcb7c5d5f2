#!/usr/bin/env bash
# Shipping a policy, measured: trains PRESET for STEPS steps on SEED in a fresh `clausal serve`,
# prunes the policy it serves to BUDGET clauses, and for the full and the pruned machine prints
# the exported C file's size, its object's size compiled with `cc -std=c99 -Os` (`size`: text,
# data, bss), and the wall-clock seconds of two verifications over the whole observation space
# (q_margin_at_least 0, which holds: every cell checked; and never the action the policy takes at
# the origin, which fails at its first counterexample), with their cells.
#   benches/ship.sh PRESET STEPS BUDGET SEED
#   e.g. benches/ship.sh cartpole-tm 50000 64 101
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
if (($# != 4)); then
  sed -n '2,8p' "$0" >&2
  exit 2
fi
source "$repo/benches/lib/fresh_server.sh"
BASE="http://127.0.0.1:$port" WORK="$work" python3 - "$@" <<'PY'
import json, os, subprocess, sys, time, urllib.request

base, work = os.environ["BASE"], os.environ["WORK"]
preset, steps, budget, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])

def call(method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(base + path, data=data, method=method,
                                     headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(request, timeout=600) as response:
        text = response.read().decode()
        return json.loads(text) if response.headers.get_content_type() == "application/json" else text

agent = call("POST", "/v1/agents", {"preset": preset, "config": {"seed": seed}})
call("POST", f"/v1/agents/{agent['id']}/train", {"steps": steps})
while call("GET", f"/v1/agents/{agent['id']}")["status"] not in ("finished", "failed"):
    time.sleep(1)
pruned = call("POST", f"/v1/agents/{agent['id']}/prune", {"max_clauses": budget})
print(f"{preset} seed {seed}, {steps} steps; pruned to {pruned['pruning']['clauses']} clauses")
print("machine\tclauses\tsource_bytes\ttext\tdata\tbss\tverify_holds_s\tcells\tchecked\tverify_fails_s\tchecked")
for label, info in [("full", agent), ("pruned", pruned)]:
    id = info["id"]
    source = call("GET", f"/v1/agents/{id}/policy/export?format=c&policy=full")
    path = os.path.join(work, f"{label}.c")
    with open(path, "w") as f:
        f.write(source)
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-Os", "-c", path, "-o", path + ".o"], check=True)
    text, data, bss = subprocess.run(["size", path + ".o"], check=True, capture_output=True,
                                     text=True).stdout.splitlines()[1].split()[:3]
    clauses = source.split("#define CLAUSAL_CLAUSES ")[1].split()[0]
    features = int(source.split("#define CLAUSAL_FEATURES ")[1].split()[0])
    start = time.perf_counter()
    holds = call("POST", f"/v1/agents/{id}/verify", {"property": {"q_margin_at_least": 0.0}})
    holds_s = time.perf_counter() - start
    at_origin = call("POST", f"/v1/agents/{id}/act", {"observation": [0.0] * features})["action"]
    start = time.perf_counter()
    fails = call("POST", f"/v1/agents/{id}/verify", {"property": {"never": [at_origin]}})
    fails_s = time.perf_counter() - start
    assert holds["holds"] and not fails["holds"], (holds, fails)
    print(label, clauses, len(source.encode()), text, data, bss, f"{holds_s:.2f}", holds["cells"],
          holds["cells_checked"], f"{fails_s:.2f}", fails["cells_checked"], sep="\t", flush=True)
PY
