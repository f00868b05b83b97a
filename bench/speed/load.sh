#!/usr/bin/env bash
# Issue 23, loading: `tmqa_mesh::load_mesh` of 1M-face files (10 shifted copies of the
# 100k-face smithsonian scan: the OBJ of bench/speed/make_big_obj.py, the plain GLB of
# bench/speed/make_big_glb.py, and the Draco GLB stimulus `tmqa distort --format glb` writes
# of that OBJ) and of the scan itself, timed by two builds of
# crates/tmqa-mesh/examples/load_bench.rs (before / after) in the same run, interleaved;
# prints each median, the ratio, the CPU time per load and the digests of the loaded meshes
# (equal digests: the same mesh, bit for bit), and the load average before and after.
#
#   bash bench/speed/load.sh BEFORE_LOAD_BENCH AFTER_LOAD_BENCH [ROUNDS=3] [TMQA]
#
# Build each with `cargo build --release -p tmqa-mesh --features draco --example load_bench`
# in its checkout (its own CARGO_TARGET_DIR: two checkouts in one target folder share the
# library's build). TMQA is a tmqa executable that writes the Draco GLB; without it that file
# is left out.
set -euo pipefail
cd "$(dirname "$0")/../.."
before=$(realpath "$1"); after=$(realpath "$2"); rounds=${3:-3}; tmqa=${4:-}
scan=../shared/models/smithsonian_usnm1145291/model.obj
python=${TMQA_VENV:-$HOME/$(cat scripts/venv-path)}/bin/python
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 bench/speed/make_big_obj.py "$scan" "$work/big.obj" 10
"$python" bench/speed/make_big_glb.py "$scan" "$work/big.glb" 10
files=("1M-face OBJ" "$work/big.obj" 2 "1M-face GLB" "$work/big.glb" 2)
if [ -n "$tmqa" ]; then
  "$tmqa" distort "$work/big.obj" --format glb -o "$work/draco" >/dev/null
  files+=("1M-face Draco GLB" "$work/draco/big.glb" 2)
fi
files+=("100k-face OBJ scan" "$scan" 5)
echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$before" "$after" "$rounds" "${files[@]}" <<'PY'
import json, resource, statistics, subprocess, sys
before, after, rounds, *files = sys.argv[1:]

def cpu_s():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime

for label, path, runs in zip(files[0::3], files[1::3], files[2::3]):
    got = {"before": [], "after": []}
    # CPU seconds (user + sys, every thread) per load, the process's start and digest included:
    # steadier than wall time on a shared machine.
    cpu = {"before": [], "after": []}
    digests = {}
    for _ in range(int(rounds)):
        for name, binary in (("before", before), ("after", after)):
            start = cpu_s()
            out = json.loads(subprocess.run([binary, path, runs], check=True, capture_output=True, text=True).stdout)
            cpu[name].append((cpu_s() - start) / int(runs))
            got[name].append(out["median_s"])
            digests[name] = (out["digest"], out["faces"], out["positions"], out["uvs"], out["normals"])
    b, a = statistics.median(got["before"]), statistics.median(got["after"])
    cb, ca = statistics.median(cpu["before"]), statistics.median(cpu["after"])
    print(f"{label}: before {b:.3f} s, after {a:.3f} s, ratio {b / a:.2f}x (best {min(got['before']):.3f} / {min(got['after']):.3f} s; "
          f"CPU per load {cb:.3f} / {ca:.3f} s); "
          f"digest before {digests['before'][0]}, after {digests['after'][0]} "
          f"({'same mesh' if digests['before'] == digests['after'] else 'DIFFERENT MESH'}; faces, positions, uvs, normals {digests['after'][1:]})")
PY
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
