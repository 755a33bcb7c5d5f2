#!/usr/bin/env bash
# Runs Clausal's RTM benchmark and the peer RTMs (pyTsetlinMachine, TMU) on the shared task, in the
# same session on the same machine, and prints the ratio table.
#   benches/compare_peers.sh [--clauses 2000] [--T 10000] [--s 5] [--weighted 1] [--epochs 3] [--seeds "1 2 3"]
# The peers come from ../shared/bench/peer_rtm.sh (set CLAUSAL_SHARED to point elsewhere), which makes
# its own virtualenv outside the repo on first use.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
shared="${CLAUSAL_SHARED:-$repo/../shared}"
clauses=2000 T=10000 s=5 weighted=1 epochs=3 seeds="1 2 3"
while [ $# -gt 0 ]; do
  case "$1" in
    --clauses) clauses="$2"; shift 2 ;;
    --T) T="$2"; shift 2 ;;
    --s) s="$2"; shift 2 ;;
    --weighted) weighted="$2"; shift 2 ;;
    --epochs) epochs="$2"; shift 2 ;;
    --seeds) seeds="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
task="$shared/bench/rtm_task"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT

cargo build --release --quiet --manifest-path "$repo/Cargo.toml"
bin="$repo/target/release/clausal"
weighted_flag=$([ "$weighted" = 1 ] && echo true || echo false)

echo "peers: $shared/bench/peer_rtm.sh --clauses $clauses --T $T --s $s --weighted $weighted --epochs $epochs" >&2
"$shared/bench/peer_rtm.sh" --clauses "$clauses" --T "$T" --s "$s" --weighted "$weighted" --epochs "$epochs" > "$out/peers.jsonl"
for seed in $seeds; do
  "$bin" bench rtm --train "$task/train.csv" --test "$task/test.csv" --clauses "$clauses" --T "$T" \
    --s "$s" --weighted "$weighted_flag" --epochs "$epochs" --seed "$seed" >> "$out/clausal.jsonl"
done

python3 - "$out/peers.jsonl" "$out/clausal.jsonl" "$epochs" <<'PY'
import json, sys
from statistics import median

peers = [json.loads(l) for l in open(sys.argv[1])]
ours = [json.loads(l) for l in open(sys.argv[2])]
epochs = int(sys.argv[3])

def summary(rows):
    fit_s = sum(r["fit_s"] for r in rows)
    return {
        # total samples trained over total fit time
        "fit": sum(r["fit_samples_per_s"] * r["fit_s"] for r in rows) / fit_s,
        "predict": median(r["predict_us_per_sample"] for r in rows),
        "single": median(r.get("predict_single_us_per_sample", r["predict_us_per_sample"]) for r in rows),
        "mae": [r["test_mae"] for r in rows if r["epoch"] == epochs],
    }

libs = {}
for r in peers:
    libs.setdefault(r["library"], []).append(r)
clausal = summary(ours)
print("| library | fit samples/s (all epochs) | predict µs/sample (batch) | predict µs/sample (single) | test MAE after %d epochs |" % epochs)
print("|---|---|---|---|---|")
for name, rows in list(libs.items()) + [("clausal", ours)]:
    s = summary(rows)
    maes = ", ".join("%.3f" % m for m in s["mae"])
    single = "%.2f" % s["single"] if name == "clausal" else "—"
    print(f"| {name} | {s['fit']:,.0f} | {s['predict']:.2f} | {single} | {maes} |")
print()
print("| ratio (clausal vs peer) | training samples/s | prediction µs/sample, batch | prediction µs/sample, single | MAE difference (clausal mean − peer) |")
print("|---|---|---|---|---|")
ours_mae = sum(clausal["mae"]) / len(clausal["mae"])
for name, rows in libs.items():
    s = summary(rows)
    print(f"| vs {name} | {clausal['fit'] / s['fit']:.1f}× faster | {s['predict'] / clausal['predict']:.1f}× lower "
          f"| {s['predict'] / clausal['single']:.1f}× lower | {ours_mae - s['mae'][0]:+.3f} |")
PY
