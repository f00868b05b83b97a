"""The transfer training set: the TMQA subjective scores carried over to other real scans.

The TMQA stimulus images are not available, but their scores and distortion parameters are
(`tmqa_mos.csv`: 3000 rated stimuli, 2160 distinct HRCs = (lod, qp, qt, ts, tq)). An HRC
can be applied to any source, so for each source we make the stimuli of a stratified sample
of the rated HRCs with `tmqa dataset`, render and score them with `tmqa score --manifest`
(the CLI's own renders, patch rule and whole-render measures), and label each with the
normalised MOS of the rated stimuli of that HRC (their mean where it was rated on several
sources). The labels keep the HRC's parameters, not its content: a source's own effect on
the MOS (34% of the variance in TMQA) is not in them.

Output, under OUT:
    dataset/                        `tmqa dataset` of every source (the authors' layout)
    dataset/transfer_manifest.csv   the sampled stimuli (the manifest's columns)
    dataset/transfer_manifest_scores.csv   `tmqa score --manifest --metrics` results
    renders/                        main-view renders (and each reference's mask)
    References_patches_withVP_threth0.6/, PlaylistsStimuli_patches_withVP_threth0.6/
                                    the authors' patch layout, K positions per source
    dataset.csv                     the authors' CSV columns (+ CI): `tmqa_train train` reads it
    patches.csv                     model, patch number, x, y, coverage of every patch
    measures.csv                    per stimulus: source, HRC, label, the CLI's scores and measures
"""
import csv
import math
import subprocess
from collections import defaultdict
from pathlib import Path

import numpy as np
from PIL import Image

from . import patches as P
from .contract import conditions, contract
from .data import REF_DIR, STIM_DIR

HRC_KEYS = ("lod", "qp", "qt", "ts", "tq")
MEASURES = tuple(contract()["fusion_graph"]["measures"])
SILHOUETTE_COVERAGE = contract()["patches"]["silhouette_coverage"]


def rated_hrcs(mos_csv) -> dict[tuple, dict]:
    """HRC -> {mos (normalised, mean over the sources it was rated on), ci, n_sources}."""
    groups = defaultdict(list)
    with open(mos_csv, newline="") as f:
        for r in csv.DictReader(f):
            groups[tuple(int(r[k]) for k in HRC_KEYS)].append((float(r["mos"]), float(r["mos_ci95"]) / 4.0))
    out = {}
    for hrc, rows in groups.items():
        mos = np.array([m for m, _ in rows])
        ci = np.array([c for _, c in rows])
        # the mean of k independent MOS has a CI sqrt(sum ci^2) / k
        out[hrc] = {"mos": float(mos.mean()), "ci": float(math.sqrt((ci ** 2).sum()) / len(rows)),
                    "n_sources": len(rows)}
    return out


def stratified_sample(hrcs: list[tuple], n: int, seed: int) -> list[tuple]:
    """n HRCs drawn without replacement, stratified by (qp, qt), the two parameters that
    explain most of the MOS after the source (the paper's data: 19% and 13% of the
    variance): each (qp, qt) cell gives its proportional share (largest remainders), drawn
    at random within the cell. All of them when n >= len(hrcs)."""
    if n >= len(hrcs):
        return sorted(hrcs)
    rng = np.random.default_rng(seed)
    cells = defaultdict(list)
    for h in sorted(hrcs):
        cells[(h[1], h[2])].append(h)
    keys = sorted(cells)
    exact = np.array([len(cells[k]) * n / len(hrcs) for k in keys])
    take = np.floor(exact).astype(int)
    for i in np.argsort(-(exact - take), kind="stable")[: n - take.sum()]:
        take[i] += 1
    out = []
    for k, t in zip(keys, take):
        idx = rng.choice(len(cells[k]), size=t, replace=False)
        out += [cells[k][i] for i in sorted(idx)]
    return sorted(out)


def find_sources(models_dir) -> list[tuple[str, Path]]:
    """(name, mesh) of every source folder: its OBJ (the shared models' layout)."""
    out = []
    for d in sorted(Path(models_dir).iterdir()):
        objs = sorted(d.glob("*.obj")) if d.is_dir() else []
        if objs:
            out.append((d.name, objs[0]))
    return out


def _run(cmd):
    print("$", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True)


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def make(out, sources, mos_csv, tmqa="tmqa", per_source=800, patches_per_source=16, seed=0,
         min_coverage=SILHOUETTE_COVERAGE):
    """Builds the whole set (see the module doc); rerunning resumes (both tmqa commands do)."""
    out = Path(out)
    root, renders = out / "dataset", out / "renders"
    root.mkdir(parents=True, exist_ok=True)
    renders.mkdir(parents=True, exist_ok=True)
    labels = rated_hrcs(mos_csv)
    # the sub-grid of the rated levels (the paper's whole grid for tmqa_mos.csv)
    levels = [f"--{k}={','.join(str(v) for v in sorted({h[i] for h in labels}))}" for i, k in enumerate(HRC_KEYS)]
    _run([tmqa, "dataset", *[f"{n}={p}" for n, p in sources], "-o", root, *levels])

    manifest = _read_csv(root / conditions()["dataset"]["stimuli_table"])
    header = list(manifest[0])
    by_key = {(r["model"], tuple(int(r[k]) for k in HRC_KEYS)): r for r in manifest}
    chosen = []
    for i, (name, _) in enumerate(sources):
        for hrc in stratified_sample(list(labels), per_source, seed * 1000 + i):
            chosen.append(by_key[(name, hrc)])
    sub = root / "transfer_manifest.csv"
    with open(sub, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=header)
        w.writeheader()
        w.writerows(chosen)
    _run([tmqa, "score", "--manifest", sub, "--metrics", "--model", "lpips-alex", "--save-renders", renders])
    scores = {r["stimulus"]: r for r in _read_csv(root / "transfer_manifest_scores.csv")}
    write_layout(out, chosen, scores, labels, renders, patches_per_source, seed, min_coverage)
    return out


def write_layout(out, chosen, scores, labels, renders, k, seed, min_coverage):
    """Patches, dataset.csv, patches.csv and measures.csv from the renders and scores."""
    out = Path(out)
    (out / REF_DIR).mkdir(exist_ok=True)
    (out / STIM_DIR).mkdir(exist_ok=True)
    positions = {}
    with open(out / "patches.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["model", "patch", "x", "y", "coverage"])
        for i, model in enumerate(sorted({r["model"] for r in chosen})):
            mask = P.load_mask(renders / f"{model}_ref_v0_mask.png")
            grid = [(x, y, P.coverage(mask, x, y)) for (x, y) in P.grid(mask.shape[1], mask.shape[0])]
            grid = [g for g in grid if g[2] >= min_coverage]
            rng = np.random.default_rng([seed, i])
            pick = sorted(rng.choice(len(grid), size=min(k, len(grid)), replace=False))
            positions[model] = [grid[j] for j in pick]
            ref = P.load_rgb(renders / f"{model}_ref_v0.png")
            for n, (x, y, c) in enumerate(positions[model], start=1):
                w.writerow([model, n, x, y, f"{c:.6f}"])
                target = out / REF_DIR / f"{model}_Ref_P{n}.png"
                if not target.exists():
                    Image.fromarray(ref[y:y + P.PATCH, x:x + P.PATCH]).save(target)
    with open(out / "dataset.csv", "w", newline="") as fd, open(out / "measures.csv", "w", newline="") as fm:
        wd = csv.writer(fd, quoting=csv.QUOTE_NONNUMERIC)
        wd.writerow(["Model", "stimulus", "MOS", "VP1", "VP2", "VP3", "VP4", "TotalPatches", "CI"])
        wm = csv.writer(fm)
        wm.writerow(["stimulus", "model", *HRC_KEYS, "mos", "ci", "n_sources", "lpips_alex", "psnr", "ssim",
                     "ms_ssim", *MEASURES])
        for r in chosen:
            name, model = r["stimulus"], r["model"]
            hrc = tuple(int(r[k]) for k in HRC_KEYS)
            lab = labels[hrc]
            pos = positions[model]
            if not (out / STIM_DIR / f"{name}_P{len(pos)}.png").exists():
                img = P.load_rgb(renders / f"{name}_v0.png")
                for n, (x, y, _) in enumerate(pos, start=1):
                    Image.fromarray(img[y:y + P.PATCH, x:x + P.PATCH]).save(out / STIM_DIR / f"{name}_P{n}.png")
            wd.writerow([model, name, lab["mos"], len(pos), 0, 0, 0, len(pos), lab["ci"]])
            s = scores[name]
            wm.writerow([name, model, *hrc, f"{lab['mos']:.8g}", f"{lab['ci']:.8g}", lab["n_sources"], s["score"],
                         s["psnr"], s["ssim"], s["ms_ssim"], *[s[m] for m in MEASURES]])


def read_patch_coverage(path) -> dict[str, list[float]]:
    """patches.csv -> model -> coverage of its patches P1..Pk, in order."""
    out = defaultdict(list)
    for r in _read_csv(path):
        out[r["model"]].append(float(r["coverage"]))
    return dict(out)


def score_view_subsets(out, tmqa="tmqa", per_source=100, seed=3):
    """The view comparison of bench/fidelity.py: `per_source` sampled stimuli of each source
    scored again with `--view auto` and with `--views 4` (results beside the two manifests,
    DATA/dataset/transfer_view_auto_scores.csv and transfer_views_4_scores.csv)."""
    import random
    root = Path(out) / "dataset"
    rows = _read_csv(root / "transfer_manifest.csv")
    by_model = defaultdict(list)
    for r in rows:
        by_model[r["model"]].append(r)
    rng = random.Random(seed)
    pick = []
    for model in sorted(by_model):
        pick += sorted(rng.sample(by_model[model], per_source), key=lambda r: r["stimulus"])
    for name, view in (("transfer_view_auto.csv", ["--view", "auto"]), ("transfer_views_4.csv", ["--views", "4"])):
        with open(root / name, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
            w.writeheader()
            w.writerows(pick)
        _run([tmqa, "score", "--manifest", root / name, "--metrics", "--model", "lpips-alex", *view])
