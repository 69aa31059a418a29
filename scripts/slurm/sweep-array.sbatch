#!/usr/bin/env bash
#SBATCH --job-name=forcelab-sweep
#SBATCH --requeue
#SBATCH --open-mode=append
# One shard of a forcelab sweep per array task (task I runs the grid points k with
# k mod N = I - 1). submit-sweep.sh submits it with --array, --cpus-per-task and --output; by
# hand:
#   sbatch --array=1-N --cpus-per-task=C --output=OUT/logs/shard-%a.out \
#     sweep-array.sbatch N OUT FORCELAB SCENARIO --grid NAME=START:STOP:STEP [--grid ...]
# The shard count N is an argument, not SLURM_ARRAY_TASK_COUNT: a shard re-submitted alone
# (--array=3) is still shard 3 of N. The shard's CSV is written under a temporary name and
# renamed when complete, so a requeued or preempted task overwrites its own output whole.
set -euo pipefail
if [ $# -lt 5 ]; then
  echo "usage: sweep-array.sbatch N OUT FORCELAB SCENARIO --grid NAME=START:STOP:STEP..." >&2
  exit 2
fi
shards=$1 out_dir=$2 forcelab=$3 scenario=$4
shift 4
shard=${SLURM_ARRAY_TASK_ID:?this script runs as a Slurm array task (sbatch --array=1-N)}
cpus=${SLURM_CPUS_PER_TASK:-1}
echo "forcelab sweep: shard $shard/$shards, job ${SLURM_JOB_ID:-?}, on $(hostname) with $cpus CPUs, attempt $((${SLURM_RESTART_COUNT:-0} + 1)), $(date -u +%FT%TZ)"
"$forcelab" sweep "$scenario" "$@" --jobs "$cpus" --shard "$shard/$shards" --out "$out_dir/shard-$shard.csv"
echo "forcelab sweep: shard $shard/$shards done, $(date -u +%FT%TZ)"
