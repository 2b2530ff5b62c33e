#!/bin/bash
# A partitioned `pigeon collect` as a Slurm job array: one array task per
# piece, SLURM_ARRAY_TASK_ID as the piece index (docs/scale.md).
#
#   export PIGEON=/opt/pigeon/bin/pigeon RECIPE=/shared/recipes/pigeon-30k.toml OUT=/shared/corpus-30k
#   jobid=$(sbatch --parsable --export=ALL integrations/slurm/pigeon-collect.sbatch)
#   sbatch --dependency=afterok:$jobid --export=ALL integrations/slurm/pigeon-merge.sbatch
#
# The array must be 0-(K-1), one task per piece: K is SLURM_ARRAY_TASK_COUNT.
# A task that is requeued (node failure, pre-emption) goes on from its
# piece's last finished shard (--resume).
#SBATCH --job-name=pigeon-collect
#SBATCH --array=0-15
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=08:00:00
#SBATCH --requeue
#SBATCH --output=pigeon-collect-%A_%a.log
set -euo pipefail
PIGEON=${PIGEON:-pigeon}
RECIPE=${RECIPE:?set RECIPE to the recipe on the shared file system}
OUT=${OUT:?set OUT to the shared output directory}
K=${SLURM_ARRAY_TASK_COUNT:?submit this script as an array job (sbatch --array=0-K-1)}
I=${SLURM_ARRAY_TASK_ID:?submit this script as an array job}
exec "$PIGEON" collect \
  --recipe "$RECIPE" \
  --out "$OUT/pieces/$(printf 'piece-%05d-of-%05d' "$I" "$K")" \
  --shard-index "$I" \
  --shard-count "$K" \
  --resume \
  --threads "${SLURM_CPUS_PER_TASK:-1}" \
  --progress jsonl
