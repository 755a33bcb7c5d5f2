#!/usr/bin/env bash
# Memory and disk per agent: starts a release server on an empty data dir, creates N agents of PRESET,
# reports RSS per idle agent; trains each for EPISODES episodes and reports the database and WAL sizes,
# bytes per stored checkpoint and per stored episode.
#   benches/memory.sh [PRESET] [N] [EPISODES]     (default mountaincar-tm 20 3)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
preset="${1:-mountaincar-tm}"
n="${2:-20}"
episodes="${3:-3}"
# shellcheck source=benches/server.sh
. "$repo/benches/server.sh"
start_server --workers 1 --max-agents "$((n + 1))"
python3 - "$base" "$server" "$preset" "$n" "$episodes" "$work/data" <<'PY'
import json, os, sqlite3, sys, time, urllib.request

base, pid, preset, n, episodes, db = sys.argv[1], int(sys.argv[2]), sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), sys.argv[6]

def call(method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(base + path, data=data, method=method, headers={"content-type": "application/json"})
    with urllib.request.urlopen(req, timeout=120) as r:
        return json.loads(r.read() or b"null")

def rss():
    with open(f"/proc/{pid}/status") as f:
        return next(int(l.split()[1]) * 1024 for l in f if l.startswith("VmRSS:"))

def size(name):
    path = os.path.join(db, name)
    return os.path.getsize(path) if os.path.exists(path) else 0

for _ in range(200):
    try:
        call("GET", "/v1/health"); break
    except OSError:
        time.sleep(0.05)
before = rss()
ids = [call("POST", "/v1/agents", {"preset": preset, "config": {"seed": i + 1}})["id"] for i in range(n)]
idle = (rss() - before) / n
for i in ids:
    call("POST", f"/v1/agents/{i}/train", {"episodes": episodes})
for i in ids:
    while call("GET", f"/v1/agents/{i}")["status"] != "finished":
        time.sleep(0.2)
time.sleep(1)  # the writer's batch window
conn = sqlite3.connect(os.path.join(db, "clausal.db"))
checkpoint = conn.execute("SELECT AVG(LENGTH(data)) FROM checkpoints").fetchone()[0]
stored, per_episode = conn.execute("SELECT COUNT(*), AVG(LENGTH(report)) FROM episodes").fetchone()
conn.close()
print(f"preset {preset}, {n} agents, {episodes} training episodes each")
print(f"RSS per idle agent:           {idle / 2**20:8.1f} MiB")
print(f"RSS per trained agent:        {(rss() - before) / n / 2**20:8.1f} MiB")
print(f"bytes per stored checkpoint:  {checkpoint / 2**20:8.2f} MiB")
print(f"bytes per stored episode:     {per_episode:8.0f} B ({stored} episodes)")
print(f"clausal.db:                   {size('clausal.db') / 2**20:8.1f} MiB")
print(f"clausal.db-wal:               {size('clausal.db-wal') / 2**20:8.1f} MiB")
PY
