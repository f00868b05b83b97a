#!/usr/bin/env bash
# The real render pairs the panel metrics are checked on (bench/panel/*_compare.*): for each
# model under ../shared/models, six stimuli spread over the paper's distortion grid (paper
# section 3.3), each rendered with the reference's camera (650 x 550, the paper's conditions)
# beside the reference's own render.
#
#   bash bench/panel/make_pairs.sh [OUT_DIR]      # default /work/panel-pairs
#
# Writes OUT_DIR/pairs.csv (pair,model,stimulus,reference_png,distorted_png,reference_obj,
# distorted_obj; absolute paths) and OUT_DIR/READY when complete.
set -euo pipefail
repo="$(cd "$(dirname "$0")/../.." && pwd)"
shared="${TMQA_SHARED:-$repo/../shared}"
out="$(mkdir -p "${1:-/work/panel-pairs}" && cd "${1:-/work/panel-pairs}" && pwd)"
tmqa="${TMQA_BIN:-$repo/target/release/tmqa}"
[ -x "$tmqa" ] || cargo build --release -p tmqa-cli --manifest-path "$repo/Cargo.toml"
rm -f "$out/READY"
# (lod qp qt ts tq) per stimulus: mild to severe, every parameter moving.
grid=(
  "3 11 10 2048 90"
  "6 10 9 1440 75"
  "8 9 8 1024 50"
  "9 8 7 712 25"
  "10 7 6 512 10"
  "5 11 6 1024 90"
)
echo "pair,model,stimulus,reference_png,distorted_png,reference_obj,distorted_obj" > "$out/pairs.csv.tmp"
pair=0
for dir in "$shared"/models/*/; do
  model="$(basename "$dir")"
  source="$(ls "$dir"*.obj | head -n 1)"
  mkdir -p "$out/$model"
  [ -f "$out/$model/reference.png" ] || "$tmqa" render "$source" -o "$out/$model/reference.png" >/dev/null
  for g in "${grid[@]}"; do
    read -r lod qp qt ts tq <<<"$g"
    name="${model}_simpL${lod}_qp${qp}_qt${qt}_decompJPEG_${ts}x${ts}_Q${tq}"
    stim="$out/$model/$name"
    if [ ! -f "$stim.png" ]; then
      "$tmqa" distort "$source" --lod "$lod" --qp "$qp" --qt "$qt" --ts "$ts" --tq "$tq" \
        --name "$model" -o "$stim" >/dev/null
      "$tmqa" render "$(ls "$stim"/*.obj | head -n 1)" --reference "$source" -o "$stim.png" >/dev/null
    fi
    echo "$pair,$model,$name,$out/$model/reference.png,$stim.png,$source,$(ls "$stim"/*.obj | head -n 1)" >> "$out/pairs.csv.tmp"
    pair=$((pair + 1))
  done
done
mv "$out/pairs.csv.tmp" "$out/pairs.csv"
touch "$out/READY"
echo "$pair pairs in $out/pairs.csv"
