#!/usr/bin/env python3
"""`tmqa evaluate` against the references: scipy.stats, statsmodels' GLM and tmqa_train.

Runs the CLI on a scores table (default: synthetic scores for every stimulus of the paper's
tmqa_mos.csv, a distance and a similarity, with ties) and compares each metric x fold with
- scipy.stats.pearsonr / spearmanr / kendalltau (PLCC_raw, SROCC, KROCC),
- statsmodels GLM(Binomial(logit)) on the normalised MOS (PLCC_glm and its coefficients),
- scipy.optimize.curve_fit via tmqa_train.metrics (PLCC_logistic, RMSE) and the rest of
  tmqa_train.metrics.report (Krasula AUC_DS, AUC_BW, CC0),
then prints, per measure, the reference, the comparisons, the max and median |difference|, and
the time of the CLI against tmqa_train's evaluation of the same table (same run).

Needs numpy, scipy, statsmodels and tmqa_train's imports (the project venv ~/.venvs/tmqa has them;
statsmodels is in it). Example:
  ~/.venvs/tmqa/bin/python bench/evaluate_check.py --tmqa target/release/tmqa \\
      --mos ../shared/data/tmqa/tmqa_mos.csv
"""
import argparse
import csv
import json
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.stats as st
import statsmodels.api as sm

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "python" / "train"))
from tmqa_train import metrics as M  # noqa: E402
from tmqa_train.data import read_mos_table  # noqa: E402


def synthetic(table, path, seed=1):
    rng = np.random.default_rng(seed)
    stimuli = sorted(table)
    mos = np.array([table[s].mos for s in stimuli])
    dist = np.log1p(np.exp(4 * mos - 2)) + rng.normal(0, 0.25, len(mos))
    dist[::9] = np.round(dist[::9], 1)
    ssim = 1 - 0.3 / (1 + np.exp(-(mos - 0.5) * 5)) + rng.normal(0, 0.03, len(mos))
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stimulus", "dist", "ssim"])
        for i, s in enumerate(stimuli):
            w.writerow([s, repr(float(dist[i])), repr(float(ssim[i]))])


def read_scores(path, names):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return [r["stimulus"] for r in rows], {n: np.array([float(r[n]) for r in rows]) for n in names}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tmqa", default=str(REPO / "target" / "release" / "tmqa"))
    ap.add_argument("--mos", default=str(REPO.parent / "shared" / "data" / "tmqa" / "tmqa_mos.csv"))
    ap.add_argument("--scores", help="a scores table; default: synthetic scores for the MOS table")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs of each side")
    args = ap.parse_args()
    table = read_mos_table(args.mos)
    tmp = Path(tempfile.mkdtemp(prefix="evaluate_check_"))
    scores_csv = Path(args.scores) if args.scores else tmp / "scores.csv"
    if not args.scores:
        synthetic(table, scores_csv)
    cmd = [args.tmqa, "evaluate", "--scores", str(scores_csv), "--mos", args.mos, "--json"]
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True)
        times.append(time.perf_counter() - t0)
        if r.returncode != 0:
            sys.exit(f"tmqa evaluate failed ({r.returncode}): {r.stderr}")
    out = json.loads(r.stdout)
    names = [m["metric"] for m in out["metrics"]]
    stimuli, values = read_scores(scores_csv, names)
    fold_of = {s: f"k{table[s].fold}" if table[s].fold >= 0 else "all" for s in stimuli}

    diffs = {}  # (measure, reference) -> [|difference|]
    py_times = []
    for rep in range(args.repeat):
        t0 = time.perf_counter()
        for m in out["metrics"]:
            sim = m["direction"] == "higher_is_better"
            for f in m["folds"]:
                idx = [i for i, s in enumerate(stimuli) if fold_of[s] == f["fold"]]
                s = values[m["metric"]][idx]
                s = -s if sim else s
                mos = np.array([table[stimuli[i]].mos for i in idx])
                ci = np.array([table[stimuli[i]].ci for i in idx])
                want = M.report(s, mos, ci if np.all(np.isfinite(ci)) else None)
                if rep:
                    continue
                def add(measure, ref, got, ref_value):
                    diffs.setdefault((measure, ref), []).append(abs(got - ref_value))
                for k in ["PLCC_logistic", "PLCC_glm", "SROCC", "KROCC", "RMSE", "AUC_DS", "AUC_BW", "CC0"]:
                    if k in want and f.get(k) is not None:
                        add(k, "tmqa_train.metrics", f[k], want[k])
                add("PLCC_raw", "scipy.stats.pearsonr", f["PLCC_raw"], st.pearsonr(s, mos)[0])
                add("SROCC", "scipy.stats.spearmanr", f["SROCC"], st.spearmanr(s, mos)[0])
                add("KROCC", "scipy.stats.kendalltau", f["KROCC"], st.kendalltau(s, mos)[0])
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    glm = sm.GLM(mos, sm.add_constant(s), family=sm.families.Binomial()).fit(tol=1e-14)
                add("PLCC_glm", "statsmodels GLM binomial", f["PLCC_glm"], st.pearsonr(glm.fittedvalues, mos)[0])
                for k in range(2):
                    add(f"glm_params[{k}]", "statsmodels GLM binomial", f["glm_params"][k], glm.params[k])
                b = M.fit_logistic4(s, mos)  # scipy.optimize.curve_fit
                mapped = M.logistic4(s, *b)
                add("PLCC_logistic", "scipy curve_fit", f["PLCC_logistic"], st.pearsonr(mapped, mos)[0])
                add("RMSE", "scipy curve_fit", f["RMSE"], float(np.sqrt(np.mean((mapped - mos) ** 2))))
        py_times.append(time.perf_counter() - t0)

    folds = out["folds"]
    print(f"scores {scores_csv} ({len(stimuli)} stimuli, metrics {', '.join(names)}); MOS {args.mos}; "
          f"folds {', '.join(folds['names'])} from {folds['from']}")
    print(f"{'measure':<18} {'reference':<26} {'n':>4} {'max |diff|':>11} {'median':>11}")
    for (measure, ref), d in sorted(diffs.items()):
        print(f"{measure:<18} {ref:<26} {len(d):>4} {max(d):11.2e} {statistics.median(d):11.2e}")
    ours, theirs = statistics.median(times), statistics.median(py_times)
    print(f"time: tmqa evaluate {ours * 1e3:.1f} ms (whole command, median of {args.repeat}); "
          f"tmqa_train.metrics.report over the same metrics x folds {theirs * 1e3:.1f} ms; "
          f"ratio {theirs / ours:.1f}x")


if __name__ == "__main__":
    main()
