"""Reference values for tmqa-metric's baseline and SI tests (development tool, not run by CI).

Writes small PNG image pairs and `image_metrics.json` with the values trusted tools give on
them, so the Rust tests compare against committed numbers and need no Python:
- PSNR, SSIM: scikit-image (`peak_signal_noise_ratio`, `structural_similarity` with
  gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=255,
  channel_axis=-1);
- MS-SSIM: a float64 NumPy transcription of pytorch-msssim's `ms_ssim` (this venv has no
  torch), whose single-scale part is checked against scikit-image's SSIM below; the values
  are checked against pytorch-msssim itself by python/train/tests/test_baseline_vectors.py;
- SI: VQEG siti-tools' legacy `SiTiCalculator.si` on the BT.601 luma (rounded to 8 bits,
  cast to float) of each image.

Run with the tmqa-dev virtual environment: python make_vectors.py (from this directory).
Pinned: scikit-image 0.26.0, siti-tools 0.6.0, numpy, scipy, Pillow.
"""
import io
import json

import numpy as np
from PIL import Image
from scipy import ndimage
from siti_tools.siti import SiTiCalculator
from skimage import data
from skimage.metrics import peak_signal_noise_ratio, structural_similarity

WEIGHTS = np.array([0.0448, 0.2856, 0.3001, 0.2363, 0.1333])
C1, C2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2


def gauss_valid(x):
    r = np.arange(11) - 5
    g = np.exp(-(r ** 2) / (2 * 1.5 ** 2))
    g /= g.sum()
    x = ndimage.correlate1d(x, g, axis=1, mode="constant")[:, 5:-5]
    return ndimage.correlate1d(x, g, axis=0, mode="constant")[5:-5, :]


def ssim_cs(x, y):
    mx, my = gauss_valid(x), gauss_valid(y)
    vx = gauss_valid(x * x) - mx * mx
    vy = gauss_valid(y * y) - my * my
    cxy = gauss_valid(x * y) - mx * my
    cs = (2 * cxy + C2) / (vx + vy + C2)
    return (((2 * mx * my + C1) / (mx * mx + my * my + C1)) * cs).mean(), cs.mean()


def avg_pool_2(x):
    ph, pw = x.shape[0] % 2, x.shape[1] % 2
    x = np.pad(x, ((ph, ph), (pw, pw)))
    h, w = (x.shape[0] - 2) // 2 + 1, (x.shape[1] - 2) // 2 + 1
    x = x[: 2 * h, : 2 * w]
    return x.reshape(h, 2, w, 2).mean(axis=(1, 3))


def ms_ssim(a, b):
    vals = []
    for c in range(3):
        x, y = a[..., c], b[..., c]
        terms = []
        for level in range(5):
            s, cs = ssim_cs(x, y)
            if level < 4:
                terms.append(max(cs, 0.0))
                x, y = avg_pool_2(x), avg_pool_2(y)
            else:
                terms.append(max(s, 0.0))
        vals.append(np.prod(np.array(terms) ** WEIGHTS))
    return float(np.mean(vals))


def luma(rgb):
    r, g, b = (rgb[..., i].astype(np.int64) for i in range(3))
    return ((299 * r + 587 * g + 114 * b + 500) // 1000).astype(np.uint8)


def jpeg(img, quality):
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="JPEG", quality=quality)
    return np.array(Image.open(buf).convert("RGB"))


def main():
    rng = np.random.default_rng(7)
    astronaut = data.astronaut()
    ref = astronaut[40:230, 150:370]  # 190 x 220, both sides > 160 for five MS-SSIM scales
    odd = astronaut[300:471, 101:304]  # 171 x 203: odd sides exercise the pooling padding
    pairs = {
        "noise": (ref, np.clip(ref + rng.normal(0, 12, ref.shape), 0, 255).astype(np.uint8)),
        "blur": (ref, ndimage.gaussian_filter(ref, sigma=(1.2, 1.2, 0)).astype(np.uint8)),
        "jpeg_odd": (odd, jpeg(odd, 15)),
    }
    out = {"pairs": []}
    for name, (a, b) in pairs.items():
        Image.fromarray(a).save(f"{name}_ref.png")
        Image.fromarray(b).save(f"{name}_dist.png")
        af, bf = a.astype(np.float64), b.astype(np.float64)
        ssim = structural_similarity(a, b, gaussian_weights=True, sigma=1.5, use_sample_covariance=False,
                                     data_range=255, channel_axis=-1)
        own = np.mean([ssim_cs(af[..., c], bf[..., c])[0] for c in range(3)])
        assert abs(own - ssim) < 1e-12, (own, ssim)
        out["pairs"].append({
            "name": name,
            "psnr": float(peak_signal_noise_ratio(a, b, data_range=255)),
            "ssim": float(ssim),
            "ms_ssim": ms_ssim(af, bf),
            "si_ref": float(SiTiCalculator.si(luma(a).astype(np.float64))),
            "si_dist": float(SiTiCalculator.si(luma(b).astype(np.float64))),
        })
    with open("image_metrics.json", "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
