#!/usr/bin/env bash
# The physics' own pick success rate, family by family: every assets/scenes/picks/ scene run
# with SEEDS seeds (default 4, so 20 picks per family), picked from ground truth.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds="${1:-4}"
cargo build --quiet
for scene in assets/scenes/picks/*.toml; do
    family="$(basename "$scene" .toml)"
    cargo run --quiet -- sim "$scene" --scripted-picks --seeds "$seeds" --seconds 0.5 |
        awk -v f="$family" '/^all /{printf "%-14s %4d picks %4d in the bin %7s\n", f, $2, $3, $4}'
done
