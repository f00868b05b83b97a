#!/usr/bin/env bash
# Throughput of the cluster path (bench/cluster.md): grid generation (`tmqa dataset`) and
# scoring (`tmqa score --manifest`, the default model) in one process, then the same
# sub-grid through deploy/slurm/annotate.sbatch on a single-node Slurm (scripts/slurm-cluster)
# as 1 and as 4 array tasks, each timed from submission to the merged result. Prints a
# markdown table. Sources: two of ../shared's models by default, or NAME=PATH arguments.
#   bash bench/cluster_bench.sh
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$(pwd)"
tmqa="$repo/target/release/tmqa"
[ -x "$tmqa" ] || cargo build --release -p tmqa-cli
slurm_purpose="cluster bench"
# shellcheck source=scripts/slurm-cluster
source scripts/slurm-cluster

if (($#)); then
  sources="$*"
else
  sources="cow=$(ls "$repo"/../shared/models/spot_cow/*.obj | head -1) nefertiti=$repo/../shared/models/nefertiti/model.obj"
fi
grid="--lod 1,5,10 --qp 7,11 --qt 10 --ts 512 --tq 90,50"
score=""
read -r -a source_list <<< "$sources"
read -r -a grid_list <<< "$grid"
cores="$(nproc)"
now() { date +%s.%N; }
calc() { awk "BEGIN { printf \"%.2f\", $1 }"; }

start=$(now)
"$tmqa" dataset "${source_list[@]}" -o "$work/single" "${grid_list[@]}" 2>/dev/null
grid_s=$(calc "$(now) - $start")
stimuli=$(($(wc -l < "$work/single/manifest.csv") - 1))
start=$(now)
"$tmqa" score --manifest "$work/single/manifest.csv" >/dev/null 2>&1
score_s=$(calc "$(now) - $start")

declare -A wall
for tasks in 1 4; do
  start=$(now)
  read -r array merge <<< "$(submit "tasks$tasks" "$tasks")"
  wait_merge "$merge"
  wall[$tasks]=$(calc "$(now) - $start")
  cmp "$work/tasks$tasks/root/manifest_scores.csv" "$work/single/manifest_scores.csv"
done

rate() { calc "$1 / ($2)"; }
echo "sources: $sources; grid: $grid ($stimuli stimuli); $cores cores; $(sinfo -V)"
echo
echo "| what | wall s | stimuli/s | stimuli/s per core |"
echo "|---|---|---|---|"
echo "| grid, one process | $grid_s | $(rate "$stimuli" "$grid_s") | $(rate "$stimuli" "$grid_s * $cores") |"
echo "| scoring, one process | $score_s | $(rate "$stimuli" "$score_s") | $(rate "$stimuli" "$score_s * $cores") |"
for tasks in 1 4; do
  echo "| Slurm, $tasks array task(s): grid + scoring + merge | ${wall[$tasks]} | $(rate "$stimuli" "${wall[$tasks]}") | $(rate "$stimuli" "${wall[$tasks]} * $cores") |"
done
echo
echo "speed-up from 1 to 4 array tasks: $(calc "${wall[1]} / ${wall[4]}")x"
