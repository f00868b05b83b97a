#!/usr/bin/env bash
# Issue 23, "the fast path by default": what a fresh user gets from `tmqa score` (no Python
# environment, no ORT_DYLIB_PATH, an empty cache), before and after tmqa carried ONNX Runtime,
# against the fastest backend tmqa supports (ONNX Runtime from the project's environment),
# all in one run on the same machine.
#
#   bash bench/speed/fast_path.sh BEFORE_BIN AFTER_BIN [RUNS=5]
#
# Scores the 100k-face smithsonian scan (../shared) against a quantized, JPEG-compressed copy
# with the default model, RUNS times per case after one warm-up; prints each case's median
# and best wall time, the ratios, each case's backend and score (they must agree to 1e-5),
# and the cost of the first run's extraction.
set -euo pipefail
cd "$(dirname "$0")/../.."
before=$(realpath "$1"); after=$(realpath "$2"); runs=${3:-5}
venv="${TMQA_VENV:-$HOME/$(cat scripts/venv-path)}"
own_lib=$(ls "$venv"/lib/python3*/site-packages/onnxruntime/capi/libonnxruntime.so* | head -1)
ref=../shared/models/smithsonian_usnm1145291/model.obj
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export NODEVICE_SELECT=1
"$after" distort "$ref" --qp 9 --qt 8 --tq 50 -o "$work/dist" >/dev/null
dist=$(ls "$work"/dist/*.obj)
mkdir -p "$work/home"

# fresh BIN: as a user with nothing installed (the cache persists across runs, as it would).
fresh() { env -u VIRTUAL_ENV -u ORT_DYLIB_PATH -u XDG_CACHE_HOME HOME="$work/home" TMQA_VENV="$work/home/none" "$@"; }
own() { env ORT_DYLIB_PATH="$own_lib" "$@"; }

echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg); onnxruntime of the project's environment: $own_lib"
first_start=$(date +%s.%N)
fresh "$after" score --json "$ref" "$dist" >"$work/first.json" 2>"$work/first.err"
first_end=$(date +%s.%N)
echo "after, fresh user, first run (extracts the embedded library into the cache): $(python3 -c "print(f'{$first_end - $first_start:.2f}')") s"

python3 - "$work" "$runs" "$ref" "$dist" "$before" "$after" "$own_lib" <<'PY'
import json, os, statistics, subprocess, sys, time
work, runs, ref, dist, before, after, own_lib = sys.argv[1:]
runs = int(runs)
home = os.path.join(work, "home")
fresh = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "ORT_DYLIB_PATH", "XDG_CACHE_HOME")}
fresh.update(HOME=home, TMQA_VENV=os.path.join(home, "none"))
own = dict(os.environ, ORT_DYLIB_PATH=own_lib)
cases = [("before, fresh user", before, fresh), ("after, fresh user", after, fresh),
         ("fastest: onnxruntime of the environment", after, own)]
results = {}
for label, binary, env in cases:
    subprocess.run([binary, "score", "--json", ref, dist], env=env, check=True, capture_output=True)
for _ in range(runs):  # interleaved, so that the machine's load falls on every case alike
    for label, binary, env in cases:
        t = time.perf_counter()
        out = subprocess.run([binary, "score", "--json", ref, dist], env=env, check=True, capture_output=True)
        results.setdefault(label, []).append((time.perf_counter() - t, json.loads(out.stdout), out.stderr.decode()))
print(f"\n`tmqa score` of the 100k-face pair, {runs} runs each (wall seconds):")
print(f"| case | backend | median | best | score |\n|---|---|---|---|---|")
med = {}
for label, rs in results.items():
    times = [r[0] for r in rs]
    med[label] = statistics.median(times)
    j = rs[0][1]
    print(f"| {label} | {j['backend']} | {med[label]:.3f} | {min(times):.3f} | {j['score']:.7f} |")
b, a, f = (med[c[0]] for c in cases)
scores = [rs[0][1]["score"] for rs in results.values()]
print(f"\nratio before/after (fresh user): {b / a:.2f}x; after/fastest: {a / f:.3f} (target <= 1.10)")
print(f"largest score difference between the cases: {max(scores) - min(scores):.2e} (target <= 1e-5)")
notes = {rs[0][2].strip() for rs in results.values() if rs[0][2].strip()}
for n in notes:
    print(f"stderr: {n}")
PY
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
