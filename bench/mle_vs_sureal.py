#!/usr/bin/env python3
"""Dev-only: `tmqa mos --method mle` against the PyPI `sureal` package's MLE_CO (the P.913
subject model) on the same simulated ratings; prints the largest differences.

Usage: ~/.venvs/tmqa/bin/python bench/mle_vs_sureal.py   (pip install sureal)
"""
import csv
import os
import subprocess
import sys
import tempfile

import numpy as np
from sureal.dataset_reader import RawDatasetReader
from sureal.subjective_model import MaximumLikelihoodEstimationModelContentOblivious

tmqa = os.environ.get("TMQA", os.path.join(os.path.dirname(__file__), "..", "target", "release", "tmqa"))
rng = np.random.default_rng(int(sys.argv[1]) if len(sys.argv) > 1 else 0)
stimuli, subjects = 60, 24
quality = rng.uniform(1.3, 4.7, stimuli)
bias = rng.normal(0, 0.3, subjects)
spread = rng.uniform(0.3, 0.8, subjects)
scores = np.clip(np.round(quality[:, None] + bias[None, :] + spread[None, :] * rng.normal(size=(stimuli, subjects))), 1, 5)

work = tempfile.mkdtemp(prefix="mle_vs_sureal_")
ratings = os.path.join(work, "ratings.csv")
with open(ratings, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["participant", "playlist", "trial", "stimulus", "kind", "score", "time"])
    for e in range(stimuli):
        for s in range(subjects):
            w.writerow([f"s{s:02d}", "p000", f"t{e:02d}", f"e{e:02d}", "stimulus", int(scores[e, s]), ""])
out = os.path.join(work, "mos_mle.csv")
subprocess.run([tmqa, "mos", ratings, "-o", out, "--method", "mle", "--bt500", "off", "--no-golden-units"], check=True, capture_output=True)
ours_q = {r["stimulus"]: float(r["MOS"]) for r in csv.DictReader(open(out))}
ours_s = {r["participant"]: (float(r["bias"]), float(r["inconsistency"])) for r in csv.DictReader(open(out.replace(".csv", "_participants.csv")))}


class Dataset:
    ref_videos = [{"content_id": 0, "content_name": "c", "path": "ref"}]
    dis_videos = [{"content_id": 0, "asset_id": e, "path": f"e{e:02d}", "os": list(scores[e])} for e in range(stimuli)]


model = MaximumLikelihoodEstimationModelContentOblivious(RawDatasetReader(Dataset()))
result = model.run_modeling()
q = max(abs(result["quality_scores"][e] - ours_q[f"e{e:02d}"]) for e in range(stimuli))
b = max(abs(result["observer_bias"][s] - ours_s[f"s{s:02d}"][0]) for s in range(subjects))
v = max(abs(result["observer_inconsistency"][s] - ours_s[f"s{s:02d}"][1]) for s in range(subjects))
print(f"{stimuli} stimuli x {subjects} participants; sureal {sys.modules['sureal'].__version__ if hasattr(sys.modules['sureal'], '__version__') else ''} MLE_CO vs tmqa mos --method mle")
print(f"largest difference: quality {q:.2e}, bias {b:.2e}, inconsistency {v:.2e}")
print("agree to 1e-3:", max(q, b, v) < 1e-3)
