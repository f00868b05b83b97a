"""tmqa's GMSD / VIFp (crates/tmqa-metric) against PyPI's piq 0.8.0 on real render pairs.

Dev-only. piq runs in float64 for the agreement (the measure itself, not float32 rounding)
and in float32, its usual dtype, for a second row; the times are piq's own call on one
pair (tensors already built, one CPU thread each side: RAYON_NUM_THREADS=1 and
torch.set_num_threads(1)), ours from the panel_pairs example.

    PYTHONPATH=/tmp/piq-lib ~/.venvs/tmqa/bin/python bench/panel/piq_compare.py \\
        gmsd [--pairs /work/panel-pairs/pairs.csv] [-n 50] [--golden]

piq is installed outside the repo, without touching the venv:
    pip install --no-deps --target /tmp/piq-lib piq==0.8.0 torchvision==0.29.2
(torchvision only because piq imports it; it must match the venv's torch).
--golden rewrites crates/tmqa-metric/tests/golden/<metric>.json from piq (float64) on the
golden pairs of iCID (tests/golden/icid_*_{ref,dist}.png).
"""

import argparse
import csv
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import piq
import torch
from PIL import Image

REPO = Path(__file__).resolve().parents[2]
GOLDEN = REPO / "crates/tmqa-metric/tests/golden"


def piq_call(metric, ref, dist):
    """piq's function with its defaults, images as N x 3 x H x W in [0, 255]."""
    if metric == "gmsd":
        return piq.gmsd(ref, dist, data_range=255.0)
    if metric == "vif":
        # piq.vif_p(x, y): x is the distorted image, y the reference.
        return piq.vif_p(dist, ref, data_range=255.0)
    raise SystemExit(f"unknown metric {metric}")


def tensor(path, dtype):
    a = np.asarray(Image.open(path).convert("RGB"), dtype=np.float64)
    return torch.from_numpy(a).permute(2, 0, 1)[None].to(dtype)


def spread(rows, n):
    n = min(n, len(rows))
    return [rows[i * len(rows) // n] for i in range(n)]


def ours(metric, listing):
    exe = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / "release/examples/panel_pairs"
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "tmqa-metric", "--example", "panel_pairs"],
        cwd=REPO,
        check=True,
    )
    out = subprocess.run(
        [str(exe), metric, str(listing)],
        check=True,
        capture_output=True,
        text=True,
        env={**os.environ, "RAYON_NUM_THREADS": "1"},
    ).stdout
    return {r["pair"]: (float(r["value"]), float(r["seconds"])) for r in csv.DictReader(out.splitlines())}


def compare(metric, pairs, n, out_dir):
    rows = spread(list(csv.DictReader(open(pairs))), n)
    out_dir.mkdir(parents=True, exist_ok=True)
    listing = out_dir / f"{metric}_list.csv"
    with open(listing, "w") as f:
        f.write("pair,reference_png,distorted_png\n")
        for r in rows:
            f.write(f"{r['pair']},{r['reference_png']},{r['distorted_png']}\n")
    mine = ours(metric, listing)
    torch.set_num_threads(1)
    results = {}
    for dtype in (torch.float64, torch.float32):
        vals, secs = {}, []
        for r in rows:
            ref, dist = tensor(r["reference_png"], dtype), tensor(r["distorted_png"], dtype)
            start = time.perf_counter()
            vals[r["pair"]] = float(piq_call(metric, ref, dist))
            secs.append(time.perf_counter() - start)
        results[dtype] = (vals, statistics.mean(secs))
    with open(out_dir / f"{metric}_values.csv", "w") as f:
        f.write("pair,ours,piq_float64,piq_float32\n")
        for p in mine:
            f.write(f"{p},{mine[p][0]!r},{results[torch.float64][0][p]!r},{results[torch.float32][0][p]!r}\n")
    t_ours = statistics.mean(s for _, s in mine.values())
    print(f"{'reference':<22} {'pairs':>5} {'max rel diff':>12} {'median rel':>10} {'ours s/pair':>11} {'piq s/pair':>10}")
    for dtype, label in ((torch.float64, "piq 0.8.0, float64"), (torch.float32, "piq 0.8.0, float32")):
        vals, t_ref = results[dtype]
        rel = [abs(mine[p][0] - v) / abs(v) for p, v in vals.items()]
        print(f"{label:<22} {len(rel):>5} {max(rel):>12.2e} {statistics.median(rel):>10.2e} {t_ours:>11.4f} {t_ref:>10.4f}")
    v = [m for m, _ in mine.values()]
    print(f"{metric} over the pairs: min {min(v):.4g}, median {statistics.median(v):.4g}, max {max(v):.4g}")


def golden(metric):
    """Each golden pair whole, and the first one's top-left 159 x 127 (odd sides)."""
    cases = []
    for i, ref in enumerate(sorted(GOLDEN.glob("icid_*_ref.png"))):
        dist = ref.with_name(ref.name.replace("_ref.png", "_dist.png"))
        r, d = tensor(ref, torch.float64), tensor(dist, torch.float64)
        for crop in [None] + ([[159, 127]] if i == 0 else []):
            rc, dc = (r, d) if crop is None else (r[..., : crop[1], : crop[0]], d[..., : crop[1], : crop[0]])
            case = {"reference": ref.name, "distorted": dist.name, "crop": crop}
            case[metric] = float(piq_call(metric, rc, dc))
            cases.append(case)
    doc = {
        "reference": f"piq {piq.__version__} ({metric}, defaults, float64), torch {torch.__version__}",
        "command": f"PYTHONPATH=/tmp/piq-lib ~/.venvs/tmqa/bin/python bench/panel/piq_compare.py {metric} --golden",
        "cases": cases,
    }
    path = GOLDEN / f"{metric}.json"
    path.write_text(json.dumps(doc, indent=2) + "\n")
    print(path.read_text())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("metric", choices=["gmsd", "vif"])
    ap.add_argument("--pairs", default="/work/panel-pairs/pairs.csv")
    ap.add_argument("-n", type=int, default=50)
    ap.add_argument("--out", default="/tmp/piq_compare")
    ap.add_argument("--golden", action="store_true")
    a = ap.parse_args()
    if a.golden:
        golden(a.metric)
    else:
        compare(a.metric, a.pairs, a.n, Path(a.out))


if __name__ == "__main__":
    sys.exit(main())
