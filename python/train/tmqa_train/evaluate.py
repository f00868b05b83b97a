"""Evaluation over folds: metrics per fold, mean +- sd, scatter plots with the fitted curves.

Input: score CSVs with columns `stimulus` and `score` (any metric's: ours, or PSNR/SSIM/LPIPS
from `tmqa score`), optionally `mos`, `ci`, `fold`. MOS/CI come from `--mos` (any table that
data.read_mos_table reads) when given, else from the CSV itself. Folds: one CSV per fold when
several are given, else the `fold` column (of the CSV or of the MOS table), else one group.
"""
import csv
import json
import math
from pathlib import Path

import numpy as np

from . import metrics as M
from .data import read_mos_table

SUMMARY_KEYS = ["PLCC_logistic", "PLCC_glm", "SROCC", "KROCC", "RMSE", "AUC_DS", "AUC_BW"]


def read_scores(path) -> list[dict]:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or "stimulus" not in rows[0] or "score" not in rows[0]:
        raise ValueError(f"{path}: needs columns 'stimulus' and 'score'")
    return rows


def gather(score_csvs, mos_csv=None):
    """-> {fold name: (stimuli, score, mos, ci)}"""
    table = read_mos_table(mos_csv) if mos_csv else {}
    groups = {}
    for n, path in enumerate(score_csvs):
        for r in read_scores(path):
            name = r["stimulus"]
            if table:
                if name not in table:
                    raise ValueError(f"{path}: stimulus {name!r} not in {mos_csv}")
                t = table[name]
                mos, ci, fold = t.mos, t.ci, t.fold
            else:
                mos, ci = float(r["mos"]), float(r.get("ci") or "nan")
                fold = int(float(r.get("fold") or -1))
            if "fold" in r and r["fold"] not in ("", None):
                fold = int(float(r["fold"]))
            key = f"k{n}" if len(score_csvs) > 1 else (f"k{fold}" if fold >= 0 else "all")
            g = groups.setdefault(key, ([], [], [], []))
            for lst, v in zip(g, (name, float(r["score"]), mos, ci)):
                lst.append(v)
    return {k: (v[0], np.array(v[1]), np.array(v[2]), np.array(v[3])) for k, v in sorted(groups.items())}


def evaluate(score_csvs, mos_csv=None, out_dir=None, similarity=False, label="score") -> dict:
    groups = gather(score_csvs, mos_csv)
    results = {}
    for fold, (_, score, mos, ci) in groups.items():
        s = -score if similarity else score
        results[fold] = M.report(s, mos, ci if np.all(np.isfinite(ci)) else None)
    summary = {}
    for k in SUMMARY_KEYS:
        vals = [r[k] for r in results.values() if k in r and math.isfinite(r[k])]
        if vals:
            summary[k] = {"mean": float(np.mean(vals)), "sd": float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0}
    out = {"folds": results, "summary": summary, "similarity": similarity}
    print_table(out)
    if out_dir:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "metrics.json").write_text(json.dumps(out, indent=2))
        for fold, (_, score, mos, _) in groups.items():
            scatter(-score if similarity else score, mos, results[fold],
                    out_dir / f"scatter_{fold}.png", f"{label} ({fold})")
        print(f"wrote {out_dir / 'metrics.json'} and scatter_*.png")
    return out


def print_table(out):
    keys = [k for k in SUMMARY_KEYS if k in out["summary"]]
    print("fold    n     " + "  ".join(f"{k:>13}" for k in keys))
    for fold, r in out["folds"].items():
        print(f"{fold:<7} {r['n']:<5} " + "  ".join(f"{r[k]:13.4f}" for k in keys))
    print("mean+-sd      " + "  ".join(f"{out['summary'][k]['mean']:7.4f}+-{out['summary'][k]['sd']:.3f}" for k in keys))


def scatter(score, mos, r, path, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 4), dpi=120)
    ax.scatter(score, mos, s=6, alpha=0.5, label="stimuli")
    xs = np.linspace(score.min(), score.max(), 200)
    ax.plot(xs, M.logistic4(xs, *r["logistic_params"]), "r-", label="4-param logistic")
    ax.plot(xs, M.glm_predict(r["glm_params"], xs), "g--", label="binomial GLM (logit)")
    ax.set_xlabel("score")
    ax.set_ylabel("normalised MOS (0 = imperceptible)")
    ax.set_title(f"{title}: PLCC {r['PLCC_logistic']:.3f}, SROCC {r['SROCC']:.3f}")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
