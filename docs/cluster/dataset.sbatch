#!/usr/bin/env bash
# Build an ssi-rom dataset on a Slurm cluster: one array task per shard.
#
#   sbatch --array=0-31 docs/cluster/dataset.sbatch            # 32 shards
#   sbatch --dependency=afterok:<jobid> --wrap \
#     'fom-sim dataset --merge --cases cases.toml --model model.toml --out "$DATASET"'
#
# Every task writes only its own case folders into the shared $DATASET folder; the last task
# to finish writes manifest.json (its content does not depend on which one). The --merge job
# is a cheap check that every file matches its hash and rewrites the same manifest; run it if
# a task failed and was resubmitted, or if the folders were copied from node-local disks.
# Resubmitting the array is safe: complete cases are skipped.
#SBATCH --job-name=ssi-rom-dataset
#SBATCH --cpus-per-task=4
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --output=logs/dataset-%A_%a.out
set -euo pipefail

: "${DATASET:=$PWD/dataset}"
: "${CASES:=cases.toml}"
: "${MODEL:=model.toml}"
: "${FOM_SIM:=fom-sim}"

# Slurm array indices are 0-based here, like --shard I/N.
N=${SLURM_ARRAY_TASK_COUNT:?submit as an array job (--array=0-N-1)}
I=${SLURM_ARRAY_TASK_ID:?}

exec "$FOM_SIM" dataset \
  --cases "$CASES" \
  --model "$MODEL" \
  --out "$DATASET" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" \
  --shard "$I/$N" \
  --quiet
