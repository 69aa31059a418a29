#!/usr/bin/env bash
# Submits a forcelab sweep to Slurm: an array job of N shards (sweep-array.sbatch), then the
# merge (sweep-merge.sbatch) with --dependency=afterok on the array, so that it runs once every
# shard has succeeded (and is cancelled if one fails: --kill-on-invalid-dep=yes).
#
#   scripts/slurm/submit-sweep.sh --scenario FILE --grid NAME=START:STOP:STEP [--grid ...] \
#     --shards N --out DIR [--cpus-per-task C] [--time HH:MM:SS] [--only LIST] \
#     [--forcelab BIN] [-- EXTRA SBATCH OPTIONS]
#
# Writes DIR/shard-I.csv, DIR/logs/shard-I.out, then DIR/sweep.csv and DIR/logs/merge.out.
# --only 3,7 re-submits those shards alone (after a failure) and a new merge. Paths are made
# absolute: the jobs run where the submission was made, on a file system every node shares.
# Prints "array_job=ID" and "merge_job=ID".
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
scenario="" shards="" out="" cpus=1 time_limit="" only="" forcelab="${FORCELAB:-}"
grids=() extra=()
die() { echo "submit-sweep: $*" >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario=${2:?--scenario needs a file}; shift 2 ;;
    --grid) grids+=(--grid "${2:?--grid needs NAME=START:STOP:STEP}"); shift 2 ;;
    --shards) shards=${2:?--shards needs a number}; shift 2 ;;
    --out) out=${2:?--out needs a folder}; shift 2 ;;
    --cpus-per-task) cpus=${2:?--cpus-per-task needs a number}; shift 2 ;;
    --time) time_limit=${2:?--time needs HH:MM:SS}; shift 2 ;;
    --only) only=${2:?--only needs a list of shards, e.g. 3,7}; shift 2 ;;
    --forcelab) forcelab=${2:?--forcelab needs the binary}; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    *) die "unknown option '$1' (see the comment at the top of $0)" ;;
  esac
done
[ -n "$scenario" ] || die "give --scenario FILE"
[ ${#grids[@]} -gt 0 ] || die "give at least one --grid NAME=START:STOP:STEP"
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || die "--shards: expected a positive number, got '$shards'"
[[ "$cpus" =~ ^[1-9][0-9]*$ ]] || die "--cpus-per-task: expected a positive number, got '$cpus'"
[ -n "$out" ] || die "give --out DIR"
[ -n "$forcelab" ] || forcelab="$(command -v forcelab || true)"
[ -x "$forcelab" ] || die "no forcelab binary: give --forcelab BIN (or put forcelab on PATH)"
command -v sbatch >/dev/null || die "sbatch not found: is this a Slurm login node?"
abs() { case "$1" in /*|builtin:*) echo "$1" ;; *) echo "$PWD/$1" ;; esac; }
scenario="$(abs "$scenario")" forcelab="$(abs "$forcelab")" out="$(abs "$out")"
[[ "$scenario" == builtin:* || -f "$scenario" ]] || die "--scenario: no file $scenario"
mkdir -p "$out/logs"
array="1-$shards"
if [ -n "$only" ]; then
  [[ "$only" =~ ^[0-9]+(,[0-9]+)*$ ]] || die "--only: expected shard numbers like 3,7, got '$only'"
  for s in ${only//,/ }; do
    [ "$s" -ge 1 ] && [ "$s" -le "$shards" ] || die "--only: shard $s is not in 1..$shards"
  done
  array="$only"
fi
limits=()
[ -z "$time_limit" ] || limits+=(--time "$time_limit")
array_job=$(sbatch --parsable --array="$array" --cpus-per-task="$cpus" "${limits[@]}" \
  --output="$out/logs/shard-%a.out" "${extra[@]}" \
  "$here/sweep-array.sbatch" "$shards" "$out" "$forcelab" "$scenario" "${grids[@]}")
array_job=${array_job%%;*}
merge_job=$(sbatch --parsable --dependency="afterok:$array_job" --kill-on-invalid-dep=yes \
  "${limits[@]}" --output="$out/logs/merge.out" "${extra[@]}" \
  "$here/sweep-merge.sbatch" "$shards" "$out" "$forcelab")
merge_job=${merge_job%%;*}
echo "array_job=$array_job"
echo "merge_job=$merge_job"
echo "submit-sweep: shards $array of $shards as job $array_job, merge as job $merge_job into $out/sweep.csv" >&2
