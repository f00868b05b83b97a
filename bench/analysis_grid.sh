#!/usr/bin/env bash
# The pseudo-MOS side of docs/analysis.md (paper section 6 on tmqa's own annotation): a
# sub-grid of a few ../shared models made by `tmqa dataset`, scored by tmqa's default model
# (`tmqa score --manifest`, main view), characterised (`tmqa characterize`, on the dataset's
# sources, so that each row's mesh stem is the model name) and analysed (`tmqa analyze`).
#
#   bench/analysis_grid.sh [OUT] [TMQA]
#
# OUT defaults to /tmp/tmqa-analysis-grid (kept: the stimuli take a few hundred MB), TMQA to
# target/release/tmqa. The grid: every LoD (10) and qp (5), qt 6, 8 and 10, T_S 2048 and 512,
# T_Q 90 and 10: 600 stimuli per source, 4800 for the eight default sources (about 25 minutes
# of 2 busy cores at 3-7 stimuli per second). MODELS (space-separated folders of
# ../shared/models) overrides the sources. Each step is skipped when its output exists, so a stopped run resumes
# (`tmqa score --manifest` resumes by itself).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-/tmp/tmqa-analysis-grid}"
tmqa="${2:-${CARGO_TARGET_DIR:-$here/../target}/release/tmqa}"
shared="$here/../../shared/models"
models=(${MODELS:-spot_cow inciprocal_steampunk_rabbit nefertiti kemps_ridley_turtle khronos_avocado fuze_bottle ycb_banana khronos_damagedhelmet})
[[ -x "$tmqa" ]] || { echo "no tmqa binary at $tmqa" >&2; exit 2; }
mkdir -p "$out"
sources=()
for m in "${models[@]}"; do
  obj="$(ls "$shared/$m"/*.obj | head -1)"
  sources+=("$m=$obj")
done
timed() { /usr/bin/time -f "  %e s wall, %U s user, %S s system, %M KiB peak" "$@"; }
if [[ ! -f "$out/grid/manifest.csv" ]]; then
  echo "== dataset: ${models[*]}"
  timed "$tmqa" dataset "${sources[@]}" -o "$out/grid" --qt 6,8,10 --ts 2048,512 --tq 90,10
fi
echo "== score (tmqa's default model, main view)"
timed "$tmqa" score --manifest "$out/grid/manifest.csv"
if [[ ! -f "$out/characterize.csv" ]]; then
  echo "== characterize"
  srcs=()
  for m in "${models[@]}"; do srcs+=("$out/grid/$m/source/$m.obj"); done
  timed "$tmqa" characterize "${srcs[@]}" > "$out/characterize.csv.part"
  mv "$out/characterize.csv.part" "$out/characterize.csv"
fi
echo "== analyze"
timed "$tmqa" analyze "$out/grid/manifest_scores.csv" --characterize "$out/characterize.csv" \
  -o "$out/report"
timed "$tmqa" analyze "$out/grid/manifest_scores.csv" --characterize "$out/characterize.csv" \
  --source-factor -o "$out/report_source_factor"
echo "report: $out/report/report.md"
