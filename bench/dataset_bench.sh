#!/usr/bin/env bash
# The full 6250-HRC grid of the smithsonian scan (paper section 3.3): wall time, CPU time and
# disk use of `tmqa dataset`. Target: under 5 minutes on 2 cores.
#
#   bench/dataset_bench.sh [TMQA] [SOURCE] [OUT]
#
# TMQA defaults to target/release/tmqa (build it with cargo build --release -p tmqa-cli),
# SOURCE to ../shared/models/smithsonian_usnm1145291/model.obj, OUT to a fresh temporary
# folder (removed afterwards unless given). RAYON_NUM_THREADS sets the threads (default: all
# cores).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
tmqa="${1:-${CARGO_TARGET_DIR:-$here/../target}/release/tmqa}"
source="${2:-$here/../../shared/models/smithsonian_usnm1145291/model.obj}"
out="${3:-}"
keep=1
if [[ -z "$out" ]]; then
  out="$(mktemp -d)"
  keep=0
fi
[[ -x "$tmqa" ]] || { echo "no tmqa binary at $tmqa" >&2; exit 2; }
[[ -f "$source" ]] || { echo "no source mesh at $source" >&2; exit 2; }
echo "tmqa:    $tmqa"
echo "source:  $source"
echo "output:  $out"
echo "cores:   $(nproc), threads: ${RAYON_NUM_THREADS:-all}"
timing="$(mktemp)"
/usr/bin/time -f "%e %U %S %M" -o "$timing" "$tmqa" dataset "smithsonian=$source" -o "$out"
read -r wall user sys maxrss < "$timing"
rm -f "$timing"
stimuli=$(( $(wc -l < "$out/manifest.csv") - 1 ))
echo "stimuli: $stimuli (manifest $out/manifest.csv)"
echo "wall:    ${wall} s"
echo "CPU:     $(echo "$user + $sys" | bc) s (user ${user} s, system ${sys} s)"
echo "memory:  $(( maxrss / 1024 )) MiB peak"
# du counts each hard-linked file once: the real disk use.
echo "disk:    $(du -sh "$out" | cut -f1) ($(find "$out" -type f -links 1 | wc -l) single files, $(find "$out" -type f -name '*.obj' | wc -l) OBJ names)"
if [[ "$keep" == 0 ]]; then
  rm -rf "$out"
fi
