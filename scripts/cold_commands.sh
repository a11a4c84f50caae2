#!/usr/bin/env bash
# README's two commands as a newcomer runs them: a fresh clone of REV (default HEAD) in a new
# folder with an empty target directory, then the main job's command and the tests' command one
# after the other, each timed. The crates must be downloaded already (`cargo fetch`), as on a
# machine that has fetched them once; nothing here is compiled before the clock starts.
#   bash scripts/cold_commands.sh [REV]
set -u
repo=$(cd "$(dirname "$0")/.." && pwd)
rev=${1:-HEAD}
work=$(mktemp -d)
git clone -q "$repo" "$work/main"
git -C "$work/main" checkout -q "$rev"
# The shared data beside the checkout, where the tests look for it.
[ -e "$repo/../shared" ] && ln -s "$(cd "$repo/../shared" && pwd)" "$work/shared"
cd "$work/main" || exit 1
export CARGO_TARGET_DIR="$work/target"
echo "== $(git log --oneline -1) in $work, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
start=$(date +%s)
bash scripts/setup.sh && cargo run -- run scenarios/mixed_static.toml --rerun reports/mixed_static/run.rrd
echo "== the main job's command: rc=$? in $(($(date +%s) - start)) s"
second=$(date +%s)
bash scripts/setup.sh && cargo test --workspace
echo "== the tests' command: rc=$? in $(($(date +%s) - second)) s"
echo "== both: $(($(date +%s) - start)) s (cargo's own lines give each build's time)"
