#!/usr/bin/env bash
# One Sprawl batch spread over a Slurm job array: each array task grows every
# N-th seed of the range into its own folder; a last job merges the shards.
#
#   sbatch --array=0-7 tools/slurm-batch.sh levels/default.ron 1..64 6000 runs/default
#   sbatch --dependency=afterok:<array job id> --wrap \
#       "sprawl batch --merge runs/default/shard-* --out runs/default"
#
# Each task uses the cores Slurm gives it (--cpus-per-task) for its cities.
#SBATCH --job-name=sprawl-batch
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
set -euo pipefail
level="$1" seeds="$2" ticks="$3" out="$4"
shards="${SLURM_ARRAY_TASK_COUNT:?run this as a job array (sbatch --array=0-N)}"
index="${SLURM_ARRAY_TASK_ID:?}"
sprawl batch --level "$level" --seeds "$seeds" --ticks "$ticks" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" --shard "$index/$shards" \
    --out "$out/shard-$index"
