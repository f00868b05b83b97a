#!/usr/bin/env python3
"""Texture checks for tmqa against Pillow (dev script; not needed by the tests).

  texture_compare.py vectors OUT_DIR
      Writes the vectors crates/tmqa-distort/tests/texture.rs checks: Pillow's LANCZOS
      resizes and JPEG files of a deterministic test image (the same formula is in the test).

  texture_compare.py models TMQA [MODEL_DIR...]
      For each shared model's texture and each paper (TS, TQ): `tmqa distort --ts --tq` vs
      Pillow's `convert('RGB').resize((TS, TS), Image.LANCZOS).save(quality=TQ)`: PSNR of the
      decoded pixels and the size ratio; and the resize alone (tmqa's lossless PNG vs Pillow's
      resize), whose only difference is the decoding of the source JPEG.

Run with the dev venv: /root/.venvs/tmqa-dev/bin/python bench/texture_compare.py ...
"""
import io
import json
import os
import subprocess
import tempfile

import cli_modes  # bench/cli_modes.py, beside this script
import numpy as np
import PIL
from PIL import Image

with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "contract", "conditions.json")) as f:
    _GRID = json.load(f)["grid"]
SIZES, QUALITIES = _GRID["ts"], _GRID["tq"]


def test_image(w=97, h=83):
    """The deterministic RGB image the Rust test builds too."""
    y, x = np.mgrid[0:h, 0:w]
    r = (x * 7 + y * 3) % 256
    g = ((x ^ y) * 5) % 256
    b = (x * y) % 256
    return Image.fromarray(np.stack([r, g, b], axis=-1).astype(np.uint8), "RGB")


def jpeg_bytes(image, quality):
    buf = io.BytesIO()
    image.save(buf, format="JPEG", quality=quality)
    return buf.getvalue()


def write_vectors(out_dir):
    image = test_image()
    os.makedirs(out_dir, exist_ok=True)
    for w, h in [(40, 40), (30, 60), (97, 40)]:
        with open(os.path.join(out_dir, f"pillow_lanczos_{w}x{h}.rgb"), "wb") as f:
            f.write(image.resize((w, h), Image.LANCZOS).tobytes())
    for q in [90, 75, 25, 10]:
        with open(os.path.join(out_dir, f"pillow_q{q}.jpg"), "wb") as f:
            f.write(jpeg_bytes(image, q))
    with open(os.path.join(out_dir, "pillow_vectors.txt"), "w") as f:
        f.write(f"Pillow {PIL.__version__} LANCZOS resizes (raw RGB) and JPEG (save(quality=Q)) of the 97x83 test image; "
                "written by bench/texture_compare.py vectors\n")
    print("wrote", out_dir)


def psnr(a, b):
    mse = np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0**2 / mse)


def tmqa_distort(tmqa, src, out, **params):
    cmd = [tmqa, "distort", src, "-o", out, "--json", "--name", "m"]
    for key, value in params.items():
        cmd += ["--" + key, str(value)]
    return json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)


def texture_of(obj_dir):
    files = [f for f in os.listdir(obj_dir) if f.endswith((".jpg", ".png"))]
    return os.path.join(obj_dir, sorted(files)[0])


def source_texture(model_dir):
    mtls = [f for f in os.listdir(model_dir) if f.endswith(".mtl")]
    for line in open(os.path.join(model_dir, mtls[0])):
        if line.strip().startswith("map_Kd"):
            return os.path.join(model_dir, line.split()[-1])
    return None


def compare_models(tmqa, model_dirs):
    print("| model | TS | TQ | PSNR vs Pillow (dB) | tmqa bytes | Pillow bytes | size diff | resize-only max diff |")
    print("|---|---|---|---|---|---|---|---|")
    worst_psnr, worst_size = float("inf"), 0.0
    for d in model_dirs:
        objs = sorted(x for x in os.listdir(d) if x.endswith(".obj"))
        if not objs:
            continue
        tex = source_texture(d)
        if tex is None:
            continue
        src = os.path.join(d, objs[0])
        name = os.path.basename(d.rstrip("/"))
        source = Image.open(tex).convert("RGB")
        with tempfile.TemporaryDirectory() as tmp:
            for ts in SIZES:
                resized = source.resize((ts, ts), Image.LANCZOS)
                out = os.path.join(tmp, f"r{ts}")
                tmqa_distort(tmqa, src, out, ts=ts)
                ours = Image.open(texture_of(out)).convert("RGB")
                resize_diff = int(np.abs(np.asarray(ours, np.int16) - np.asarray(resized, np.int16)).max())
                for tq in QUALITIES:
                    ref = jpeg_bytes(resized, tq)
                    out = os.path.join(tmp, f"j{ts}_{tq}")
                    rec = tmqa_distort(tmqa, src, out, ts=ts, tq=tq)
                    ours_jpg = open(texture_of(out), "rb").read()
                    p = psnr(Image.open(io.BytesIO(ours_jpg)).convert("RGB"), Image.open(io.BytesIO(ref)).convert("RGB"))
                    diff = (len(ours_jpg) - len(ref)) / len(ref) * 100
                    worst_psnr, worst_size = min(worst_psnr, p), max(worst_size, abs(diff))
                    assert rec["texture_bytes"] == len(ours_jpg)
                    print(f"| {name} | {ts} | {tq} | {p:.1f} | {len(ours_jpg)} | {len(ref)} | {diff:+.2f}% | {resize_diff} |")
    print(f"worst PSNR {worst_psnr:.1f} dB, worst size difference {worst_size:.2f}%")


def main():
    cli_modes.run(__doc__, write_vectors, compare_models)


if __name__ == "__main__":
    main()
