#!/usr/bin/env bash
# The physics' own pick success rate, family by family: every assets/scenes/picks/ scene run
# with SEEDS seeds (default 4, so 20 picks per family), picked from ground truth.
set -euo pipefail
cd "$(dirname "$0")/.."
seeds="${1:-4}"
cargo build --quiet
for scene in assets/scenes/picks/*.toml; do
    ./target/debug/twinpick sim "$scene" --scripted-picks --seeds "$seeds" --seconds 0.5 |
        awk -v s="$scene" '/^all /{print s": "$0}'
done
