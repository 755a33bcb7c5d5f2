#!/usr/bin/env bash
# Exports of full-size agents against the server, state by state: trains PRESET for STEPS steps on
# SEED in a fresh `clausal serve`, prunes it to BUDGET clauses, and for the full and the pruned
# machine compiles the C export (`cc -std=c99 -Wall -Wextra -Werror -pedantic`) and compares its
# action and Q-values with POST …/act over HTTP on N states (default 100 000): every threshold of
# the export and the float32 values either side of it (the other features random), five greedy
# episodes' observations, and random states in the observation box (±5 where unbounded). Prints the
# disagreements (0 when every action and every Q-value bit matches).
#   benches/ship_exact.sh PRESET STEPS BUDGET SEED [N]
#   e.g. benches/ship_exact.sh mountaincar-tm 150000 128 101
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
if (($# < 4)); then
  sed -n '2,10p' "$0" >&2
  exit 2
fi
source "$repo/benches/lib/fresh_server.sh"
PORT="$port" WORK="$work" python3 - "$@" <<'PY'
import http.client, importlib.util, json, os, random, struct, subprocess, sys, time

port, work = int(os.environ["PORT"]), os.environ["WORK"]
preset, steps, budget, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
n = int(sys.argv[5]) if len(sys.argv) > 5 else 100_000
connection = http.client.HTTPConnection("127.0.0.1", port, timeout=600)

def call(method, path, body=None):
    connection.request(method, path, None if body is None else json.dumps(body),
                       {"Content-Type": "application/json"})
    response = connection.getresponse()
    text = response.read().decode()
    if response.status >= 300:
        raise SystemExit(f"{method} {path}: {response.status} {text}")
    return json.loads(text) if response.getheader("content-type", "").startswith("application/json") else text

def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]

def neighbour(x, step):
    bits = struct.unpack("i", struct.pack("f", x))[0]
    bits += step if bits >= 0 else -step
    return struct.unpack("f", struct.pack("i", bits))[0]

agent = call("POST", "/v1/agents", {"preset": preset, "config": {"seed": seed}})
call("POST", f"/v1/agents/{agent['id']}/train", {"steps": steps})
while call("GET", f"/v1/agents/{agent['id']}")["status"] not in ("finished", "failed"):
    time.sleep(1)
pruned = call("POST", f"/v1/agents/{agent['id']}/prune", {"max_clauses": budget})
env = next(e for e in call("GET", "/v1/environments")["items"] if e["name"] == agent["env"])
bounds = [(f["low"] if f["low"] is not None and abs(f["low"]) < 1e3 else -5.0,
           f["high"] if f["high"] is not None and abs(f["high"]) < 1e3 else 5.0)
          for f in env["observations"]]
print(f"{preset} seed {seed}, {steps} steps, pruned to {pruned['pruning']['clauses']} clauses; {n} states each")
print("machine\tclauses\tthresholds\tstates\tdisagreements")
for label, id in [("full", agent["id"]), ("pruned", pruned["id"])]:
    source = call("GET", f"/v1/agents/{id}/policy/export?format=c&policy=full")
    python = call("GET", f"/v1/agents/{id}/policy/export?format=python&policy=full")
    module_path = os.path.join(work, f"{label}_policy.py")
    with open(module_path, "w") as f:
        f.write(python)
    spec = importlib.util.spec_from_file_location(f"{label}_policy", module_path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rng = random.Random(seed)
    states = []
    for f, values in enumerate(module.CUTS):
        for c in values:
            for x in (c, neighbour(c, 1), neighbour(c, -1)):
                s = [f32(rng.uniform(lo, hi)) for lo, hi in bounds]
                s[f] = x
                states.append(s)
    for episode in range(5):
        states += [frame["observation"] for frame in call("GET", f"/v1/agents/{id}/rollout?seed={77 + episode}")["frames"]]
    while len(states) < n:
        states.append([f32(rng.uniform(lo, hi)) for lo, hi in bounds])
    states = states[:n]
    path = os.path.join(work, f"{label}.c")
    with open(path, "w") as f:
        f.write(source)
    features, actions = len(bounds), len(env["actions"])
    with open(os.path.join(work, "main.c"), "w") as f:
        f.write(f"""#include <stdio.h>
#include <stdlib.h>
int clausal_act(const float x[{features}]);
void clausal_q(const float x[{features}], double q[{actions}]);
int main(void) {{
  char line[8192]; float x[{features}]; double q[{actions}]; int i;
  while (fgets(line, sizeof line, stdin)) {{
    char *p = line;
    for (i = 0; i < {features}; i++) x[i] = strtof(p, &p);
    clausal_q(x, q);
    printf("%d", clausal_act(x));
    for (i = 0; i < {actions}; i++) printf(" %.17g", q[i]);
    printf("\\n");
  }}
  return 0;
}}
""")
    subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-c", path, "-o", path + ".o"], check=True)
    subprocess.run(["cc", "-std=c99", "-O2", os.path.join(work, "main.c"), path + ".o", "-o", path + ".bin"], check=True)
    text = "".join(" ".join(repr(v) for v in s) + "\n" for s in states)
    out = subprocess.run([path + ".bin"], input=text, capture_output=True, text=True, check=True).stdout.split("\n")
    wrong = 0
    for s, line in zip(states, out):
        decision = call("POST", f"/v1/agents/{id}/act", {"observation": s, "policy": "full"})
        parts = line.split()
        if int(parts[0]) != decision["action"] or [float(q) for q in parts[1:]] != decision["q_values"]:
            wrong += 1
    thresholds = sum(len(c) for c in module.CUTS)
    clauses = source.split("#define CLAUSAL_CLAUSES ")[1].split()[0]
    print(label, clauses, thresholds, len(states), wrong, sep="\t", flush=True)
PY
