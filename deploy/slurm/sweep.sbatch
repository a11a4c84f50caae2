#!/bin/bash
# The sweep as a Slurm job array: task k runs slice k of the array's tasks
# (SLURM_ARRAY_TASK_ID, SLURM_ARRAY_TASK_COUNT) into results/shard-k, with the twinpick
# binary, its assets and the scenarios on every node (a shared checkout, or the container
# image through the site's container plugin). Submit with submit.sh, which queues the merge
# after it.
#SBATCH --job-name=twinpick-sweep
#SBATCH --array=0-7
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=04:00:00
#SBATCH --output=results/slurm-%A_%a.out
set -euo pipefail
# Headless: no display for Mesa's device-select layer to probe (see .cargo/config.toml).
export NODEVICE_SELECT=1
srun twinpick sweep scenarios/trials_50.toml scenarios/moving_belt.toml --seeds 100 --jobs "$SLURM_CPUS_PER_TASK" --shard auto --out "results/shard-$SLURM_ARRAY_TASK_ID"
