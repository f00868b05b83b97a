#!/usr/bin/env python3
"""`tmqa select` and `tmqa playlists` on a scored dataset, the selection's checks printed
side by side with a random selection of the same size (paper section 4.1).

Usage: python3 bench/select_bench.py [DATASET_DIR] [N]
DATASET_DIR holds transfer_manifest.csv and transfer_manifest_scores.csv (`tmqa score
--manifest --metrics --model lpips-alex`), and its parent measures.csv with the transfer set's
MOS (normalised, (5 - MOS) / 4), which calibrates the two logistics. Default: /work/transfer/dataset, 300.
"""
import csv
import json
import os
import random
import subprocess
import sys
import tempfile

root = sys.argv[1] if len(sys.argv) > 1 else "/work/transfer/dataset"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 300
tmqa = os.environ.get("TMQA", os.path.join(os.path.dirname(__file__), "..", "target", "release", "tmqa"))
work = tempfile.mkdtemp(prefix="select_bench_")

# The rated CSV: the transfer set's measures with the paper's MOS carried over by HRC.
calibration = os.path.join(work, "rated.csv")
with open(os.path.join(root, "..", "measures.csv")) as f, open(calibration, "w", newline="") as out:
    w = csv.writer(out)
    w.writerow(["stimulus", "score", "ms_ssim", "mos"])
    for r in csv.DictReader(f):
        w.writerow([r["stimulus"], r["lpips_alex"], r["ms_ssim"], 5 - 4 * float(r["mos"])])

selection = os.path.join(work, "selection.csv")
run = subprocess.run([tmqa, "select", "--manifest", os.path.join(root, "transfer_manifest.csv"),
                      "--scores", os.path.join(root, "transfer_manifest_scores.csv"), "--calibrate", calibration,
                      "--n", str(n), "-o", selection, "--json"], check=True, capture_output=True, text=True)
summary = json.loads(run.stdout)
rows = list(csv.DictReader(open(selection)))
params = [p for p in ["lod", "qp", "qt", "ts", "tq"] if p in rows[0]]
lo = min(float(r["pseudo_mos"]) for r in rows)
hi = max(float(r["pseudo_mos"]) for r in rows)


def checks(chosen):
    per_source = {}
    for r in rows:
        per_source.setdefault(r["model"], 0)
    for r in chosen:
        per_source[r["model"]] += 1
    worst_level = 0.0
    for p in params:
        levels = sorted({r[p] for r in rows})
        for level in levels:
            count = sum(1 for r in chosen if r[p] == level)
            worst_level = max(worst_level, abs(count * len(levels) / len(chosen) - 1))
    bins = [0] * 5
    for r in chosen:
        bins[min(4, int((float(r["pseudo_mos"]) - lo) / (hi - lo) * 5))] += 1
    worst_bin = max(abs(b * 5 / len(chosen) - 1) for b in bins)
    disagree = sum(1 for r in chosen if abs(float(r["pseudo_mos"]) - float(r["pseudo_mos_other"])) > 0.5)
    return {
        "per-source counts (min..max)": f"{min(per_source.values())}..{max(per_source.values())}",
        "equal within 1": max(per_source.values()) - min(per_source.values()) <= 1,
        "worst level vs uniform": f"{100 * worst_level:.1f}%",
        "levels within 15%": worst_level <= 0.15,
        "pivot bins": str(bins),
        "worst bin vs uniform": f"{100 * worst_bin:.1f}%",
        "bins within 10%": worst_bin <= 0.10,
        "disagreeing (|dPMOS| > 0.5)": disagree,
    }


selected = [r for r in rows if r["selected"] == "1"]
rng = random.Random(0)
random_pick = rng.sample(rows, len(selected))
a, b = checks(selected), checks(random_pick)
print(f"{len(rows)} candidates in {root}; pivot {summary['pivot']['measure']}, other {summary['other']['measure']} "
      f"(logistics fitted on {calibration})")
print(f"{'check':32} {'tmqa select':>16} {'random':>16}")
for key in a:
    print(f"{key:32} {str(a[key]):>16} {str(b[key]):>16}")
more = a["disagreeing (|dPMOS| > 0.5)"] > b["disagreeing (|dPMOS| > 0.5)"]
print(f"more disagreeing stimuli than random: {more}")

playlists = os.path.join(work, "playlists.json")
run = subprocess.run([tmqa, "playlists", selection, "-o", playlists, "--json"], check=True, capture_output=True, text=True)
report = json.loads(run.stdout)["report"]
print(f"tmqa playlists: {report['playlists']} playlists, at most {report['most_per_source']} stimuli of a source "
      f"per playlist (limit {report['source_limit']}), largest KS distance {report['largest_ks']:.4f}, "
      f"training pairs from {report['training_source']}")
print(f"files in {work}")
