"""Datasets: MOS tables, the authors' patchified layout, and the patch sampling rule.

The authors' layout (paper section 5), under one ROOT:
    ROOT/References_patches_withVP_threth0.6/<Model>_Ref_P<i>.png
    ROOT/PlaylistsStimuli_patches_withVP_threth0.6/<stimulus>_P<i>.png
and CSVs with columns "Model","stimulus","MOS","VP1","VP2","VP3","VP4","TotalPatches"
(MOS normalised to [0, 1], 0 = imperceptible). P<i> numbers the patches of the 4 views in
order, main view first: view v holds P(1 + VP1 + .. + VP(v-1)) .. P(VP1 + .. + VPv).
`patchify` (below) writes tmqa renders into the same layout, so both train the same way.
"""
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from PIL import Image

from . import patches as P
from .contract import VIEW_INDEPENDENT_VIEWS

REF_DIR = "References_patches_withVP_threth0.6"
STIM_DIR = "PlaylistsStimuli_patches_withVP_threth0.6"
N_VIEWS = VIEW_INDEPENDENT_VIEWS


def normalise_mos(raw):
    """DSIS 5 (imperceptible) .. 1 (very annoying) -> 0 .. 1: (5 - MOS) / 4."""
    return (5.0 - np.asarray(raw, dtype=np.float64)) / 4.0


@dataclass
class Stimulus:
    stimulus: str
    model: str
    mos: float                      # normalised, 0 = imperceptible .. 1 = very annoying
    vp: list = field(default_factory=lambda: [0] * N_VIEWS)  # patches kept per view
    ci: float = float("nan")        # 95% CI of the normalised MOS, when known
    fold: int = -1

    def patch_ids(self, views) -> list[list[int]]:
        """1-based patch numbers P<i> of each requested view (0 = main view)."""
        out = []
        for v in views:
            start = sum(self.vp[:v])
            out.append(list(range(start + 1, start + self.vp[v] + 1)))
        return out


def _f(row, *names, default=None):
    for n in names:
        if n in row and row[n] not in ("", None):
            return row[n]
    return default


def read_mos_table(path) -> dict[str, Stimulus]:
    """Any of the MOS CSVs at hand, keyed by stimulus, MOS normalised to [0, 1]:
    - the authors' fold CSVs (MOS already normalised, VP1..VP4; optional CI column),
    - TMQ_MOS_raw.csv (raw 1..5 MOS and CI -> (5 - MOS)/4 and CI/4),
    - tmqa_mos.csv (mos normalised, mos_ci95 in raw units -> /4, model, test_fold),
    - a generic CSV with `stimulus` and `mos` (normalised) or `mos_raw` (1..5), optional
      `ci` / `ci_raw`, `model`, `fold`.
    """
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    cols = set(rows[0])
    raw_file = "MOS" in cols and "CI" in cols and "VP1" not in cols  # TMQ_MOS_raw.csv
    out = {}
    for r in rows:
        name = _f(r, "stimulus")
        if raw_file:
            mos, ci = normalise_mos(float(r["MOS"])), float(r["CI"]) / 4.0
        elif "mos" in cols:
            mos = float(r["mos"])
            ci = float(_f(r, "mos_ci95", "ci_raw", default="nan")) / 4.0
            if "ci" in cols:
                ci = float(_f(r, "ci", default="nan"))
        elif "mos_raw" in cols:
            mos = float(normalise_mos(float(r["mos_raw"])))
            ci = float(_f(r, "ci_raw", default="nan")) / 4.0
        else:
            mos = float(r["MOS"])
            ci = float(_f(r, "CI", "ci", default="nan"))
        vp = [int(float(_f(r, f"VP{k}", f"vp{k}", default=0))) for k in range(1, N_VIEWS + 1)]
        out[name] = Stimulus(name, _f(r, "Model", "model", default=""), float(mos), vp, float(ci),
                             int(float(_f(r, "test_fold", "fold", default=-1))))
    return out


def sample_patches(n_available: int, n_p: int, rng: np.random.Generator) -> np.ndarray:
    """The authors' rule: floor(n_p / n) full passes over the n patches, then n_p mod n
    drawn at random without replacement (so n_p draws in all; n > n_p gives n_p at random)."""
    full, rest = divmod(n_p, n_available)
    idx = np.tile(np.arange(n_available), full)
    return np.concatenate([idx, rng.choice(n_available, size=rest, replace=False)])


class PatchStore:
    """Reads (and caches) the 64x64 patch PNGs of the authors' layout as float tensors."""

    def __init__(self, root, ref_dir=REF_DIR, stim_dir=STIM_DIR, cache_limit=200_000):
        self.root, self.ref_dir, self.stim_dir = Path(root), ref_dir, stim_dir
        self.cache, self.cache_limit = {}, cache_limit

    def _load(self, path: Path) -> np.ndarray:
        a = self.cache.get(path)
        if a is None:
            try:
                a = np.asarray(Image.open(path).convert("RGB"), dtype=np.uint8)
            except FileNotFoundError:
                raise FileNotFoundError(f"patch file missing: {path}") from None
            if a.shape != (P.PATCH, P.PATCH, 3):
                raise ValueError(f"{path}: patch is {a.shape}, expected {(P.PATCH, P.PATCH, 3)}")
            if len(self.cache) < self.cache_limit:
                self.cache[path] = a
        return a

    def ref(self, s: Stimulus, i: int) -> np.ndarray:
        return self._load(self.root / self.ref_dir / f"{s.model}_Ref_P{i}.png")

    def dist(self, s: Stimulus, i: int) -> np.ndarray:
        return self._load(self.root / self.stim_dir / f"{s.stimulus}_P{i}.png")

    def pair(self, s: Stimulus, ids) -> tuple[torch.Tensor, torch.Tensor]:
        ref = np.stack([self.ref(s, i) for i in ids])
        dist = np.stack([self.dist(s, i) for i in ids])
        return torch.from_numpy(P.to_tensor_array(ref)), torch.from_numpy(P.to_tensor_array(dist))


def read_split(csv_path, mos_table=None) -> list[Stimulus]:
    """A fold CSV (authors' columns) in file order; CI joined from mos_table when given."""
    stims = list(read_mos_table(csv_path).values())
    if mos_table:
        for s in stims:
            if s.stimulus in mos_table and math.isnan(s.ci):
                s.ci = mos_table[s.stimulus].ci
    return stims


# ------------------------------------------------------------------ tmqa renders -> layout

def patchify(renders_csv, out_root, min_coverage=P.MIN_COVERAGE) -> Path:
    """Cut tmqa renders into the authors' layout with the CLI's patch rules.

    renders_csv, the renders table (not a `tmqa dataset` stimuli table), has the columns
    (paths relative to the CSV's folder):
        stimulus, model, mos | mos_raw, [ci | ci_raw], [view], ref_image, image, mask
    one row per stimulus and view (view 0 = main view, at most 4 views); `mask` is the
    REFERENCE's object mask render (value >= the contract's mask_threshold = object; alpha
    used if present).
    Writes out_root/<REF_DIR>, out_root/<STIM_DIR> and out_root/dataset.csv (the authors'
    columns plus CI). Returns the CSV path."""
    renders_csv = Path(renders_csv)
    base = renders_csv.parent
    with open(renders_csv, newline="") as f:
        rows = list(csv.DictReader(f))
    need = {"stimulus", "model", "ref_image", "image", "mask"}
    if not rows or need - set(rows[0]):
        raise ValueError(f"{renders_csv}: needs columns {sorted(need)} and mos or mos_raw")
    out_root = Path(out_root)
    (out_root / REF_DIR).mkdir(parents=True, exist_ok=True)
    (out_root / STIM_DIR).mkdir(parents=True, exist_ok=True)
    mos = read_mos_table(renders_csv)
    # positions per (model, view) from the reference mask; reference patches written once
    positions, offsets, refs = {}, {}, {}
    for r in rows:
        key = (r["model"], int(r.get("view") or 0))
        if key[1] >= N_VIEWS:
            raise ValueError(f"view {key[1]} of {r['stimulus']}: at most {N_VIEWS} views")
        src = (r["ref_image"], r["mask"])
        if key in refs and refs[key] != src:
            raise ValueError(f"model {key[0]} view {key[1]}: rows disagree on ref_image/mask")
        if key not in refs:
            refs[key] = src
            positions[key] = P.kept_positions(P.load_mask(base / r["mask"]), min_coverage)
    for model in sorted({m for m, _ in positions}):
        off = 0
        for v in range(N_VIEWS):
            offsets[(model, v)] = off
            if (model, v) in positions:
                ref = P.load_rgb(base / refs[(model, v)][0])
                for j, patch in enumerate(P.cut(ref, positions[(model, v)])):
                    Image.fromarray(patch).save(out_root / REF_DIR / f"{model}_Ref_P{off + j + 1}.png")
                off += len(positions[(model, v)])
    vp = {}
    for r in rows:
        key = (r["model"], int(r.get("view") or 0))
        img = P.load_rgb(base / r["image"])
        for j, patch in enumerate(P.cut(img, positions[key])):
            Image.fromarray(patch).save(out_root / STIM_DIR / f"{r['stimulus']}_P{offsets[key] + j + 1}.png")
        vp.setdefault(r["stimulus"], [0] * N_VIEWS)[key[1]] = len(positions[key])
    out_csv = out_root / "dataset.csv"
    with open(out_csv, "w", newline="") as f:
        w = csv.writer(f, quoting=csv.QUOTE_NONNUMERIC)
        w.writerow(["Model", "stimulus", "MOS", "VP1", "VP2", "VP3", "VP4", "TotalPatches", "CI"])
        for name, counts in vp.items():
            s = mos[name]
            per_model = [len(positions.get((s.model, v), [])) for v in range(N_VIEWS)]
            if counts != per_model:
                raise ValueError(f"{name}: rendered views {counts} differ from its model's {per_model}")
            w.writerow([s.model, name, s.mos, *per_model, sum(per_model), s.ci])
    return out_csv
