#!/usr/bin/env bash
# Issue 23, "a 1M-face pair <= 1.5 s": `tmqa score REF DIST` end to end as a fresh user runs it
# (HOME an empty folder: the embedded ONNX Runtime), BEFORE_BIN against AFTER_BIN, interleaved,
# on the 100k-face smithsonian scan (../shared) and on two denser copies of it that bracket a
# million faces (bench/speed/make_dense_obj.py: every triangle cut 3 x 3 = 900k faces, and
# 4 x 4 = 1.6M), each against its `--qp 9 --qt 8 --tq 50` stimulus. Prints per pair and binary
# the median and best wall time, the median CPU time (user + sys, every thread: steadier than
# wall time on a shared machine), the phases of the median run (`--json`: setup, the longer
# load, render, inference) and the score (the two binaries' must agree), and the machine's
# numpy sgemm rate at the start.
#
#   bash bench/speed/pair.sh BEFORE_BIN AFTER_BIN [RUNS=5]
set -euo pipefail
cd "$(dirname "$0")/../.."
before=$(realpath "$1"); after=$(realpath "$2"); runs=${3:-5}
python=${TMQA_VENV:-$HOME/$(cat scripts/venv-path)}/bin/python
scan=../shared/models/smithsonian_usnm1145291/model.obj
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export NODEVICE_SELECT=1
echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg); numpy sgemm 2048^3: $("$python" -c "
import numpy as np, time
a = np.random.rand(2048, 2048).astype(np.float32)
best = 0
for _ in range(4):
    t = time.perf_counter(); a @ a; best = max(best, 2 * 2048**3 / (time.perf_counter() - t) / 1e9)
print(f'{best:.1f}')") GFLOP/s"
pairs=("100k" "$scan")
for n in 3 4; do
  mkdir -p "$work/dense$n"
  python3 bench/speed/make_dense_obj.py "$scan" "$work/dense$n/dense.obj" "$n" >/dev/null
  pairs+=("$((n * n))00k" "$work/dense$n/dense.obj")
done
args=()
for ((i = 0; i < ${#pairs[@]}; i += 2)); do
  label=${pairs[i]}; ref=${pairs[i + 1]}
  "$after" distort "$ref" --qp 9 --qt 8 --tq 50 -o "$work/dist-$label" >/dev/null
  args+=("$label" "$ref" "$(ls "$work/dist-$label"/*.obj)")
done
mkdir -p "$work/home"
python3 - "$work/home" "$runs" "$before" "$after" "${args[@]}" <<'PY'
import json, os, resource, statistics, subprocess, sys, time
home, runs, before, after, *pairs = sys.argv[1:]
env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "ORT_DYLIB_PATH", "XDG_CACHE_HOME")}
env.update(HOME=home, TMQA_VENV=os.path.join(home, "none"))

def cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime

bins = {"before": before, "after": after}
for name, binary in bins.items():  # the first run of each extracts the embedded library
    subprocess.run([binary, "score", "--json", pairs[1], pairs[2]], env=env, check=True, capture_output=True)
print("| pair | binary | wall median s | best s | CPU median s | setup / load / render / inference s (median run) | score |")
print("|---|---|---|---|---|---|---|")
for label, ref, dist in zip(pairs[0::3], pairs[1::3], pairs[2::3]):
    got = {name: [] for name in bins}
    for _ in range(int(runs)):
        for name, binary in bins.items():  # interleaved: the machine's load falls on both alike
            c, t = cpu(), time.perf_counter()
            out = subprocess.run([binary, "score", "--json", ref, dist], env=env, check=True, capture_output=True)
            got[name].append((time.perf_counter() - t, cpu() - c, json.loads(out.stdout)))
    medians = {}
    for name, rs in got.items():
        rs.sort(key=lambda r: r[0])
        wall, _, j = rs[len(rs) // 2]
        medians[name] = wall
        t = j["timings"]
        phases = " / ".join(f"{t[k]:.3f}" for k in ("setup_s", "load_s", "render_s", "inference_s"))
        print(f"| {label} | {name} | {wall:.3f} | {rs[0][0]:.3f} | {statistics.median(r[1] for r in rs):.3f} | {phases} | {j['score']:.7f} |")
    scores = {r[2]["score"] for rs in got.values() for r in rs}
    print(f"| {label} | ratio before / after | {medians['before'] / medians['after']:.2f}x | | | | {'same score' if len(scores) == 1 else 'SCORES DIFFER: ' + str(sorted(scores))} |")
PY
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
