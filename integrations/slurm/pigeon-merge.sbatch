#!/bin/bash
# Join the pieces of integrations/slurm/pigeon-collect.sbatch into
# $OUT/corpus and validate it; submit with --dependency=afterok:<array job>.
# PIECES is the array's size (default 16, as in pigeon-collect.sbatch).
#SBATCH --job-name=pigeon-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=pigeon-merge-%j.log
set -euo pipefail
PIGEON=${PIGEON:-pigeon}
OUT=${OUT:?set OUT to the shared output directory}
PIECES=${PIECES:-16}
pieces=()
for ((i = 0; i < PIECES; i++)); do
  pieces+=("$OUT/pieces/$(printf 'piece-%05d-of-%05d' "$i" "$PIECES")")
done
rm -rf "$OUT/corpus.partial"
"$PIGEON" collect merge "${pieces[@]}" --out "$OUT/corpus.partial"
"$PIGEON" validate "$OUT/corpus.partial"
mv "$OUT/corpus.partial" "$OUT/corpus"
