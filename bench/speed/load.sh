#!/usr/bin/env bash
# Issue 23, loading: `tmqa_mesh::load_mesh` of a 1M-face OBJ (10 shifted copies of the
# 100k-face smithsonian scan, bench/speed/make_big_obj.py) and of the scan itself, timed by
# two builds of crates/tmqa-mesh/examples/load_bench.rs (before / after) in the same run,
# interleaved; prints each median, the ratio and the digests of the loaded meshes (equal
# digests: the same mesh, bit for bit).
#
#   bash bench/speed/load.sh BEFORE_LOAD_BENCH AFTER_LOAD_BENCH [ROUNDS=3]
#
# Build each with `cargo build --release -p tmqa-mesh --example load_bench` in its checkout
# (its own CARGO_TARGET_DIR: two checkouts in one target folder share the library's build).
set -euo pipefail
cd "$(dirname "$0")/../.."
before=$(realpath "$1"); after=$(realpath "$2"); rounds=${3:-3}
scan=../shared/models/smithsonian_usnm1145291/model.obj
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 bench/speed/make_big_obj.py "$scan" "$work/big.obj" 10
echo "machine: $(nproc) cores, load average $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$before" "$after" "$rounds" "$work/big.obj" "$scan" <<'PY'
import json, statistics, subprocess, sys
before, after, rounds, big, scan = sys.argv[1:]
for label, path, runs in (("1M faces", big, 2), ("100k-face scan", scan, 5)):
    got = {"before": [], "after": []}
    digests = {}
    for _ in range(int(rounds)):
        for name, binary in (("before", before), ("after", after)):
            out = json.loads(subprocess.run([binary, path, str(runs)], check=True, capture_output=True, text=True).stdout)
            got[name].append(out["median_s"])
            digests[name] = (out["digest"], out["faces"], out["positions"], out["uvs"], out["normals"])
    b, a = statistics.median(got["before"]), statistics.median(got["after"])
    print(f"{label}: before {b:.3f} s, after {a:.3f} s, ratio {b / a:.2f}x; "
          f"digest before {digests['before'][0]}, after {digests['after'][0]} "
          f"({'same mesh' if digests['before'] == digests['after'] else 'DIFFERENT MESH'}; faces, positions, uvs, normals {digests['after'][1:]})")
PY
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
