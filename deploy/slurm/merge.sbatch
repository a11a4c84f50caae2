#!/bin/bash
# The slices joined into results/all/sweep.md and sweep.json, once every task of the array
# has ended well (submit.sh makes it wait with --dependency=afterok).
#SBATCH --job-name=twinpick-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=1G
#SBATCH --time=00:10:00
#SBATCH --output=results/slurm-merge-%j.out
set -euo pipefail
srun twinpick sweep merge results/shard-0 results/shard-1 results/shard-2 results/shard-3 results/shard-4 results/shard-5 results/shard-6 results/shard-7 --out results/all
