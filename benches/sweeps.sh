#!/usr/bin/env bash
# Sweep benchmarks (not tests):
#   1. the thesis's Appendix C grid (examples/sweeps/thesis-*.json: 56 settings × 5 seeds × 300
#      episodes) with `clausal sweep run` on every core, its wall time, and each row's win rates beside
#      the thesis's;
#   2. the overhead of a sweep: 20 trials as one `clausal sweep run --workers W` against the same 20
#      trials run back to back as separate `clausal sweep trial` processes, W at a time.
# usage: benches/sweeps.sh [--workers W] [--skip-grid] [--skip-overhead]
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
workers="$(nproc)"
grid=1
overhead=1
while [ $# -gt 0 ]; do
  case "$1" in
    --workers) workers="$2"; shift 2 ;;
    --skip-grid) grid=0; shift ;;
    --skip-overhead) overhead=0; shift ;;
    *) echo "unknown argument $1" >&2; exit 2 ;;
  esac
done
cargo build --release --locked --quiet --manifest-path "$repo/Cargo.toml"
clausal="$repo/target/release/clausal"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

if [ "$grid" = 1 ]; then
  start=$(date +%s.%N)
  for spec in "$repo"/examples/sweeps/thesis-*.json; do
    "$clausal" sweep run "$spec" --workers "$workers" --json | tail -1 >"$work/$(basename "$spec" .json).out"
  done
  end=$(date +%s.%N)
  python3 - "$work" "$repo/examples/sweeps" "$(echo "$end - $start" | bc)" <<'PY'
import json, sys, os
work, specs, wall = sys.argv[1], sys.argv[2], float(sys.argv[3])
# The thesis's win rates (Appendix C, Tables 2-4), in the order of each spec's settings × replay
# (ER, then PER), and its hours per 300-episode run (Table 1).
thesis = {
    "thesis-table2-cartpole": [10, 12, 0, 0, 10, 12, 0, 0, 20, 20, 2, 2, 0, 0, 0, 0],
    "thesis-table3-mountaincar-rtm": [0] * 16,
    "thesis-table4-mountaincar-iwrtm": [0] * 16,
}
hours = {("rtm", 3000): 17, ("rtm", 2000): 14, ("rtm", 1000): 10, ("rtm", 500): 4,
         ("iw_rtm", 3000): 18, ("iw_rtm", 2000): 14, ("iw_rtm", 1000): 12, ("iw_rtm", 500): 5}
trials = 0
for name in sorted(os.listdir(specs)):
    base = name[:-5]
    out = json.load(open(f"{work}/{base}.out"))
    trials += out["trials"]
    rows = sorted(out["rows"], key=lambda r: r["setting"])
    print(f"\n### {base} ({out['trials']} trials, {out['wall_s']:.1f} s)\n")
    if base in thesis:
        print("| setting | agent | replay | clauses | T | s | thesis win rate | greedy win rate | training win rate | mean return |")
        print("|---|---|---|---|---|---|---|---|---|---|")
        for r, t in zip(rows, thesis[base]):
            v = r["values"]
            print(f"| {r['setting']} | {v['approximator.kind']} | {'PER' if v['replay']['kind'] == 'prioritized' else 'ER'} "
                  f"| {v['approximator.tm.clauses']} | {v['approximator.tm.T']} | {v['approximator.tm.s']} | {t} % "
                  f"| {100 * r['win_rate']:.0f} % | {100 * r['training_win_rate']:.1f} % | {r['mean_return']:.1f} ± {r['std_return']:.1f} |")
    else:
        print("| agent | clauses | thesis hours per run | Clausal s per run (mean of 5 seeds) | mean return |")
        print("|---|---|---|---|---|")
        for r in rows:
            v = r["values"]
            key = (v["approximator.kind"], v["approximator.tm.clauses"])
            print(f"| {key[0]} | {key[1]} | {hours[key]} | {r['wall_s']:.2f} | {r['mean_return']:.1f} |")
print(f"\nthesis grid: {trials} trials in {wall:.1f} s wall on {os.cpu_count()} cores")
PY
fi

if [ "$overhead" = 1 ]; then
  cat >"$work/overhead.json" <<'EOF'
{"name": "overhead", "base": {"preset": "cartpole-tm", "config": {"approximator": {"tm": {"clauses": 300}}}},
 "grid": {"approximator.tm.s": [1.5, 2.0, 3.0, 4.0]}, "seeds": [1, 2, 3, 4, 5],
 "budget": {"steps": 15000}, "eval_episodes": 20}
EOF
  "$clausal" sweep plan "$work/overhead.json" --out "$work/plan" >/dev/null
  t0=$(date +%s.%N)
  "$clausal" sweep run "$work/overhead.json" --workers "$workers" --json | tail -1 >"$work/run.out"
  t1=$(date +%s.%N)
  seq 0 19 | xargs -P "$workers" -I{} "$clausal" sweep trial "$work/plan" {} >/dev/null
  t2=$(date +%s.%N)
  "$clausal" sweep collect "$work/plan" --json >"$work/collect.out"
  python3 - "$work" "$(echo "$t1 - $t0" | bc)" "$(echo "$t2 - $t1" | bc)" "$workers" <<'PY'
import json, sys
work, sweep_s, separate_s, workers = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
run, collect = json.load(open(f"{work}/run.out")), json.load(open(f"{work}/collect.out"))
same = [r["returns"] for r in run["rows"]] == [r["returns"] for r in collect["rows"]]
print(f"\nsweep overhead (20 trials, {workers} workers): one sweep {sweep_s:.2f} s, the same trials as "
      f"separate processes {separate_s:.2f} s, ratio {sweep_s / separate_s:.3f}; identical results: {same}")
PY
fi
