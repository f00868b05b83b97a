"""How well each candidate default model tracks the MOS: 5-fold leave-sources-out over the
transfer training set (python -m tmqa_train transfer-data), results in
bench/fidelity_results.md.

    ~/.venvs/tmqa/bin/python bench/fidelity.py --data /work/transfer --out bench/fidelity_results.md

Folds: the sources sorted by name, source i in fold i mod 5 (two sources per fold). For each
held-out source, every candidate is trained on the other folds' stimuli and scored on the
held-out source's; SROCC, KROCC and PLCC (after the VQEG logistic fitted on that source's
rows) against the transferred MOS; the table gives their mean over the sources.

Candidates (issue 10):
  lpips-alex, psnr, ssim, ms-ssim      the CLI's numbers (tmqa score --metrics), no training
  hrc-only                             ridge regression of the MOS on the one-hot HRC levels
  (a) graphics-lpips                   the paper's heads (random init, frozen trunk), patches >= 0.65
  (b) graphics-lpips-silhouette        the same with the silhouette patches (coverage >= 0.02)
  (c) graphics-lpips-conv5             (b) with the trunk's conv5 fine-tuned as well
  (d) fused-*                          monotone fusion of whole-render measures (tmqa_train.fusion)
(a)-(c) are trained on a FeatureBank of the set's patches (16 positions per source) and
scored as the mean over those positions; everything else uses the CLI's exact numbers.
Per-fold results are kept in --work, so a rerun only computes what is missing.

With --panel SCORES.csv (`tmqa score --manifest SUB.csv --metrics=hdrvdp2,icid,cmdm-visible`
on a sub-manifest of the transfer set, default model), the rows are those stimuli only and
the table gains the comparison panel (docs/metrics.md): HDR-VDP-2's Q, iCID, CMDM on the
visible vertices, and the shipped default as the CLI scores it (`score`), beside the rest:

    ~/.venvs/tmqa/bin/python bench/fidelity.py --data /work/transfer --no-bank \
        --panel /work/transfer/dataset/panel_manifest_scores.csv --out bench/panel/fidelity_panel.md
"""
import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "python" / "train"))

from tmqa_train import metrics as M  # noqa: E402
from tmqa_train.contract import GRID  # noqa: E402
from tmqa_train.transfer import MEASURES, read_patch_coverage  # noqa: E402

N_FOLDS = 5
# Candidates (a)-(c): name, coverage threshold, conv5 fine-tuned, epochs, decay epochs, patch
# draws per stimulus and step (the paper's N_p; the bank holds 16 positions per source).
BANK_CANDIDATES = [("(a) graphics-lpips", 0.65, False, 1, 1, 16),
                   ("(b) graphics-lpips-silhouette", 0.02, False, 1, 0, 8),
                   ("(c) graphics-lpips-conv5", 0.02, True, 1, 0, 8)]
# The fusion shipped as the default model (python -m tmqa_train fuse).
DEFAULT_FUSION = "fused-all-within-source"
HRC_LEVELS = GRID  # the paper's levels of each distortion parameter
# Fusion candidates: which measures each combines, and whether the loss is centred within
# each source (tmqa_train.fusion.train_fusion).
FUSIONS = {
    "fused-all": (list(MEASURES), False),
    "fused-all-within-source": (list(MEASURES), True),
    "fused-image": (["rmse", "one_minus_ssim", "one_minus_ms_ssim", "silhouette_change"], False),
    "fused-lpips+ms-ssim+silhouette": (["patch_distance", "silhouette_patch_distance", "one_minus_ms_ssim",
                                        "silhouette_change"], False),
    "fused-lpips+rmse+ssim-within-source": (["patch_distance", "silhouette_patch_distance", "rmse",
                                             "one_minus_ssim"], True),
}


CONCLUSION = """What ships: `tmqa-fused` (candidate (d) fused-all-within-source, retrained on all 10 sources by
`python -m tmqa_train fuse`) is the embedded default, the best of the candidates (a)-(d), 0.10 above
LPIPS-Alex; `graphics-lpips` (candidate (a), retrained on all sources by `python -m tmqa_train
train-bank`) is the named model of the paper's network; the main view stays the default (it beats
`--view auto` and 4 views for every measure above).

Against the issue's target (mean per-source SROCC >= 0.60 and >= 0.02 above every image baseline) the
default falls short: 0.594 against PSNR's 0.598. No fusion of these measures tried here did better
than PSNR alone (plain MSE, MSE centred within each source, a within-source pairwise ranking loss and
log-linear fusions all gave 0.57-0.60), and the paper's heads trained on these labels (a) do not beat
the LPIPS v0.1 heads. The sources where every image measure fails are the detailed scans (the rabbit,
the smithsonian coral, the helmet): their renders change most under simplification, which the
transferred labels, made on 200k-face scans, say people barely notice (the labels keep each HRC's level
of detail, not its face count)."""


def load(data):
    rows = list(csv.DictReader(open(Path(data) / "measures.csv", newline="")))
    sources = sorted({r["model"] for r in rows})
    fold_of = {s: i % N_FOLDS for i, s in enumerate(sources)}
    for r in rows:
        r["fold"] = fold_of[r["model"]]
    return rows, sources


# The panel's columns of a `tmqa score --manifest --metrics=LIST` table: candidate name, column,
# and the sign that makes it a distance (higher = worse), from each metric's direction.
PANEL = (("tmqa-fused (the shipped default, CLI)", "score", 1), ("hdrvdp2", "hdrvdp2", -1),
         ("icid", "icid", 1), ("cmdm-visible", "cmdm_visible", 1))


def panel_rows(rows, scores_csv):
    """The rows of the stimuli `scores_csv` scored, each with its panel columns."""
    scored = {r["stimulus"]: r for r in csv.DictReader(open(scores_csv, newline=""))}
    out = []
    for r in rows:
        if r["stimulus"] in scored:
            out.append(r | {f"panel:{col}": scored[r["stimulus"]][col] for _, col, _ in PANEL
                            if col in scored[r["stimulus"]]})
    return out


def panel_conclusion(results):
    """Where the shipped default stands against the paper's panel on these rows."""
    mean = {k: summary(v)["SROCC"] for k, v in results.items()}
    default = mean[PANEL[0][0]]
    others = ", ".join(f"{name} {mean[name]:.3f}" for name, _, _ in PANEL[1:] if name in mean)
    best_image = max(mean[k] for k in ("psnr", "ssim", "ms-ssim"))
    return (f"The shipped default's mean per-source SROCC here is {default:.3f}, against the paper's panel: "
            f"{others}; the best image baseline has {best_image:.3f} and the HRC parameters alone "
            f"{mean['hrc-only']:.3f}. These are per-source correlations over each source's first 40 HRCs; "
            "bench/panel/evaluate_transfer/ has the same stimuli pooled per fold (two sources a fold), and "
            "bench/fidelity_results.md the full 8000-stimulus set without the panel.")


def per_source(rows, score):
    """{source: {SROCC, KROCC, PLCC}} for a distance-like score (higher = worse)."""
    out = {}
    for src in sorted({r["model"] for r in rows}):
        idx = [i for i, r in enumerate(rows) if r["model"] == src]
        s, m = np.asarray(score)[idx], np.array([float(rows[i]["mos"]) for i in idx])
        if not np.isfinite(s).all():  # a candidate with no patch to score on this source
            out[src] = {"SROCC": float("nan"), "KROCC": float("nan"), "PLCC": float("nan")}
            continue
        b = M.fit_logistic4(s, m)
        out[src] = {"SROCC": M.srocc(s, m), "KROCC": M.krocc(s, m), "PLCC": M.pearson(M.logistic4(s, *b), m)}
    return out


def hrc_design(rows):
    cols = [(k, v) for k, vs in HRC_LEVELS.items() for v in vs]
    return np.array([[1.0] + [float(int(r[k]) == v) for k, v in cols] for r in rows])


def hrc_only(train, test, ridge=1.0):
    X, y = hrc_design(train), np.array([float(r["mos"]) for r in train])
    w = np.linalg.solve(X.T @ X + ridge * np.eye(X.shape[1]), X.T @ y)
    return hrc_design(test) @ w


def measures_of(rows, names):
    return np.array([[float(r[n]) for n in names] for r in rows])


def cross_validate(rows, fit_predict, name, work):
    """Held-out predictions of every row (each fold trained on the others), cached."""
    cache = Path(work) / f"{name}.json"
    if cache.exists():
        return np.array(json.loads(cache.read_text()))
    pred = np.full(len(rows), np.nan)
    t = time.time()
    for f in range(N_FOLDS):
        train = [r for r in rows if r["fold"] != f]
        idx = [i for i, r in enumerate(rows) if r["fold"] == f]
        if not idx or not train:
            continue
        pred[idx] = fit_predict(train, [rows[i] for i in idx])
    print(f"{name}: cross-validated in {time.time() - t:.0f} s", flush=True)
    cache.write_text(json.dumps(pred.tolist()))
    return pred


def fusion_fit_predict(names, within_source):
    from tmqa_train.fusion import predict, train_fusion

    def run(train, test):
        sources = [r["model"] for r in train] if within_source else None
        model = train_fusion(measures_of(train, names), [float(r["mos"]) for r in train], names, sources=sources)
        return predict(model, measures_of(test, names))
    return run


def bank_fit_predict(data, bank_dir, min_coverage, finetune_conv5, epochs, epochs_decay, n_patches):
    """Candidates (a)-(c): Graphics-LPIPS trained on the feature bank of the set's patches."""
    from tmqa_train.bank import FeatureBank
    from tmqa_train.bank_train import score_on_bank, train_on_bank
    from tmqa_train.data import PatchStore, read_split
    from tmqa_train.model import build_graphics_lpips
    from tmqa_train.train import TrainConfig

    stimuli = {s.stimulus: s for s in read_split(Path(data) / "dataset.csv")}
    coverage = read_patch_coverage(Path(data) / "patches.csv")
    trunk = build_graphics_lpips("random", 0).features
    bank = FeatureBank.build(bank_dir, PatchStore(data), list(stimuli.values()), trunk)

    def ids_of(s):
        return [i + 1 for i, c in enumerate(coverage[s.model]) if c >= min_coverage]

    def run(train, test):
        cfg = TrainConfig(out="", init="random", loss="mse", epochs=epochs, epochs_decay=epochs_decay,
                          n_stimuli=4, n_patches=n_patches, lr=1e-4, beta1=0.5, seed=0, progress=False)
        model, _ = train_on_bank(cfg, bank, [stimuli[r["stimulus"]] for r in train], ids_of, finetune_conv5)
        return score_on_bank(model, bank, [stimuli[r["stimulus"]] for r in test], ids_of, finetune_conv5)
    return run


def view_tables(data, rows, default_fusion, work):
    """Main view against `--view auto` and 4 views on the subset scored both ways
    (DATA/dataset/transfer_view_auto_scores.csv, transfer_views_4_scores.csv): the baselines
    and the default fusion (trained per fold on the main view, applied to each view, views
    averaged). Returns {view set: {candidate: per-source table}} on the rows all three have."""
    from tmqa_train.fusion import predict, train_fusion
    root = Path(data) / "dataset"
    sets = {}
    for label, name in (("auto", "transfer_view_auto_scores.csv"), ("4 views", "transfer_views_4_scores.csv")):
        if (root / name).exists():
            sets[label] = {r["stimulus"]: r for r in csv.DictReader(open(root / name, newline=""))}
    if not sets:
        return {}
    names, within = FUSIONS[default_fusion]
    by_name = {r["stimulus"]: i for i, r in enumerate(rows)}
    common = sorted(set.intersection(*(set(t) for t in sets.values())))
    sub = [rows[by_name[s]] for s in common]
    def per_view(r, key):
        return [float(v) for v in r[key].split(";")]
    models = {}
    for f in range(N_FOLDS):
        train = [r for r in rows if r["fold"] != f]
        models[f] = train_fusion(measures_of(train, names), [float(r["mos"]) for r in train], names,
                                 sources=[r["model"] for r in train] if within else None)
    out = {}
    for label in ["main"] + list(sets):
        table = {}
        pick = (lambda r, key: [float(r[key])]) if label == "main" else \
            (lambda r, key, t=sets[label]: per_view(t[r["stimulus"]], key))
        for cand, key, sign in (("psnr", "psnr", -1), ("ssim", "ssim", -1), ("ms-ssim", "ms_ssim", -1)):
            table[cand] = per_source(sub, np.array([sign * np.mean(pick(r, key)) for r in sub]))
        lp = "lpips_alex" if label == "main" else "score"
        table["lpips-alex"] = per_source(sub, np.array([np.mean(pick(r, lp)) for r in sub]))
        fused = []
        for r in sub:
            views = np.array([pick(r, n) for n in names]).T  # [views, measures]
            fused.append(float(predict(models[r["fold"]], views).mean()))
        table[f"(d) {default_fusion}"] = per_source(sub, np.array(fused))
        out[label] = table
    return out


def _cell(v):
    return "n/a" if np.isnan(v) else f"{v:.3f}"


def summary(table):
    """Means over the sources a candidate could score (NaN: no patch of its kind there)."""
    keys = ("SROCC", "PLCC", "KROCC")
    return {k: float(np.nanmean([v[k] for v in table.values()])) for k in keys}


def write_markdown(out, results, rows, sources, notes, views=None, conclusion=CONCLUSION):
    lines = ["# Fidelity of the candidate default models", "",
             "5-fold leave-sources-out cross-validation over the transfer training set (issue 10): "
             f"{len(rows)} stimuli of {len(sources)} sources, each labelled with the normalised MOS that "
             "the TMQA raters gave the stimuli with the same distortion parameters (on other content). "
             "Per held-out source: SROCC, PLCC after the VQEG logistic fitted on that source's rows, "
             "KROCC; the table gives the means over the sources (higher is better). Reproduce with",
             "", "    ~/.venvs/tmqa/bin/python -m tmqa_train transfer-data --out /work/transfer --view-subsets 100",
             "    ~/.venvs/tmqa/bin/python bench/fidelity.py --data /work/transfer --out bench/fidelity_results.md",
             "", "| candidate | mean SROCC | mean PLCC | mean KROCC | worst-source SROCC |", "|---|---|---|---|---|"]
    order = sorted(results, key=lambda k: -summary(results[k])["SROCC"])
    for name in order:
        s = summary(results[name])
        worst = np.nanmin([v["SROCC"] for v in results[name].values()])
        lines.append(f"| {name} | {s['SROCC']:.3f} | {s['PLCC']:.3f} | {s['KROCC']:.3f} | {worst:.3f} |")
    lines += ["", "Per-source SROCC:", "",
              "| source | " + " | ".join(order) + " |", "|---" * (len(order) + 1) + "|"]
    for src in sources:
        lines.append(f"| {src} | " + " | ".join(_cell(results[n][src]["SROCC"]) for n in order) + " |")
    if views:
        n = len(next(iter(next(iter(views.values())).values())))
        cands = list(next(iter(views.values())))
        lines += ["", f"Which view: mean per-source SROCC on the stimuli scored with every view set (100 HRCs per "
                  f"source, {n} sources; `tmqa score --manifest` with the default `--view main`, with `--view auto`, "
                  "and with `--views 4`):", "",
                  "| view set | " + " | ".join(cands) + " |", "|---" * (len(cands) + 1) + "|"]
        for label, table in views.items():
            lines.append(f"| {label} | " + " | ".join(f"{summary(table[c])['SROCC']:.3f}" for c in cands) + " |")
    lines += [""] + notes + ["", conclusion]
    Path(out).write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, help="the transfer set (transfer-data --out)")
    p.add_argument("--out", default="bench/fidelity_results.md")
    p.add_argument("--work", default=None, help="cache of per-candidate predictions (default DATA/fidelity)")
    p.add_argument("--bank", default=None, help="feature bank folder (default DATA/bank)")
    p.add_argument("--no-bank", action="store_true", help="skip candidates (a)-(c)")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--panel", default=None, help="scores of a sub-manifest with the comparison panel (see above)")
    a = p.parse_args()
    if a.threads:
        import torch
        torch.set_num_threads(a.threads)
    work = Path(a.work or Path(a.data) / ("fidelity-panel" if a.panel else "fidelity"))
    work.mkdir(parents=True, exist_ok=True)
    rows, sources = load(a.data)
    if a.panel:
        rows = panel_rows(rows, a.panel)
        sources = sorted({r["model"] for r in rows})
    def neg(key):
        return np.array([-float(r[key]) for r in rows])
    results = {
        "lpips-alex (the old default)": per_source(rows, np.array([float(r["lpips_alex"]) for r in rows])),
        "psnr": per_source(rows, neg("psnr")),
        "ssim": per_source(rows, neg("ssim")),
        "ms-ssim": per_source(rows, neg("ms_ssim")),
        "hrc-only": per_source(rows, cross_validate(rows, hrc_only, "hrc-only", work)),
    }
    if a.panel:
        for name, col, sign in PANEL:
            if f"panel:{col}" in rows[0]:
                results[name] = per_source(rows, np.array([sign * float(r[f"panel:{col}"]) for r in rows]))
    for name, (names, within) in FUSIONS.items():
        results[f"(d) {name}"] = per_source(rows, cross_validate(rows, fusion_fit_predict(names, within), name, work))
    notes = []
    if not a.no_bank:
        bank_dir = a.bank or Path(a.data) / "bank"
        for name, cov, ft, epochs, decay, n_p in BANK_CANDIDATES:
            fit = bank_fit_predict(a.data, bank_dir, cov, ft, epochs, decay, n_p)
            results[name] = per_source(rows, cross_validate(rows, fit, name.split(" ")[1], work))
            notes.append(f"{name}: coverage >= {cov}, {epochs} epoch(s) at lr 1e-4 then {decay} with linear decay, "
                         f"N_p = {n_p} patch draws per stimulus" + ("; conv5 fine-tuned at lr 1e-5" if ft else "") + ".")
        notes.append("n/a: the source has no patch position of the candidate's kind among its 16 (polyhaven_tea_set_01 "
                     "has none with coverage >= 0.65: its thin cups and handles); the candidate's means are over the "
                     "other sources.")
        notes.append("(a)-(c): batches of 4 stimuli, Adam (0.5, 0.999), MSE, heads from PyTorch's "
                     "default init, 1x1 weights clamped >= 0; scored as the mean of the clipped distances over the "
                     "set's 16 patch positions per source that pass the candidate's coverage threshold. Epochs are "
                     "fewer than the paper's 5 + 5 because the heads cost 31 MFLOP per patch pair and step on 2 CPU "
                     "cores: one epoch of one fold (6400 stimuli x 16 patches) takes about 5 minutes.")
    views = {} if a.panel else view_tables(a.data, rows, DEFAULT_FUSION, work)
    if a.panel:
        notes.append(f"Panel run: the {len(rows)} stimuli of {Path(a.panel).name} ({len(rows) // len(sources)} "
                     "HRCs per source), each candidate as above; the panel's values are the CLI's "
                     "(`tmqa score --manifest --metrics=hdrvdp2,icid,cmdm-visible`, default model), HDR-VDP-2's Q "
                     "and the shipped default's score taken as they are (Q negated: higher is better).")
    write_markdown(a.out, results, rows, sources, notes, views,
                   conclusion=panel_conclusion(results) if a.panel else CONCLUSION)
    (work / "summary.json").write_text(json.dumps({k: summary(v) | {"per_source": v} for k, v in results.items()}, indent=1))


if __name__ == "__main__":
    main()
