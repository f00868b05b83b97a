#!/usr/bin/env bash
# Throughput of the cluster path (bench/cluster.md): grid generation (`tmqa dataset`) and
# scoring (`tmqa score --manifest`, the default model) in one process, then the same
# sub-grid through deploy/slurm/annotate.sbatch on a single-node Slurm (scripts/slurm-cluster)
# as 1 and as 4 array tasks of 1 core each, timed from submission to the merged result and,
# from Slurm's records, the array's tasks alone. Prints a
# markdown table. Sources: two of ../shared's models by default, or NAME=PATH arguments.
#   bash bench/cluster_bench.sh
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$(pwd)"
tmqa="$repo/target/release/tmqa"
[ -x "$tmqa" ] || cargo build --release -p tmqa-cli
slurm_purpose="cluster bench"
# Each 1-CPU array task bound to its core, as a cluster's Slurm holds tasks to their CPUs:
# a task's threads (rayon, ONNX Runtime) then number its CPUs.
slurm_task_plugin=task/affinity
# shellcheck source=scripts/slurm-cluster
source scripts/slurm-cluster

if (($#)); then
  sources="$*"
else
  sources="cow=$(ls "$repo"/../shared/models/spot_cow/*.obj | head -1) nefertiti=$repo/../shared/models/nefertiti/model.obj"
fi
# 48 stimuli per source: enough per task that a task's fixed costs (two process starts, the
# model, the renderer, its references) do not hide the scaling
grid="--lod 1,4,7,10 --qp 7,9,11 --qt 8,10 --ts 512 --tq 90,50"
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

# When a job's tasks ran, from Slurm's records (1 s resolution): first start to last end.
span() {
  scontrol show job "$1" -o | grep -o 'StartTime=[0-9T:-]*\|EndTime=[0-9T:-]*' | cut -d= -f2 |
    while read -r t; do date -d "$t" +%s; done | sort -n | sed -n '1p;$p' | paste -sd' ' | awk '{print $2 - $1}'
}

declare -A wall array_s
for tasks in 1 4; do
  start=$(now)
  read -r array merge <<< "$(submit "tasks$tasks" "$tasks")"
  wait_merge "$merge"
  wall[$tasks]=$(calc "$(now) - $start")
  array_s[$tasks]=$(span "$array")
  cmp "$work/tasks$tasks/root/manifest_scores.csv" "$work/single/manifest_scores.csv"
done

rate() { calc "$1 / ($2)"; }
echo "sources: $sources; grid: $grid ($stimuli stimuli); $cores cores; $(sinfo -V)"
echo
echo "| what | wall s | stimuli/s | stimuli/s per core used |"
echo "|---|---|---|---|"
echo "| grid, one process ($cores cores) | $grid_s | $(rate "$stimuli" "$grid_s") | $(rate "$stimuli" "$grid_s * $cores") |"
echo "| scoring, one process ($cores cores) | $score_s | $(rate "$stimuli" "$score_s") | $(rate "$stimuli" "$score_s * $cores") |"
for tasks in 1 4; do
  used=$((tasks < cores ? tasks : cores))
  echo "| Slurm, $tasks task(s) of 1 core, submission to merged result | ${wall[$tasks]} | $(rate "$stimuli" "${wall[$tasks]}") | $(rate "$stimuli" "${wall[$tasks]} * $used") |"
  echo "| Slurm, $tasks task(s) of 1 core, the array's tasks alone | ${array_s[$tasks]} | $(rate "$stimuli" "${array_s[$tasks]}") | $(rate "$stimuli" "${array_s[$tasks]} * $used") |"
done
echo
echo "speed-up from 1 to 4 array tasks: $(calc "${wall[1]} / ${wall[4]}")x end to end, $(calc "${array_s[1]} / ${array_s[4]}")x for the tasks alone"
