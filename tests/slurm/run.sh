#!/usr/bin/env bash
# A real single-node Slurm cluster for the sweep plan/trial/collect path: installs Debian's slurm-wlm
# and munge when missing, writes a slurm.conf into a temporary directory (one node sized from nproc
# and free), starts munged, slurmctld and slurmd itself, submits a small plan with sbatch, kills one
# array task mid-run and requeues it, waits for the array (bounded), collects the table and checks it
# against the same sweep run with `clausal sweep run`, then stops the daemons by their pids.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  (apt-get install -y -qq slurm-wlm munge >/dev/null 2>&1) ||
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null)
fi
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
clausal="$repo/target/release/clausal"

work="$(mktemp -d /tmp/clausal-slurm-XXXXXX)"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  done
  rm -rf "$work"
}
trap cleanup EXIT

# --- munge: its own key, socket and files under $work ---------------------------------------------
mkdir -p "$work/munge"
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/munge.socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
  --seed-file="$work/munge/munged.seed"
for _ in $(seq 100); do [ -s "$work/munge/munged.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/munge/munged.pid")")

# --- slurm: one node with this machine's cores and memory -----------------------------------------
host="$(hostname -s)"
cpus="$(nproc)"
memory="$(free -m | awk '/^Mem:/ {print int($2 * 0.9)}')"
mkdir -p "$work/spool/ctld" "$work/spool/d" "$work/log"
cat >"$work/slurm.conf" <<EOF
ClusterName=clausal-test
SlurmctldHost=$host
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/munge.socket
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobRequeue=1
ReturnToService=2
SchedulerType=sched/backfill
SlurmctldPort=$((20000 + RANDOM % 10000))
SlurmdPort=$((30000 + RANDOM % 10000))
StateSaveLocation=$work/spool/ctld
SlurmdSpoolDir=$work/spool/d
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
NodeName=$host CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
slurmctld -c -f "$SLURM_CONF"
for _ in $(seq 100); do [ -s "$work/slurmctld.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/slurmctld.pid")")
slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do [ -s "$work/slurmd.pid" ] && break; sleep 0.1; done
pids+=("$(cat "$work/slurmd.pid")")
for _ in $(seq 300); do
  sinfo -h -o %T 2>/dev/null | grep -qE '^idle' && break
  sleep 0.1
done
sinfo -h -o %T | grep -qE '^idle' || { cat "$work/log/"*.log; echo "the node never became idle"; exit 1; }

# --- a small sweep: 2 settings × 3 seeds --------------------------------------------------------
cat >"$work/spec.json" <<'EOF'
{"name": "slurm-test",
 "base": {"preset": "cartpole-tm", "config": {"approximator": {"tm": {"clauses": 100, "T": 400}},
          "training": {"learning_starts": 200}}},
 "grid": {"approximator.tm.s": [2.0, 3.5]},
 "seeds": [1, 2, 3],
 "budget": {"steps": 20000}, "eval_episodes": 20}
EOF
"$clausal" sweep plan "$work/spec.json" --out "$work/plan"
job="$(sbatch --parsable "$work/plan/slurm.sbatch")"
job="${job%%;*}"
echo "submitted array job $job"

# Kill task 1 mid-run and requeue it: it runs again from the start and its result is still written.
for _ in $(seq 600); do
  state="$(squeue -h -j "${job}_1" -o %T 2>/dev/null || true)"
  [ "$state" = RUNNING ] && break
  sleep 0.1
done
[ "$state" = RUNNING ] || { echo "task 1 never ran (state: $state)"; exit 1; }
scontrol requeue "${job}_1"
echo "requeued task ${job}_1 while it was running"

for _ in $(seq 3000); do
  [ -z "$(squeue -h -j "$job" 2>/dev/null)" ] && break
  sleep 0.2
done
[ -z "$(squeue -h -j "$job")" ] || { squeue; echo "the array did not finish in time"; exit 1; }

"$clausal" sweep collect "$work/plan" --json >"$work/collected.json"
# A repeated task is harmless: it overwrites its result with the same one.
"$clausal" sweep trial "$work/plan" 0 >/dev/null
"$clausal" sweep collect "$work/plan" --json >"$work/collected-again.json"
"$clausal" sweep run "$work/spec.json" --workers "$cpus" --json | tail -1 >"$work/local.json"

# Import the finished trials into a running server as finished agents.
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
"$clausal" serve --addr "127.0.0.1:$port" --workers 1 --data-dir "$work/server-data" >"$work/log/serve.log" 2>&1 &
pids+=("$!")
for _ in $(seq 200); do "$clausal" health --addr "127.0.0.1:$port" >/dev/null 2>&1 && break; sleep 0.05; done
"$clausal" sweep collect "$work/plan" --json --server "http://127.0.0.1:$port" >"$work/imported.json"
python3 - "$port" "$work/imported.json" <<'PY'
import json, sys, urllib.request
port, imported = sys.argv[1], json.load(open(sys.argv[2]))
agents = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/v1/agents"))["items"]
assert len(imported["imported"]) == 6, imported["imported"]
assert sorted(a["id"] for a in agents) == sorted(imported["imported"]), agents
assert all(a["status"] == "finished" for a in agents), agents
print("slurm: 6 finished trials imported into a server")
PY

python3 - "$work" <<'PY'
import json, sys
work = sys.argv[1]
collected = json.load(open(f"{work}/collected.json"))
again = json.load(open(f"{work}/collected-again.json"))
local = json.load(open(f"{work}/local.json"))
assert collected["missing"] == [] and collected["failed"] == [] and collected["unreadable"] == [], collected
assert collected["done"] == collected["trials"] == 6, collected
def table(t):
    return [(r["setting"], r["seeds_done"], r["mean_return"], r["std_return"], r["win_rate"], r["steps"], r["returns"])
            for r in t["rows"]]
assert table(collected) == table(local), (table(collected), table(local))
assert table(again) == table(collected)
assert collected["best"] == local["best"]
print("slurm: the collected table equals the local run:", table(collected))
PY

# --- the same sweeps sent to the cluster by the server (executor "slurm") -------------------------
# The server from above restarts with a shared sweep directory; SLURM_CONF reaches sbatch through
# its environment.
kill "${pids[-1]}"; wait "${pids[-1]}" 2>/dev/null || true; unset 'pids[-1]'
start_server() {
  "$clausal" serve --addr "127.0.0.1:$port" --workers 1 --data-dir "$work/server-data" \
    --sweep-dir "$work/sweeps" >>"$work/log/serve.log" 2>&1 &
  server=$!
  for _ in $(seq 200); do "$clausal" health --addr "127.0.0.1:$port" >/dev/null 2>&1 && break; sleep 0.05; done
}
start_server
pids+=("$server")
"$clausal" watch --addr "127.0.0.1:$port" >"$work/events.jsonl" 2>/dev/null &
watcher=$!
pids+=("$watcher")
python3 "$repo/tests/slurm/server_sweeps.py" "http://127.0.0.1:$port" "$work" table
kill "$watcher"
python3 - "$work" <<'PY'
import json, sys
events = [json.loads(l) for l in open(f"{sys.argv[1]}/events.jsonl") if l.strip()]
progress = [e for e in events if e.get("type") == "sweep_progress"]
finished = [e for e in events if e.get("type") == "sweep_finished"]
assert len(progress) == 6 and sorted(e["trial"]["index"] for e in progress) == list(range(6)), progress
assert len(finished) == 1 and finished[0]["status"] == "finished", finished
print("slurm: the server streamed sweep_progress for each of the 6 trials as it landed, then sweep_finished")
PY
python3 "$repo/tests/slurm/server_sweeps.py" "http://127.0.0.1:$port" "$work" cancel
# Restart: a sweep is submitted, the server stops while its tasks run, one task is cancelled on the
# cluster meanwhile, and the restarted server follows the same job to the end.
python3 "$repo/tests/slurm/server_sweeps.py" "http://127.0.0.1:$port" "$work" submit >"$work/restart.json"
kill "$server"; wait "$server" 2>/dev/null || true
job="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["job"])' "$work/restart.json")"
victim="$(squeue -h -r -j "$job" -o %i | tail -n 1)"
[ -n "$victim" ] || { echo "every task of $job ended before the restart"; exit 1; }
scancel "$victim"
echo "slurm: server stopped; cancelled task $victim on the cluster meanwhile"
start_server
pids+=("$server")
python3 "$repo/tests/slurm/server_sweeps.py" "http://127.0.0.1:$port" "$work" after-restart "${victim#*_}"
echo "slurm test passed"
