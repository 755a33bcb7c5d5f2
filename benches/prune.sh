#!/usr/bin/env bash
# Pruned agents over seeds no tuning saw: trains PRESET for STEPS environment steps on each seed
# (`clausal train`, the hub and worker loop of the server), prunes the policy it serves to at most
# BUDGET clauses in all (`--prune`), and prints one row per seed: both agents' mean return over 100
# greedy episodes on the same evaluation seeds, the pruned agent's clauses and fidelity, the median
# and 90th-percentile number of clauses that carry 80 % of a decision's margin, and the pruning's
# seconds; then how many seeds reach BAR.
#   benches/prune.sh PRESET STEPS BUDGET BAR SEED...
#   e.g. benches/prune.sh cartpole-tm 50000 64 475 101 102 103 104 105 106 107 108 109 110
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
if (($# < 5)); then
  sed -n '2,9p' "$0" >&2
  exit 2
fi
preset=$1 steps=$2 budget=$3 bar=$4
shift 4
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
printf 'seed\tfull\tpruned\tclauses\tfidelity\tmedian\tp90\tseconds\n'
for seed in "$@"; do
  "$repo/target/release/clausal" train --preset "$preset" --steps "$steps" --seed "$seed" \
    --prune "$budget" --json 2>/dev/null | SEED=$seed python3 -c '
import json, os, sys
for line in sys.stdin:
    d = json.loads(line)
    if d.get("type") != "pruned":
        continue
    e, x = d["evaluation"], d["explanations"]
    print(os.environ["SEED"], e["full"]["mean_return"], e["pruned"]["mean_return"], d["clauses"],
          round(d["fidelity"], 4), x["median_clauses"], x["p90_clauses"], round(d["seconds"], 2),
          sep="\t", flush=True)
'
done | BAR=$bar python3 -c '
import os, sys
rows = [line.split("\t") for line in sys.stdin if line.strip()]
bar = float(os.environ["BAR"])
for r in rows:
    print("\t".join(r), end="")
print(f"pruned agents reaching {bar}: {sum(float(r[2]) >= bar for r in rows)}/{len(rows)}; "
      f"largest median explanation: {max((float(r[5]) for r in rows), default=0)} clauses; "
      f"slowest pruning: {max((float(r[7]) for r in rows), default=0)} s")
'
