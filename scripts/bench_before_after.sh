#!/usr/bin/env bash
# One sitting of the speed benches on two trees, for a change that should cost no speed:
#   bash scripts/bench_before_after.sh REV [PAIRS]
# checks REV out in a worktree beside the checkout, and runs each bench command PAIRS times
# (default 3) as a pair, REV's tree then this one's, back to back, so that the machine's drift
# falls on both alike. Prints each bench's medians and the median of the pairs' ratios
# (after / before) with their range. Release builds of both trees come first (a cold release
# build of the tree takes about 25 minutes on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: bench_before_after.sh REV [PAIRS]}
pairs=${2:-3}
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-${XDG_CACHE_HOME:-$HOME/.cache}/twinpick/target}"
before="${TMPDIR:-/tmp}/twinpick-before-$(git rev-parse --short "$rev")"
[ -d "$before" ] || git worktree add -f --detach "$before" "$rev" >/dev/null
after=$(pwd)
opts=(--measurement-time 3 --warm-up-time 1)
benches=(
  "twinpick-perception classifier infer_fused|sgd_step_b64$"
  "twinpick-perception pipeline crop_to_centroids/t1"
  "twinpick-robot kinematics fk/|ik/"
  "twinpick-sim step world_step"
  "twinpick-sim capture xtion"
)
log=$(mktemp)
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p'), $(grep -c ^processor /proc/cpuinfo) threads," \
  "$(grep -qw amx_tile /proc/cpuinfo && echo AMX || echo 'no AMX')," \
  "$(grep -qw avx512f /proc/cpuinfo && echo AVX-512 || echo 'no AVX-512')"
for b in "${benches[@]}"; do
  read -r package bench filter <<<"$b"
  for tree in "$before" "$after"; do
    (cd "$tree" && cargo bench -q -p "$package" --bench "$bench" --no-run)
  done
  for k in $(seq "$pairs"); do
    for side in before after; do
      tree=$before; [ $side = after ] && tree=$after
      echo "##### $k $side" >>"$log"
      (cd "$tree" && cargo bench -q -p "$package" --bench "$bench" -- "$filter" "${opts[@]}") >>"$log" 2>&1
    done
  done
done
python3 - "$log" <<'PY'
import re, statistics, sys
unit = {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}
seen, side, name = {}, None, None
for line in open(sys.argv[1], encoding="utf-8"):
    m = re.match(r"##### (\d+) (\w+)", line)
    if m:
        side = (m.group(1), m.group(2))
        continue
    m = re.match(r"^(\S.*?)?\s*time:\s+\[\S+ \S+ (\S+) (\S+) ", line)
    if m:
        name = m.group(1) or name
        seen.setdefault(name, {})[side] = float(m.group(2)) * unit[m.group(3)]
    elif re.match(r"^\S+/\S+\s*$", line):
        name = line.strip()
def show(x):
    return f"{x * 1e9:.0f} ns" if x < 1e-6 else f"{x * 1e6:.2f} µs" if x < 1e-3 else f"{x * 1e3:.3g} ms"
print("| bench | before | after | ratio, median (range) |\n|---|---|---|---|")
for name, runs in seen.items():
    keys = sorted({k for k, _ in runs})
    both = [(runs[(k, "before")], runs[(k, "after")]) for k in keys if (k, "before") in runs and (k, "after") in runs]
    if not both:
        continue
    ratios = [a / b for b, a in both]
    print(f"| {name} | {show(statistics.median(b for b, _ in both))} | "
          f"{show(statistics.median(a for _, a in both))} | "
          f"{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f}) |")
PY
rm -f "$log"
