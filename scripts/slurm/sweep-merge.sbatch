#!/usr/bin/env bash
#SBATCH --job-name=forcelab-merge
# Joins the shards of a forcelab sweep into OUT/sweep.csv. submit-sweep.sh submits it with
# --dependency=afterok on the array job; it can also be run by hand (bash sweep-merge.sbatch N
# OUT FORCELAB) to learn which shards are missing or failed: the merge names each one with
# its number and the end of its log (OUT/logs/shard-I.out).
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: sweep-merge.sbatch N OUT FORCELAB" >&2
  exit 2
fi
shards=$1 out_dir=$2 forcelab=$3
files=()
for i in $(seq 1 "$shards"); do
  [ -e "$out_dir/shard-$i.csv" ] && files+=("$out_dir/shard-$i.csv")
done
if [ ${#files[@]} -eq 0 ]; then
  echo "forcelab merge: none of the $shards shards wrote its results ($out_dir/shard-1.csv ... shard-$shards.csv); their logs are $out_dir/logs/shard-*.out" >&2
  exit 1
fi
"$forcelab" sweep merge "$out_dir/sweep.csv" "${files[@]}" --shards "$shards" --log "$out_dir/logs/shard-%a.out"
