#!/usr/bin/env bash
# Soak test: a release server with 6 agents (CartPole and MountainCar, Tsetlin machine and DQN) training
# on 2 workers (finished agents are given another request, so all six keep taking turns) while `act` is
# driven with varied observations from 4 client threads. Prints act/s, p50/p99 latency and the server's
# RSS every 30 s; fails if any request fails, the server dies, or RSS still grows over the last third.
#   benches/soak.sh [--minutes N]   (default 10)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
minutes=10
if [ "${1:-}" = "--minutes" ]; then minutes="$2"; fi
# shellcheck source=benches/server.sh
. "$repo/benches/server.sh"
start_server --workers 2
python3 - "$base" "$server" "$minutes" <<'PY'
import json, random, sys, threading, time, urllib.error, urllib.request

base, pid, minutes = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])

def call(method, path, body=None, timeout=30):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method,
                                 headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=timeout) as r:
        return r.status, json.loads(r.read() or b"null")

def rss_mib():
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise SystemExit("the server died")

for _ in range(200):
    try:
        call("GET", "/v1/health", timeout=1)
        break
    except OSError:
        time.sleep(0.05)
else:
    sys.exit("server did not start")

agents = []
for preset in ["cartpole-tm", "mountaincar-tm", "cartpole-dqn", "mountaincar-dqn"] * 2:
    if len(agents) == 6:
        break
    _, a = call("POST", "/v1/agents", {"preset": preset, "config": {"seed": len(agents) + 1}})
    agents.append((a["id"], a["env"]))
BUDGET = {"steps": 20000}
for agent_id, _ in agents:
    call("POST", f"/v1/agents/{agent_id}/train", BUDGET)

lock = threading.Lock()
latencies, failures, stop = [], [], threading.Event()

def observation(env, rng):
    if env.startswith("CartPole"):
        return [rng.uniform(-2.4, 2.4), rng.uniform(-3, 3), rng.uniform(-0.2, 0.2), rng.uniform(-3, 3)]
    return [rng.uniform(-1.2, 0.6), rng.uniform(-0.07, 0.07)]

def drive(seed):
    rng = random.Random(seed)
    while not stop.is_set():
        agent_id, env = rng.choice(agents)
        start = time.perf_counter()
        try:
            call("POST", f"/v1/agents/{agent_id}/act", {"observation": observation(env, rng)})
            elapsed = time.perf_counter() - start
            with lock:
                latencies.append(elapsed)
        except (urllib.error.URLError, OSError) as e:
            with lock:
                failures.append(f"act: {e}")

threads = [threading.Thread(target=drive, args=(i,), daemon=True) for i in range(4)]
for t in threads:
    t.start()

end = time.time() + minutes * 60
samples = []  # (elapsed s, rss MiB)
started = time.time()
next_report = started + 30
window_start = started
print(f"{'t s':>6} {'act/s':>8} {'p50 ms':>8} {'p99 ms':>8} {'RSS MiB':>9} {'failures':>9}", flush=True)
while time.time() < end and not failures:
    time.sleep(1)
    for agent_id, _ in agents:
        _, a = call("GET", f"/v1/agents/{agent_id}")
        if a["status"] == "finished":
            call("POST", f"/v1/agents/{agent_id}/train", BUDGET)
    if time.time() >= next_report:
        with lock:
            window, latencies[:] = sorted(latencies), []
        now = time.time()
        rss = rss_mib()
        samples.append((now - started, rss))
        n = len(window)
        p = lambda q: window[min(n - 1, int(q * n))] * 1000 if n else float("nan")
        print(f"{now - started:6.0f} {n / (now - window_start):8.0f} {p(0.5):8.2f} {p(0.99):8.2f} "
              f"{rss:9.1f} {len(failures):9d}", flush=True)
        window_start, next_report = now, now + 30
stop.set()
for t in threads:
    t.join(timeout=35)
rss_mib()
if failures:
    sys.exit(f"FAIL: {len(failures)} failed requests, e.g. {failures[0]}")
last_third = [rss for t, rss in samples if t >= (samples[-1][0] * 2 / 3)] if samples else []
if len(last_third) >= 2 and last_third[-1] > last_third[0] * 1.05 + 8:
    sys.exit(f"FAIL: RSS still grows over the last third ({last_third[0]:.1f} -> {last_third[-1]:.1f} MiB)")
print("ok: no failed request, the server is alive, RSS flat over the last third")
PY
