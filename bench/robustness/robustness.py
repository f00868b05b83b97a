"""Robustness of the default metric to lighting and material (paper section 5.5), on a
subset of the transfer training set.

    ~/.venvs/tmqa/bin/python bench/robustness/robustness.py --work /tmp/robustness \
        --out bench/robustness

The subset: SOURCES (from ../shared/models) distorted by `tmqa dataset` on a sub-grid of the
paper's levels (SUBGRID: chosen so that most of its HRCs were rated in the TMQA study and
every parameter spans its range), keeping the rated HRCs, at most PER_SOURCE per source
(tmqa_train.transfer.stratified_sample). Each stimulus is labelled as the transfer set
labels it (python/train/tmqa_train/transfer.py): the normalised MOS of the rated stimuli with
the same distortion parameters, on other content. Each condition of CONDITIONS is a copy of
the subset's manifest in the dataset folder scored by `tmqa score --manifest` with the
condition's options (default model, main view), so its scores table sits beside it and a
rerun only scores what is missing. Per source: SROCC, and PLCC after the VQEG logistic fitted
on that source's rows (tmqa_train.metrics); the table gives them per source and their mean,
and the pooled values over all stimuli (what the paper reports, over its test fold).
"""
import argparse
import csv
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "python" / "train"))

from tmqa_train import metrics as M  # noqa: E402
from tmqa_train.transfer import HRC_KEYS, rated_hrcs, stratified_sample  # noqa: E402

SOURCES = ["spot_cow", "kemps_ridley_turtle", "nefertiti", "khronos_avocado"]
# 4 x 5 x 3 x 2 x 3 = 360 HRCs, 178 of them rated: every qp, and qt from the coarsest to the
# finest level, so that the labels span the range the transfer set's do.
SUBGRID = {"lod": [1, 4, 9, 10], "qp": [7, 8, 9, 10, 11], "qt": [6, 8, 10], "ts": [512, 2048], "tq": [10, 50, 90]}
PER_SOURCE = 100
SEED = 0
SWEEP = [-90, -45, 0, 45, 90]
CANONICAL = "canonical"

# name -> (tmqa score options, what it is). The paper's dimmed light comes from the left; its
# spot light from the front; its glossy and metallic materials are Unity's (glossiness 0.8,
# metallic 0) and (0.6, 0.8), the --material presets.
CONDITIONS = {CANONICAL: ([], "top right (yaw 45, pitch 35.26), Lambertian: the training conditions")}
for a in SWEEP:
    CONDITIONS[f"horizontal {a:+d}"] = (["--light-yaw", str(a), "--light-pitch", "0"], f"level light, yaw {a}")
for a in SWEEP:
    if a != 0:  # yaw 0, pitch 0 is the horizontal sweep's front light
        CONDITIONS[f"vertical {a:+d}"] = (["--light-yaw", "0", "--light-pitch", str(a)], f"light in the vertical plane, pitch {a}")
CONDITIONS["dimmed"] = (["--light-yaw", "-45", "--light-intensity", "0.5"], "top left (yaw -45), half intensity")
CONDITIONS["spot"] = (["--spot"], "spot light at the eye, 15 degree cone, falloff 0.5")
CONDITIONS["glossy"] = (["--material", "glossy"], "canonical light, roughness 0.2, metallic 0")
CONDITIONS["metallic"] = (["--material", "metallic"], "canonical light, roughness 0.4, metallic 0.8")
PAPER_PLCC = {CANONICAL: 0.84, "dimmed": 0.87, "spot": 0.81, "glossy": 0.72, "metallic": 0.74}


def run(cmd):
    print("$", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True)


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def slug(name):
    return name.replace(" ", "_").replace("+", "p").replace("-", "m")


def build_subset(tmqa, models, root, mos_csv):
    """The dataset of the sub-grid and the subset's manifest; returns (manifest, labels)."""
    labels = rated_hrcs(mos_csv)
    stimuli = root / "manifest.csv"
    if not stimuli.is_file():
        sources = []
        for name in SOURCES:
            obj = sorted((models / name).glob("*.obj"))[0]
            sources.append(f"{name}={obj}")
        levels = [f"--{k}={','.join(str(v) for v in SUBGRID[k])}" for k in HRC_KEYS]
        run([tmqa, "dataset", *sources, "-o", root, *levels])
    rows = read_csv(stimuli)
    by_key = {(r["model"], tuple(int(r[k]) for k in HRC_KEYS)): r for r in rows}
    chosen = []
    for i, name in enumerate(SOURCES):
        rated = [h for (m, h) in by_key if m == name and h in labels]
        chosen += [by_key[(name, h)] for h in stratified_sample(rated, PER_SOURCE, SEED * 1000 + i)]
    subset = root / "robustness.csv"
    with open(subset, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(chosen)
    return subset, labels


def score_condition(tmqa, subset, name, options):
    manifest = subset.with_name(f"robustness_{slug(name)}.csv")
    manifest.write_bytes(subset.read_bytes())
    scores = manifest.with_name(manifest.stem + "_scores.csv")
    # The scoring time is kept beside the scores, so that a rerun (which finds them done)
    # still reports how long they took.
    seconds = manifest.with_name(manifest.stem + "_seconds.txt")
    if scores.is_file() and seconds.is_file():
        return scores, float(seconds.read_text())
    start = time.time()
    run([tmqa, "score", "--manifest", manifest, *options])
    seconds.write_text(f"{time.time() - start:.1f}\n")
    return scores, float(seconds.read_text())


def correlations(rows, labels):
    """Per source and pooled SROCC and PLCC (after the logistic) of score against label."""
    by_source = defaultdict(lambda: ([], []))
    for r in rows:
        s, m = by_source[r["model"]]
        s.append(float(r["score"]))
        m.append(labels[r["hrc"]]["mos"])
    out = {}
    for src, (s, m) in sorted(by_source.items()):
        b = M.fit_logistic4(s, m)
        out[src] = {"SROCC": M.srocc(s, m), "PLCC": M.pearson(M.logistic4(np.asarray(s), *b), m)}
    s = [float(r["score"]) for r in rows]
    m = [labels[r["hrc"]]["mos"] for r in rows]
    b = M.fit_logistic4(s, m)
    out["pooled"] = {"SROCC": M.srocc(s, m), "PLCC": M.pearson(M.logistic4(np.asarray(s), *b), m)}
    return out


def paired_bootstrap(rows_of, labels, n=2000, seed=0):
    """95 % intervals of each condition's SROCC (mean per source, and pooled) and of its
    difference from the canonical one, by resampling the stimuli with replacement within each
    source, the same draw for every condition (the conditions score the same stimuli, so their
    differences are paired). SROCC only: the logistic behind the PLCC would have to be refitted
    on every draw. Returns {condition: {"mean": (lo, hi), "pooled": ..., "d_mean": ...,
    "d_pooled": ...}}."""
    rng = np.random.default_rng(seed)
    names = list(rows_of)
    stimuli = [r["stimulus"] for r in rows_of[CANONICAL]]
    source = np.array([r["model"] for r in rows_of[CANONICAL]])
    label = np.array([labels[r["hrc"]]["mos"] for r in rows_of[CANONICAL]])
    score = {c: np.array([float({q["stimulus"]: q for q in rows_of[c]}[s]["score"]) for s in stimuli]) for c in names}
    members = [np.flatnonzero(source == src) for src in SOURCES]
    draws = {c: {"mean": [], "pooled": []} for c in names}
    for _ in range(n):
        picks = [rng.choice(m, len(m)) for m in members]
        pooled = np.concatenate(picks)
        for c in names:
            draws[c]["mean"].append(np.mean([M.srocc(score[c][i], label[i]) for i in picks]))
            draws[c]["pooled"].append(M.srocc(score[c][pooled], label[pooled]))
    out = {}
    for c in names:
        out[c] = {}
        for k in ("mean", "pooled"):
            v = np.array(draws[c][k])
            d = v - np.array(draws[CANONICAL][k])
            out[c][k] = tuple(np.percentile(v, [2.5, 97.5]))
            out[c]["d_" + k] = tuple(np.percentile(d, [2.5, 97.5]))
    return out


def figure(results, intervals, out_png):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4), gridspec_kw={"width_ratios": [3, 3, 2]})
    for ax, sweep in zip(axes[:2], ("horizontal", "vertical")):
        names = [f"horizontal {a:+d}" if (sweep == "horizontal" or a == 0) else f"{sweep} {a:+d}" for a in SWEEP]
        for key, colour, marker in (("mean", "C0", "o-"), ("pooled", "C1", "s--")):
            ys = [results[n][key]["SROCC"] for n in names]
            lo = [y - intervals[n][key][0] for y, n in zip(ys, names)]
            hi = [intervals[n][key][1] - y for y, n in zip(ys, names)]
            label = "mean per-source SROCC" if key == "mean" else "pooled SROCC"
            ax.errorbar(SWEEP, ys, yerr=[lo, hi], fmt=marker, color=colour, capsize=3, label=label)
            ax.axhline(results[CANONICAL][key]["SROCC"], color=colour, lw=0.8, ls=":",
                       label=f"canonical ({key})")
        ax.set_xticks(SWEEP)
        ax.set_ylim(0.45, 0.85)
        ax.set_xlabel("yaw (degrees, pitch 0)" if sweep == "horizontal" else "pitch (degrees, yaw 0)")
        ax.set_title(f"light moved {sweep}ly (0 = from the eye)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("SROCC with the transfer labels (95 % bootstrap)")
    axes[0].legend(fontsize=7, loc="lower left")
    names = [CANONICAL, "dimmed", "spot", "glossy", "metallic"]
    x = np.arange(len(names))
    for off, key, label in ((-0.2, "mean", "mean per-source SROCC"), (0.2, "pooled", "pooled SROCC")):
        ys = [results[n][key]["SROCC"] for n in names]
        err = [[y - intervals[n][key][0] for y, n in zip(ys, names)], [intervals[n][key][1] - y for y, n in zip(ys, names)]]
        axes[2].bar(x + off, ys, 0.4, yerr=err, capsize=3, label=label)
    axes[2].set_xticks(x, names, rotation=30)
    axes[2].set_ylim(0.45, 0.85)
    axes[2].set_title("other lights and materials")
    axes[2].legend(fontsize=7)
    axes[2].grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)


def write_markdown(path, results, intervals, seconds, n_stimuli, command):
    sources = SOURCES
    lines = [
        "| condition | options | " + " | ".join(f"{s} SROCC / PLCC" for s in sources)
        + " | mean SROCC | mean PLCC | d PLCC vs canonical | pooled SROCC / PLCC"
        + " | d mean SROCC [95 %] | d pooled SROCC [95 %] | paper PLCC | scoring s |",
        "|---" * (len(sources) + 10) + "|",
    ]
    base = results[CANONICAL]["mean"]["PLCC"]

    def delta(r, key):
        return f"{r[key]['SROCC'] - results[CANONICAL][key]['SROCC']:+.3f}"

    def ci(name, key):
        lo, hi = intervals[name][key]
        return f"{lo:+.3f}, {hi:+.3f}"

    for name, (options, _) in CONDITIONS.items():
        r = results[name]
        cells = [f"{r[s]['SROCC']:.3f} / {r[s]['PLCC']:.3f}" for s in sources]
        paper = PAPER_PLCC.get(name)
        lines.append(
            f"| {name} | `{' '.join(options) or '(none)'}` | " + " | ".join(cells)
            + f" | {r['mean']['SROCC']:.3f} | {r['mean']['PLCC']:.3f} | {r['mean']['PLCC'] - base:+.3f}"
            + f" | {r['pooled']['SROCC']:.3f} / {r['pooled']['PLCC']:.3f}"
            + f" | {delta(r, 'mean')} [{ci(name, 'd_mean')}] | {delta(r, 'pooled')} [{ci(name, 'd_pooled')}]"
            + f" | {paper if paper else ''} | {seconds[name]:.0f} |"
        )
    path.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"{n_stimuli} stimuli; command: {command}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--work", type=Path, default=Path("/tmp/robustness"), help="dataset and scores (resumable)")
    p.add_argument("--out", type=Path, default=REPO / "bench" / "robustness", help="table.md and robustness.png")
    p.add_argument("--tmqa", default=str(REPO / "target" / "release" / "tmqa"))
    p.add_argument("--shared", type=Path, default=REPO.parent / "shared")
    p.add_argument("--only", nargs="*", help="score only these conditions (default: all)")
    args = p.parse_args()
    models, mos_csv = args.shared / "models", args.shared / "data" / "tmqa" / "tmqa_mos.csv"
    if not models.is_dir() or not mos_csv.is_file():
        sys.exit(f"skipped: {models} or {mos_csv} is missing (the bench needs ../shared)")
    root = args.work / "dataset"
    root.mkdir(parents=True, exist_ok=True)
    subset, labels = build_subset(args.tmqa, models, root, mos_csv)
    chosen = read_csv(subset)
    hrc_of = {r["stimulus"]: tuple(int(r[k]) for k in HRC_KEYS) for r in chosen}
    results, seconds, rows_of = {}, {}, {}
    for name, (options, _) in CONDITIONS.items():
        if args.only and name not in args.only:
            continue
        scores, seconds[name] = score_condition(args.tmqa, subset, name, options)
        rows = [dict(r, hrc=hrc_of[r["stimulus"]]) for r in read_csv(scores) if r["stimulus"] in hrc_of]
        assert len(rows) == len(chosen), f"{scores}: {len(rows)} of {len(chosen)} stimuli scored"
        rows_of[name] = rows
        c = correlations(rows, labels)
        c["mean"] = {k: float(np.mean([c[s][k] for s in SOURCES])) for k in ("SROCC", "PLCC")}
        results[name] = c
    if args.only:
        return
    args.out.mkdir(parents=True, exist_ok=True)
    intervals = paired_bootstrap(rows_of, labels)
    write_markdown(args.out / "table.md", results, intervals, seconds, len(chosen), " ".join(sys.argv))
    figure(results, intervals, args.out / "robustness.png")


if __name__ == "__main__":
    main()
