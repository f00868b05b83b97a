"""Torch test vectors for the Rust side (format documented in contract/CONTRACT.md)."""
import json
from pathlib import Path

import numpy as np
import torch
from PIL import Image

from .contract import FEATURE_NAMES, PATCH, contract, shared_dir

FULL_FEATURES_FOR = 2  # full feature arrays for the first patches only (file size)


def vector_patches():
    """uint8 HWC patches: the LPIPS example images (when shared/ is there) + seeded random ones."""
    names, pats = [], []
    sd = shared_dir()
    if sd and (sd / "data" / "lpips" / "ex_ref.png").is_file():
        for n in ("ex_ref", "ex_p0", "ex_p1"):
            names.append(n)
            pats.append(np.asarray(Image.open(sd / "data" / "lpips" / f"{n}.png").convert("RGB"), np.uint8))
    rng = np.random.default_rng(20230601)
    base = rng.integers(0, 256, (PATCH, PATCH, 3), dtype=np.uint8)
    names.append("random_seed20230601")
    pats.append(base)
    noisy = np.clip(base.astype(np.int16) + rng.integers(-40, 41, base.shape), 0, 255).astype(np.uint8)
    names.append("random_seed20230601_noisy")
    pats.append(noisy)
    return names, np.stack(pats)


def _r(a, digits=9):
    return [float(f"{v:.{digits}g}") for v in np.asarray(a, np.float64).ravel()]


@torch.no_grad()
def make_vectors(model, meta: dict, path):
    from .patches import to_tensor_array
    names, u8 = vector_patches()
    x = torch.from_numpy(to_tensor_array(u8))
    feats = model.features(x)
    idx = {n: i for i, n in enumerate(names)}
    pairs = [(a, b) for a, b in [("ex_ref", "ex_p0"), ("ex_ref", "ex_p1"), ("ex_ref", "ex_ref"),
                                 ("random_seed20230601", "random_seed20230601_noisy"),
                                 ("ex_p0", "random_seed20230601")] if a in idx and b in idx]
    ri = torch.tensor([idx[a] for a, _ in pairs])
    di = torch.tensor([idx[b] for _, b in pairs])
    dist = model.heads([f[ri] for f in feats], [f[di] for f in feats])
    rng = np.random.default_rng(7)
    doc = {
        "format": "tmqa-vectors-1",
        "model": {k: meta[k] for k in ("name", "version", "description")},
        "contract_version": int(meta.get("tmqa.contract", contract()["contract_version"])),
        "patch_encoding": "patches_u8[i] is HWC uint8 RGB, row-major (y, x, c); the model input is "
                          "float32 NCHW with value v / 127.5 - 1",
        "patch_names": names,
        "patch_shape_hwc": [PATCH, PATCH, 3],
        "patches_u8": [p.ravel().tolist() for p in u8],
        "features": {},
        "pairs": [{"ref": a, "dist": b, "distance": float(d)} for (a, b), d in zip(pairs, dist.tolist())],
        "tolerance": {"features_abs": 1e-5, "distance_abs": 1e-5},
    }
    for name, f in zip(FEATURE_NAMES, feats):
        a = f.numpy()
        n, c, h, w = a.shape
        samples = [[int(rng.integers(c)), int(rng.integers(h)), int(rng.integers(w))] for _ in range(16)]
        doc["features"][name] = {
            "shape_chw": [c, h, w],
            "sum": [float(a[i].astype(np.float64).sum()) for i in range(n)],
            "sum_sq": [float((a[i].astype(np.float64) ** 2).sum()) for i in range(n)],
            "samples_chw": samples,
            "sample_values": [_r([a[i, s[0], s[1], s[2]] for s in samples]) for i in range(n)],
            "full": {names[i]: _r(a[i]) for i in range(min(FULL_FEATURES_FOR, n))},
        }
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(doc, separators=(",", ":")))
    print(f"wrote {path} ({Path(path).stat().st_size / 1e6:.2f} MB): " +
          ", ".join(f"d({p['ref']},{p['dist']})={p['distance']:.6f}" for p in doc["pairs"]))
    return doc
