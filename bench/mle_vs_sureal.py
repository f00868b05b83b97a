#!/usr/bin/env python3
"""Dev-only: `tmqa mos --method mle` against the PyPI `sureal` package's MLE_CO (the P.913
subject model) on the same simulated ratings; prints the largest differences. With several
playlists, each rated by its own participants, sureal's output is put in tmqa's gauge (each
playlist's biases of mean 0) before comparing; the difference before that is printed too.

Usage: ~/.venvs/tmqa/bin/python bench/mle_vs_sureal.py   (pip install sureal)
"""
import contextlib
import csv
import io
import os
import subprocess
import tempfile
from importlib.metadata import version

import numpy as np
from sureal.dataset_reader import RawDatasetReader
from sureal.subjective_model import MaximumLikelihoodEstimationModelContentOblivious

tmqa = os.environ.get("TMQA", os.path.join(os.path.dirname(__file__), "..", "target", "release", "tmqa"))


def simulate(seed, playlists, per_playlist, raters):
    """Ratings as (stimulus, participant, score): each participant rates one playlist."""
    rng = np.random.default_rng(seed)
    stimuli = playlists * per_playlist
    quality = rng.uniform(1.3, 4.7, stimuli)
    out = []
    for p in range(playlists):
        for r in range(raters):
            s = p * raters + r
            bias, spread = rng.normal(0, 0.3), rng.uniform(0.3, 0.8)
            for e in range(p * per_playlist, (p + 1) * per_playlist):
                out.append((e, s, float(np.clip(np.round(quality[e] + bias + spread * rng.normal()), 1, 5))))
    return stimuli, playlists * raters, out


def compare(stimuli, ratings, playlists, per_playlist, raters):
    work = tempfile.mkdtemp(prefix="mle_vs_sureal_")
    path = os.path.join(work, "ratings.csv")
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["participant", "playlist", "trial", "stimulus", "kind", "score", "time"])
        for e, s, x in ratings:
            w.writerow([f"s{s:03d}", "p", f"t{e:03d}", f"e{e:03d}", "stimulus", int(x), ""])
    out = os.path.join(work, "mos_mle.csv")
    subprocess.run([tmqa, "mos", path, "-o", out, "--method", "mle", "--bt500", "off", "--no-golden-units"], check=True, capture_output=True)
    ours_q = {r["stimulus"]: float(r["MOS"]) for r in csv.DictReader(open(out))}
    ours_s = {r["participant"]: (float(r["bias"]), float(r["inconsistency"])) for r in csv.DictReader(open(out.replace(".csv", "_participants.csv")))}
    # sureal's sparse form: each stimulus' opinion scores as {subject: score}.
    os_by_e = [dict() for _ in range(stimuli)]
    for e, s, x in ratings:
        os_by_e[e][f"s{s:03d}"] = x

    class Dataset:
        ref_videos = [{"content_id": 0, "content_name": "c", "path": "ref"}]
        dis_videos = [{"content_id": 0, "asset_id": e, "path": f"e{e:03d}", "os": os_by_e[e]} for e in range(stimuli)]

    with contextlib.redirect_stdout(io.StringIO()):
        result = MaximumLikelihoodEstimationModelContentOblivious(RawDatasetReader(Dataset())).run_modeling()
    names = result["observers"]
    quality = dict((f"e{e:03d}", x) for e, x in enumerate(result["quality_scores"]))
    bias = dict(zip(names, result["observer_bias"]))
    raw_q = max(abs(quality[k] - ours_q[k]) for k in quality)
    # The same gauge as tmqa: each playlist's (connected group's) biases shifted to mean 0;
    # sureal fixes only the overall mean, the rest of the split follows its iteration path.
    for p in range(playlists):
        members = [f"s{s:03d}" for s in range(p * raters, (p + 1) * raters)]
        shift = sum(bias[m] for m in members) / len(members)
        for m in members:
            bias[m] -= shift
        for e in range(p * per_playlist, (p + 1) * per_playlist):
            quality[f"e{e:03d}"] += shift
    q = max(abs(quality[k] - ours_q[k]) for k in quality)
    b = max(abs(bias[name] - ours_s[name][0]) for name in names)
    v = max(abs(result["observer_inconsistency"][k] - ours_s[name][1]) for k, name in enumerate(names))
    return raw_q, q, b, v


worst = 0.0
for seed, design in [(0, (1, 60, 24)), (1, (1, 60, 24)), (2, (4, 30, 15)), (3, (10, 30, 45))]:
    stimuli, subjects, ratings = simulate(seed, *design)
    raw_q, q, b, v = compare(stimuli, ratings, *design)
    worst = max(worst, q, b, v)
    print(f"seed {seed}: {design[0]} playlist(s) x {design[1]} stimuli, {design[2]} participants each ({len(ratings)} ratings): "
          f"largest difference quality {q:.2e}, bias {b:.2e}, inconsistency {v:.2e} "
          f"(quality before the per-playlist gauge: {raw_q:.2e})")
print(f"sureal {version('sureal')} MLE_CO vs tmqa mos --method mle: agree to 1e-3: {worst < 1e-3} (largest difference {worst:.2e})")
