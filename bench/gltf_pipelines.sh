#!/usr/bin/env bash
# Issue 16's table: a model through the glTF pipelines asset engineers use (gltfpack 1.3.0,
# gltf-transform 4.5.1), each output scored by `tmqa score original.glb output.glb`, and for
# the compressed outputs the score of the tools' own decoded copy (gltf-transform
# dequantize), which must be the same. Prints a markdown table.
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
row() { # name, output file, then the command that makes it
  local name="$1" file="$2"
  shift 2
  if ! "$@" >/dev/null 2>tool.txt; then
    echo "| \`$name\` | (the tool failed: $(tail -1 tool.txt)) | |"
    return
  fi
  local decoded=""
  if gltf-transform dequantize "$file" "dq_$file" >/dev/null 2>&1 && ! cmp -s "$file" "dq_$file"; then
    decoded="$(score "dq_$file")"
  fi
  echo "| \`$name\` | $(score "$file") | $decoded |"
}
echo "| pipeline output | \`tmqa score original.glb output.glb\` (score / predicted MOS) | same for \`gltf-transform dequantize output.glb\` |"
echo "|---|---|---|"
row "gltfpack -si 0.3" q.glb gltfpack -i in.glb -o q.glb -si 0.3
row "gltfpack -si 0.3 -cc" cc.glb gltfpack -i in.glb -o cc.glb -si 0.3 -cc
row "gltfpack -si 0.3 -cc -ce khr" khr.glb gltfpack -i in.glb -o khr.glb -si 0.3 -cc -ce khr
row "gltf-transform meshopt" mo.glb gltf-transform meshopt in.glb mo.glb
row "gltf-transform webp" webp.glb gltf-transform webp in.glb webp.glb
row "gltfpack -si 0.3, then gltf-transform dequantize" q_dq.glb gltf-transform dequantize q.glb q_dq.glb
row "gltf-transform draco" draco.glb gltf-transform draco in.glb draco.glb
row "gltf-transform resize --width 256 --height 256" resize.glb gltf-transform resize --width 256 --height 256 in.glb resize.glb
