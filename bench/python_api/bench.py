"""Scoring 100 stimuli of one source three ways, in one run on one machine:

1. from Python, one `tmqa.Metric` and `score_many` (the reference rendered once);
2. `tmqa score --manifest` on the same stimuli (the CLI's batch route, reference cached);
3. one `tmqa score REF DIST --json` process per pair (what a Python caller did before the
   wheel: process start, model load and the reference's render every time).

Prints each route's wall time, the ratios to the manifest route, and the largest score
difference between the Python and manifest results. The stimuli are a 100-stimulus sub-grid of
the built-in pebble (`tmqa dataset`; no data needed), or of --source.

    python bench/python_api/bench.py [--source MESH] [--per-pair N] [--bin PATH]

--per-pair times N of the per-process pairs (default: all 100) and scales to 100.
Needs the tmqa wheel installed (scripts/test builds one; or `maturin develop -m
crates/tmqa-py/Cargo.toml --release`) and the tmqa executable (default target/release/tmqa).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import tmqa

REPO = Path(__file__).resolve().parents[2]
# 5 x 5 x 1 x 2 x 2 = 100 stimuli (flags of `tmqa dataset`).
GRID = ["--lod", "1,3,5,7,9", "--qp", "7,8,9,10,11", "--qt", "10", "--ts", "512,256", "--tq", "75,25"]


def run(cmd: list[str]) -> str:
    out = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "NODEVICE_SELECT": "1"})
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: exit {out.returncode}\n{out.stderr}")
    return out.stdout


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--source", default="builtin:pebble")
    parser.add_argument("--per-pair", type=int, default=100)
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    parser.add_argument("--bin", type=Path, default=target / "release" / "tmqa")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="tmqa-python-api-"))
    root = tmp / "dataset"
    run([str(args.bin), "dataset", args.source, "-o", str(root), *GRID])
    manifest = root / "manifest.csv"
    with manifest.open() as f:
        rows = list(csv.DictReader(f))
    model = rows[0]["model"]
    reference = root / model / "source" / f"{model}.obj"
    stimuli = [root / r["path"] for r in rows]
    print(f"{len(stimuli)} stimuli of {args.source}; reference {reference}")

    start = time.perf_counter()
    metric = tmqa.Metric()
    scores = metric.score_many(reference, stimuli)
    python_s = time.perf_counter() - start
    print(f"python   Metric + score_many: {python_s:7.2f} s  ({metric.model['name']} on {metric.backend})")

    start = time.perf_counter()
    run([str(args.bin), "score", "--manifest", str(manifest)])
    manifest_s = time.perf_counter() - start
    print(f"cli      tmqa score --manifest: {manifest_s:7.2f} s")
    with (root / "manifest_scores.csv").open() as f:
        cli_scores = {r["stimulus"]: float(r["score"]) for r in csv.DictReader(f)}
    worst = max(abs(s.score - cli_scores[r["stimulus"]]) for s, r in zip(scores, rows))
    # The scores table keeps 6 decimals.
    print(f"         largest |python - manifest| score difference: {worst:.2e} (table rounds to 1e-6)")

    n = min(args.per_pair, len(stimuli))
    start = time.perf_counter()
    for stimulus in stimuli[:n]:
        json.loads(run([str(args.bin), "score", str(reference), str(stimulus), "--json"]))
    per_pair_s = (time.perf_counter() - start) * len(stimuli) / n
    scaled = "" if n == len(stimuli) else f" (measured on {n}, scaled to {len(stimuli)})"
    print(f"cli      one process per pair: {per_pair_s:7.2f} s{scaled}")

    print(f"ratio    python / manifest = {python_s / manifest_s:.3f} (target: <= 1.10)")
    print(f"ratio    per-pair / python = {per_pair_s / python_s:.2f}")


if __name__ == "__main__":
    main()
