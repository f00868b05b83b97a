#!/usr/bin/env bash
# Benchmark of `tmqa score` (issue 4's targets), on the shared smithsonian scan:
#  1. end to end against one distortion, split into load / render / patches / inference,
#     with ONNX Runtime and with tract (target: <= 1.0 s with ort on 2 cores);
#  2. inference throughput of the Rust ort path against onnxruntime-python on the same ONNX
#     graphs (target: ratio >= 0.95);
#  3. manifest scoring with and without reference caching (target: >= 1.7x): (a) the
#     manifest of a 250-stimulus `tmqa dataset` sub-grid of the scan, the workload --manifest
#     is for (stimuli simplified, quantized and compressed); (b) N stimuli cycling through five
#     full-resolution distortions, each as heavy to load and render as the reference itself,
#     the least favourable case for caching.
# Usage: bench/score_bench.sh [N_STIMULI=250]. Needs ../shared, a Python with onnxruntime
# (PYTHON, default the tmqa-dev venv) whose libonnxruntime.so is used unless ORT_DYLIB_PATH
# is set, and builds the release binary into $CARGO_TARGET_DIR (default target/).
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-250}
PYTHON=${PYTHON:-${TMQA_VENV:-$HOME/$(cat scripts/venv-path)}/bin/python}
TARGET=${CARGO_TARGET_DIR:-target}
SHARED=../shared
MODEL=smithsonian_usnm1145291
MODEL_DIR=crates/tmqa-metric/models/lpips-alex-v0.1

if [ -z "${ORT_DYLIB_PATH:-}" ]; then
  ORT_DYLIB_PATH=$("$PYTHON" -c 'import glob, os, onnxruntime; print(sorted(glob.glob(os.path.join(os.path.dirname(onnxruntime.__file__), "capi", "libonnxruntime.so*")))[0])')
  export ORT_DYLIB_PATH
fi
echo "onnxruntime library: $ORT_DYLIB_PATH; $(nproc) cores"

cargo build --release -q -p tmqa-cli
cargo build --release -q -p tmqa-metric --example inference_throughput
TMQA=$TARGET/release/tmqa
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

# A dataset layout holding the source and a few distortions: <root>/<model>/source/<model>.obj.
ROOT=$WORK/dataset
mkdir -p "$ROOT/$MODEL/source"
for f in "$SHARED/models/$MODEL"/*; do ln -s "$(realpath "$f")" "$ROOT/$MODEL/source/"; done
ln -s model.obj "$ROOT/$MODEL/source/$MODEL.obj"
REF=$ROOT/$MODEL/source/$MODEL.obj
DISTS=()
for qp in 7 8 9 10 11; do
  out=$ROOT/$MODEL/distortions/qp$qp
  "$TMQA" distort "$REF" --qp "$qp" --qt 8 --tq 50 -o "$out" > /dev/null
  DISTS+=("$(ls "$out"/*.obj)")
done

echo
echo "== 1. tmqa score end to end ($MODEL vs $(basename "${DISTS[1]}")), best of 3 =="
for backend in ort tract; do
  best=""
  for _ in 1 2 3; do
    start=$(date +%s.%N)
    json=$("$TMQA" score "$REF" "${DISTS[1]}" --json --backend "$backend")
    wall=$(echo "$(date +%s.%N) - $start" | bc)
    line=$(echo "$json" | "$PYTHON" -c "import json,sys; d=json.load(sys.stdin); t=d['timings']; print(f\"score {d['score']:.4f} ({d['patch_count']} patches, {d['backend']}): setup {t['setup_s']:.3f} s, load {t['load_s']:.3f} s, render {t['render_s']:.3f} s, patches {t['patches_s']:.3f} s, inference {t['inference_s']:.3f} s\")")
    if [ -z "$best" ] || [ "$(echo "$wall < $best" | bc)" = 1 ]; then best=$wall; best_line=$line; fi
  done
  printf '%-6s wall %.3f s; %s\n' "$backend" "$best" "$best_line"
done

echo
echo "== 2. inference throughput, 64 patch pairs (features of both + head), best of 3 rounds x 10 =="
# The two sides alternate, so that the machine's load drifts over both alike.
best_pairs() { "$PYTHON" -c "import json,sys; print(json.dumps(max((json.loads(l) for l in sys.stdin), key=lambda r: r['pairs_per_s'])))"; }
for _ in 1 2 3; do
  "$TARGET/release/examples/inference_throughput" ort 64 10 >> "$WORK/rust.jsonl"
  "$PYTHON" bench/ort_python_throughput.py "$MODEL_DIR" 64 10 >> "$WORK/python.jsonl"
done
rust=$(best_pairs < "$WORK/rust.jsonl")
python=$(best_pairs < "$WORK/python.jsonl")
tract=$("$TARGET/release/examples/inference_throughput" tract 64 5)
echo "$rust"; echo "$tract"; echo "$python"
"$PYTHON" -c "import json,sys; r,p=json.loads(sys.argv[1]),json.loads(sys.argv[2]); print(f\"ratio rust-ort / onnxruntime-python = {r['pairs_per_s']/p['pairs_per_s']:.3f}\")" "$rust" "$python"

# Scores a manifest with and without reference caching; prints both times and the ratio.
score_both_ways() {
  local manifest=$1 count=$2
  declare -A took
  for mode in cached uncached; do
    rm -f "$(dirname "$manifest")/manifest_scores.csv"
    flag=(); [ "$mode" = uncached ] && flag=(--no-reference-cache)
    start=$(date +%s.%N)
    "$TMQA" score --manifest "$manifest" --backend ort "${flag[@]}" > /dev/null
    took[$mode]=$(echo "$(date +%s.%N) - $start" | bc)
    printf '%-9s %.1f s (%.1f stimuli/s)\n' "$mode" "${took[$mode]}" "$(echo "$count / ${took[$mode]}" | bc -l)"
  done
  printf 'caching speed-up %.2fx\n' "$(echo "${took[uncached]} / ${took[cached]}" | bc -l)"
}

echo
echo "== 3a. manifest of a tmqa dataset sub-grid of $MODEL (L1..L10 x qp 7..11 x Q 90..10, qt 8, 1024 px: 250 stimuli), with and without reference caching =="
"$TMQA" dataset "$SHARED/models/$MODEL/model.obj" -o "$WORK/grid" --qt 8 --ts 1024 > /dev/null 2>&1
score_both_ways "$WORK/grid/manifest.csv" "$(($(wc -l < "$WORK/grid/manifest.csv") - 1))"

echo
echo "== 3b. manifest of $N stimuli of $MODEL cycling through the five full-resolution qp distortions above =="
MANIFEST=$ROOT/manifest.csv
echo "stimulus,model,lod,qp,qt,ts,tq,faces,vertices,mesh_bytes,texture_bytes,total_bytes,path" > "$MANIFEST"
for i in $(seq 0 $((N - 1))); do
  d=${DISTS[$((i % 5))]}
  echo "${MODEL}_bench$i,$MODEL,,,,,,,,,,,${d#"$ROOT"/}" >> "$MANIFEST"
done
score_both_ways "$MANIFEST" "$N"
