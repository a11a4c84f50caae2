#!/bin/bash
# Queues the sweep's array and, after it, the merge. Run from the folder that holds
# scenarios/ (and where results/ will be written).
set -euo pipefail
mkdir -p results
array=$(sbatch --parsable "$(dirname "$0")/sweep.sbatch")
sbatch --dependency="afterok:${array%%;*}" "$(dirname "$0")/merge.sbatch"
