#!/usr/bin/env bash
#SBATCH --job-name=tmqa-annotate
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --output=tmqa-annotate-%A_%a.out
# The paper's dataset annotation (section 4.1) as a Slurm array job: each array task makes
# its shard of the stimulus grid (`tmqa dataset`, the shard taken from SLURM_ARRAY_TASK_ID
# and SLURM_ARRAY_TASK_COUNT) and scores it (`tmqa score --manifest` on that shard's
# manifest); a merge job (`tmqa merge`) that depends on the whole array then writes one
# manifest.csv and one manifest_scores.csv, checking every stimulus is there exactly once.
# A requeued or preempted task resumes where it stopped.
#
# Run this file (do not sbatch it): it submits itself twice, the array and the merge.
#
#   TMQA_ROOT=/scratch/tmqa TMQA_SOURCES="bust=/data/bust.obj vase=/data/vase.glb" \
#   TMQA_TASKS=64 bash deploy/slurm/annotate.sbatch
#
# TMQA_ROOT     dataset root on a file system every node sees, with working flock(2)
#               (NFSv4, Lustre mounted -o flock, GPFS, BeeGFS) (required)
# TMQA_SOURCES  space-separated sources, NAME=PATH (required)
# TMQA_TASKS    array tasks (default 4); raise --cpus-per-task with SBATCH_CPUS_PER_TASK
# TMQA_GRID     `tmqa dataset` level options for a sub-grid (default: the paper's 6250 per source)
# TMQA_SCORE    extra `tmqa score` options (default: the default model, main view)
# TMQA          the tmqa executable (default: tmqa on PATH)
# Extra sbatch options for both jobs (partition, account, time) go in SBATCH_* variables.
set -euo pipefail
tmqa="${TMQA:-tmqa}"
: "${TMQA_ROOT:?set TMQA_ROOT to the dataset root}" "${TMQA_SOURCES:?set TMQA_SOURCES to NAME=PATH ...}"
read -r -a sources <<< "$TMQA_SOURCES"
read -r -a grid <<< "${TMQA_GRID:-}"
read -r -a score <<< "${TMQA_SCORE:-}"

case "${TMQA_STEP:-submit}" in
  submit)
    tasks="${TMQA_TASKS:-4}"
    script="$(readlink -f "$0")"
    array=$(sbatch --parsable --array="0-$((tasks - 1))" --export=ALL,TMQA_STEP=shard "$script")
    merge=$(sbatch --parsable --dependency="afterok:${array%%;*}" --kill-on-invalid-dep=no \
      --job-name=tmqa-merge --output=tmqa-merge-%j.out --export=ALL,TMQA_STEP=merge "$script")
    echo "array ${array%%;*} merge ${merge%%;*}"
    ;;
  shard)
    # The shard tmqa takes from the environment, named for the manifest it writes
    # (an array of one task makes the whole grid, manifest.csv).
    index=$((SLURM_ARRAY_TASK_ID - ${SLURM_ARRAY_TASK_MIN:-0}))
    count="$SLURM_ARRAY_TASK_COUNT"
    tag=""
    [ "$count" -eq 1 ] || tag="_shard${index}of${count}"
    "$tmqa" dataset "${sources[@]}" -o "$TMQA_ROOT" "${grid[@]}"
    # The shard's own manifest is scored whole: --shard 0/1 keeps the array's environment
    # from splitting it again.
    "$tmqa" score --manifest "$TMQA_ROOT/manifest${tag}.csv" --shard 0/1 "${score[@]}"
    ;;
  merge)
    "$tmqa" merge "$TMQA_ROOT"
    ;;
  *)
    echo "TMQA_STEP must be submit, shard or merge, not '$TMQA_STEP'" >&2
    exit 2
    ;;
esac
