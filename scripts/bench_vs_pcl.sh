#!/usr/bin/env bash
# Our segmentation beside PCL's, same stages, same parameters, same clouds, one sitting.
#   bash scripts/bench_vs_pcl.sh [ROUNDS]      (default 2 rounds, about 3 minutes each)
# Needs ../shared/bench set up once (its setup.sh, or just libpcl-dev plus a venv with numpy,
# pillow and scipy at ${BENCH_VENV:-~/.cache/twinpick-bench}/venv). Each round runs PCL on 1 and 2
# threads, then our criterion bench `crop_to_centroids`; the table gives, per input, the
# median over rounds of each side's median, and the ratio. The machine is shared and noisy:
# compare the ratios, and the rounds with each other.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=${1:-2}
bench=../shared/bench
V=${BENCH_VENV:-$HOME/.cache/twinpick-bench}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/twinpick/target}"
results=$("$V/venv/bin/python" -c "import sys; sys.path.insert(0, '$bench'); import common; print(common.RESULTS)")
[[ -f $results/inputs.txt ]] || (cd $bench && ./run_all.sh scenes)
[[ -x $V/build/bench_pcl ]] || (cd $bench && ./run_all.sh build)
out=$(mktemp -d)
for r in $(seq "$rounds"); do
  (cd $bench && THREADS="1 2" ./run_all.sh pcl >/dev/null)
  cp "$results"/pcl_t1.json "$out/pcl_t1_$r.json"
  cp "$results"/pcl_t2.json "$out/pcl_t2_$r.json"
  TWINPICK_BENCH_MANIFEST=$results/inputs.txt cargo bench -q -p twinpick-perception --bench pipeline -- crop_to_centroids \
    2> "$out/ours_$r.log" >/dev/null
  for t in 1 2; do
    for d in "$CARGO_TARGET_DIR"/criterion/crop_to_centroids/t$t/*/; do
      name=$(basename "$d")
      cp "$d/new/estimates.json" "$out/ours_t${t}_${name}_$r.json"
    done
  done
done
"$V/venv/bin/python" - "$out" "$rounds" <<'PY'
import json, statistics, sys, re, glob, os
out, rounds = sys.argv[1], int(sys.argv[2])
def med(xs): return statistics.median(xs)
pcl = {t: [json.load(open(f"{out}/pcl_t{t}_{r}.json"))["inputs"] for r in range(1, rounds + 1)] for t in (1, 2)}
ours_sizes = {}
for line in open(f"{out}/ours_1.log"):
    m = re.match(r"clusters (\S+) \[(.*)\]", line)
    if m: ours_sizes[m.group(1)] = [int(x) for x in m.group(2).split(",") if x.strip()]
print("| input | PCL 1 thread (ms) | ours 1 thread (ms) | ratio | PCL 2 threads | ours 2 threads | ratio | clusters PCL / ours |")
print("|---|---|---|---|---|---|---|---|")
for name in pcl[1][0]:
    row = [name]
    for t in (1, 2):
        p = med([run[name]["stages"]["total_crop_to_centroids"]["median_ms"] for run in pcl[t]])
        o = med([json.load(open(f"{out}/ours_t{t}_{name}_{r}.json"))["median"]["point_estimate"] / 1e6 for r in range(1, rounds + 1)])
        row += [f"{p:.1f}", f"{o:.1f}", f"{o / p:.2f}"]
    ps, os_ = pcl[1][0][name]["sizes"], ours_sizes.get(name, [])
    same = "same sizes" if ps == os_ else f"{len(ps)} / {len(os_)}"
    row.append(same if ps == os_ else f"{ps} / {os_}")
    print("| " + " | ".join(row) + " |")
PY
