#!/usr/bin/env bash
# Issue 16's table: a model through the glTF pipelines asset engineers use (gltfpack 1.3.0,
# gltf-transform 4.5.1), each output scored by `tmqa score original.glb output.glb`, and
# the score of the tools' own decoded copy, which must be the same: `gltf-transform
# dequantize` for quantized or meshopt/Draco-compressed geometry, `gltf-transform png
# --formats webp` (libwebp's decoding) for WebP textures. Prints a markdown table.
# Usage: bench/gltf_pipelines.sh [model.glb] (default: ../shared's Nefertiti).
set -uo pipefail
cd "$(dirname "$0")/.."
input="${1:-../shared/models/nefertiti/gltf/Nefertiti.glb}"
tools="$(bash scripts/gltf-tools)" || { echo "$tools"; exit 1; }
export PATH="$tools:$PATH" NODEVICE_SELECT=1
tmqa="${TMQA:-target/release/tmqa}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp "$input" "$work/in.glb"
cd "$work"
score() { # prints "score / MOS", or the error's last line
  local out
  if out="$("$OLDPWD/$tmqa" score --json in.glb "$1" 2>err.txt)"; then
    python3 -c "import json,sys; r=json.load(sys.stdin); print('%.6f / MOS %.2f' % (r['score'], r['mos']))" <<<"$out"
  else
    tail -1 err.txt
  fi
}
row() { # name, output file, how the tools decode it (dequantize, png or -), then the command
  local name="$1" file="$2" decode="$3"
  shift 3
  if ! "$@" >/dev/null 2>tool.txt; then
    echo "| \`$name\` | (the tool failed: $(tail -1 tool.txt)) | | |"
    return
  fi
  local decoded=""
  case "$decode" in
    dequantize) gltf-transform dequantize "$file" "dq_$file" >/dev/null 2>&1 && decoded="$(score "dq_$file")" ;;
    png) gltf-transform png --formats webp "$file" "dq_$file" >/dev/null 2>&1 && decoded="$(score "dq_$file")" ;;
  esac
  echo "| \`$name\` | $(stat -c %s "$file") | $(score "$file") | $decoded |"
}
echo "| pipeline output | bytes | \`tmqa score original.glb output.glb\` (score / predicted MOS) | same for the tools' decoded copy |"
echo "|---|---|---|---|"
echo "| (original) | $(stat -c %s in.glb) | | |"
row "gltfpack -si 0.3" q.glb dequantize gltfpack -i in.glb -o q.glb -si 0.3
row "gltfpack -si 0.3 -cc" cc.glb dequantize gltfpack -i in.glb -o cc.glb -si 0.3 -cc
# gltf-transform 4.5.1 cannot read KHR_meshopt_compression: no decoded copy.
row "gltfpack -si 0.3 -cc -ce khr" khr.glb - gltfpack -i in.glb -o khr.glb -si 0.3 -cc -ce khr
row "gltf-transform meshopt" mo.glb dequantize gltf-transform meshopt in.glb mo.glb
row "gltf-transform webp" webp.glb png gltf-transform webp in.glb webp.glb
row "gltfpack -si 0.3, then gltf-transform dequantize" q_dq.glb - gltf-transform dequantize q.glb q_dq.glb
row "gltf-transform draco" draco.glb dequantize gltf-transform draco in.glb draco.glb
row "gltf-transform resize --width 256 --height 256" resize.glb - gltf-transform resize --width 256 --height 256 in.glb resize.glb
