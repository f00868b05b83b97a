#!/usr/bin/env bash
# tmqa target against an exhaustive search (issue 27): on three real models of ../shared/models,
# gltfpack's whole 320-setting grid (-si 10 levels x -vp 8 x -vt 4, -cc) is scored once
# (tmqa target --exhaustive), then tmqa target searches it for MOS 4.0, 4.5 and 4.8 (margin
# 0.1, the default; and 4.8 with --margin 0, since no gltfpack setting reaches 4.9);
# summarise.py puts both side by side in results_table.md.
# Usage: bash bench/target/run.sh [OUT_DIR]   (TMQA=path/to/tmqa to use another binary)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$here/../.."
out="${1:-$here/out}"
tmqa="${TMQA:-$root/target/release/tmqa}"
models="${MODELS:-spot_cow/cow.obj fuze_bottle/fuze.obj nefertiti/model.obj}"
bash "$root/scripts/gltf-tools" >/dev/null
mkdir -p "$out"
for m in $models; do
  src="$root/../shared/models/$m"
  name="$(dirname "$m")"
  if [ ! -s "$out/${name}_grid.csv" ]; then
    "$tmqa" target "$src" --encoder gltfpack --mos 4.0 --exhaustive "$out/${name}_grid.csv" \
      -o "$out/${name}_exhaustive.glb" --json >"$out/${name}_exhaustive.json"
  fi
  for t in 4.0 4.5 4.8 4.8:0; do
    mos="${t%%:*}" margin=() tag="$t"
    if [ "$t" != "$mos" ]; then margin=(--margin "${t#*:}") tag="${mos}_margin${t#*:}"; fi
    # Exit 5 (no setting meets the target) is a result, not a failure of the bench.
    "$tmqa" target "$src" --encoder gltfpack --mos "$mos" "${margin[@]}" -o "$out/${name}_mos$tag.glb" \
      --json >"$out/${name}_mos$tag.json" || [ $? -eq 5 ]
  done
done
python3 "$here/summarise.py" "$out" >"$here/results_table.md"
cat "$here/results_table.md"
