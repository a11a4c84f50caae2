#!/usr/bin/env bash
# The classifier beside PyTorch and ONNX Runtime in one sitting: our criterion bench
# (burn's layers and the fused path at batch 1 and 8, one SGD step at batch 64), then
# ../shared/bench/bench_cnn.py on the same thread count.
#   THREADS=2 bash scripts/bench_vs_pytorch.sh
# Needs the reference venv at ${BENCH_VENV:-~/.cache/twinpick-bench}/venv with torch 2.15 and
# onnxruntime 1.32 (../shared/bench/setup.sh). The machine is shared: compare within a sitting.
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${THREADS:-2}
V=${BENCH_VENV:-$HOME/.cache/twinpick-bench}
echo "== twinpick (burn flex), $threads threads"
RAYON_NUM_THREADS=$threads cargo bench -q -p twinpick-perception --bench classifier -- \
  --warm-up-time 3 --measurement-time 10 2>&1 | grep -E "time:" || true
echo "== PyTorch / ONNX Runtime, $threads threads"
(cd ../shared/bench && "$V/venv/bin/python" bench_cnn.py --threads "$threads" --runs 100 \
  --train-runs 10 --batches 1,8 --onnx 2>&1 | grep -E "^(torch|onnxruntime) infer|^train step" | cut -c1-120)
