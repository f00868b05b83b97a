#!/usr/bin/env bash
# `tmqa rd` on the smithsonian scan (../shared, 100k faces, 2048 x 2048 JPEG texture): the
# built-in grid (simplification levels L1, L4, L7, L10 x Draco position bits 8, 11, 14, UVs
# at 10 bits, the texture at JPEG Q75) against gltfpack 1.3.0 (meshopt compression, -si
# 0.9/0.6/0.4/0.2 simplification x -vp 10/12/14 position bits, the original JPEG embedded),
# twelve stimuli each. Writes bench/rd/smithsonian_rd.{csv,png,json} and the
# check of its Bjontegaard delta against numpy/scipy (bench/rd/bd_reference.py), and prints
# how long it took.
# Usage: bench/rd/smithsonian.sh [source.obj]
set -euo pipefail
cd "$(dirname "$0")/../.."
repo="$PWD"
source="${1:-../shared/models/smithsonian_usnm1145291/model.obj}"
[ -f "$source" ] || { echo "skipped: $source is not there"; exit 0; }
source="$(realpath "$source")"
tools="$(bash scripts/gltf-tools)" || { echo "$tools"; exit 1; }
export PATH="$tools:$PATH" NODEVICE_SELECT=1
tmqa="$repo/${TMQA:-target/release/tmqa}"
python="${TMQA_VENV:-$HOME/$(cat scripts/venv-path)}/bin/python"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
export PYTHONWARNINGS=ignore  # the bjontegaard package warns where a BD is n/a
mkdir gltfpack
start=$(date +%s.%N)
for si in 0.9 0.6 0.4 0.2; do
  for vp in 10 12 14; do
    gltfpack -i "$source" -o "gltfpack/si${si}_vp${vp}.glb" -cc -si "$si" -vp "$vp" >/dev/null
  done
done
packed=$(date +%s.%N)
/usr/bin/time -f "tmqa rd: %e s wall, %M KB peak" "$tmqa" rd "$source" -o . \
  --grid draco --lod 1,4,7,10 --qp 8,11,14 --qt 10 --ts 2048 --tq 75 \
  --encoded gltfpack gltfpack/*.glb --bd draco,gltfpack --json >rd.json
"$tmqa" rd "$source" -o . --grid draco --lod 1,4,7,10 --qp 8,11,14 --qt 10 --ts 2048 --tq 75 \
  --encoded gltfpack gltfpack/*.glb --bd draco,gltfpack --bd-method pchip --json >rd_pchip.json
echo "gltfpack: $(echo "$packed - $start" | bc) s for 12 files"
cp rd.csv "$repo/bench/rd/smithsonian_rd.csv"
cp rd.png "$repo/bench/rd/smithsonian_rd.png"
cp rd.json "$repo/bench/rd/smithsonian_rd.json"
cp rd_pchip.json "$repo/bench/rd/smithsonian_rd_pchip.json"
{
  "$python" "$repo/bench/rd/bd_reference.py" rd.csv draco gltfpack rd.json
  "$python" "$repo/bench/rd/bd_reference.py" rd.csv draco gltfpack rd_pchip.json | grep "^tmqa rd"
} | tee "$repo/bench/rd/smithsonian_bd_check.txt"
