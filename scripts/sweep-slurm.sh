#!/usr/bin/env bash
# A Slurm job array for any sweep config: task K of M runs shard K/M into OUT/shards/K (resumable:
# a requeued task skips its finished points); `scripts/sweep-slurm.sh --submit CONFIG OUT M` submits
# the array and a dependent job that merges the shards into OUT (report.md, results.csv, plots).
#
#   scripts/sweep-slurm.sh --submit configs/sweep-theorem2.toml out/theorem2 16
#
# or by hand:
#   jid=$(sbatch --parsable --array=1-16 scripts/sweep-slurm.sh configs/sweep-theorem2.toml out/theorem2)
#   sbatch --dependency=afterany:$jid --wrap "target/release/mfrl merge out/theorem2/shards/* --out out/theorem2"
#
# MFRL (default target/release/mfrl) is the binary; build it once before submitting.
#SBATCH --job-name=mfrl-sweep
#SBATCH --cpus-per-task=2
#SBATCH --time=02:00:00
#SBATCH --output=mfrl-sweep-%A_%a.log
set -euo pipefail
MFRL=${MFRL:-target/release/mfrl}
if [ "${1:-}" = "--submit" ]; then
  config=${2:?config}; out=${3:?output folder}; m=${4:?number of shards}
  jid=$(sbatch --parsable --array=1-"$m" "$0" "$config" "$out")
  sbatch --dependency=afterany:"$jid" --job-name=mfrl-merge \
    --wrap "$MFRL merge $out/shards/* --out $out"
  exit 0
fi
config=${1:?usage: sweep-slurm.sh CONFIG OUT (as an array task) or --submit CONFIG OUT M}
out=${2:?output folder}
# the array may start at 0 or 1: the shard is the task's position in the array
k=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-1} + 1))
m=${SLURM_ARRAY_TASK_COUNT:?run as a Slurm array task}
exec "$MFRL" sweep --config "$config" --out "$out/shards/$k" --shard "$k/$m"
