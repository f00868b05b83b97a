"""Synthetic rated stimuli for the learning test: procedural source images, distortions of
known strength (blur, noise, JPEG) and a MOS that rises with the strength."""
import csv
import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageFilter

LEVEL_MOS = [0.15, 0.35, 0.6, 0.85]
DISTORTIONS = {
    "blur": [0.6, 1.2, 2.0, 3.2],      # Gaussian sigma, px
    "noise": [6, 12, 24, 42],          # Gaussian noise sd, 8-bit levels
    "jpeg": [50, 22, 10, 4],           # JPEG quality
}


def source_image(seed: int, size: int) -> np.ndarray:
    """Sinusoid gratings, colour blobs, hard-edged shapes and fine texture."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    img = np.zeros((size, size, 3))
    for _ in range(6):
        f, th, ph = rng.uniform(2, 18), rng.uniform(0, np.pi), rng.uniform(0, 2 * np.pi)
        img += rng.uniform(0.1, 0.4, 3) * np.sin(2 * np.pi * f * (x * np.cos(th) + y * np.sin(th)) + ph)[..., None]
    for _ in range(8):
        cx, cy, r = rng.uniform(0, 1, 2).tolist() + [rng.uniform(0.05, 0.25)]
        inside = ((x - cx) ** 2 + (y - cy) ** 2 < r * r) if rng.random() < 0.5 else \
            ((np.abs(x - cx) < r) & (np.abs(y - cy) < r * 0.6))
        img[inside] = rng.uniform(-1, 1, 3)
    img += rng.normal(0, 0.12, img.shape)
    img = (img - img.min()) / (np.ptp(img) + 1e-9)
    return (img * 255).round().astype(np.uint8)


def distort(img: np.ndarray, kind: str, strength, seed: int) -> np.ndarray:
    if kind == "blur":
        return np.asarray(Image.fromarray(img).filter(ImageFilter.GaussianBlur(strength)))
    if kind == "noise":
        n = np.random.default_rng(seed).normal(0, strength, img.shape)
        return np.clip(img + n, 0, 255).round().astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, "JPEG", quality=int(strength))
    return np.asarray(Image.open(buf).convert("RGB"))


def make_dataset(root, n_sources: int, size: int = 128, seed0: int = 100) -> Path:
    """Renders + full masks + the renders table `tmqa_train patchify` reads."""
    root = Path(root)
    (root / "img").mkdir(parents=True, exist_ok=True)
    mask = np.full((size, size), 255, np.uint8)
    Image.fromarray(mask).save(root / "img" / "mask.png")
    rows = []
    for s in range(n_sources):
        model = f"src{s:02d}"
        ref = source_image(seed0 + s, size)
        Image.fromarray(ref).save(root / "img" / f"{model}_ref.png")
        for kind, levels in DISTORTIONS.items():
            for lv, strength in enumerate(levels):
                name = f"{model}_{kind}{lv}"
                Image.fromarray(distort(ref, kind, strength, seed0 * 1000 + s * 31 + lv)).save(root / "img" / f"{name}.png")
                rows.append([name, model, LEVEL_MOS[lv], 0, f"img/{model}_ref.png", f"img/{name}.png", "img/mask.png"])
    renders = root / "renders.csv"
    with open(renders, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["stimulus", "model", "mos", "view", "ref_image", "image", "mask"])
        w.writerows(rows)
    return renders
