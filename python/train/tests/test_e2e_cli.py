"""End to end: the Rust CLI scores images with a model exported here, and agrees with torch.

Runs when a `tmqa` binary with `score --images` exists ($TMQA_BIN, else target/release/tmqa
or target/debug/tmqa under the repo root); skips with the reason otherwise. Expected CLI:
`tmqa score --images REF.png DIST.png --mask MASK.png [--model DIR] --json` printing a JSON
object with a top-level "score" (issue 4)."""
import json
import os
import subprocess

import numpy as np
import pytest
import torch
from PIL import Image, ImageFilter

from synthetic import source_image
from tmqa_train import patches as P
from tmqa_train.model import build_graphics_lpips
from tmqa_train.onnx_export import export


def tmqa_binary(repo_root):
    cands = [os.environ.get("TMQA_BIN")] if os.environ.get("TMQA_BIN") else []
    cands += [repo_root / "target" / "release" / "tmqa", repo_root / "target" / "debug" / "tmqa"]
    for c in cands:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            h = subprocess.run([str(c), "score", "--help"], capture_output=True, text=True)
            if h.returncode == 0 and "--images" in h.stdout and "--model" in h.stdout:
                return str(c)
    reason = "no tmqa binary with `score --images/--model` (build it: cargo build --release -p tmqa-cli)"
    print(f"SKIP: {reason}")
    pytest.skip(reason)


@torch.no_grad()
def expected_score(model, ref, dist, mask):
    pos = P.kept_positions(mask)
    r = torch.from_numpy(P.to_tensor_array(P.cut(ref, pos)))
    d = torch.from_numpy(P.to_tensor_array(P.cut(dist, pos)))
    return float(model(r, d).clamp(max=1.0).mean()), len(pos)


@pytest.mark.parametrize("which", ["default", "graphics"])
def test_cli_scores_exported_model(tmp_path, repo_root, lpips_model, which):
    exe = tmqa_binary(repo_root)
    ref = source_image(5, 224)[:180]
    dist = np.asarray(Image.fromarray(ref).filter(ImageFilter.GaussianBlur(1.5)))
    mask = np.zeros(ref.shape[:2], np.uint8)
    mask[20:170, 10:200] = 255
    for name, a in (("ref", ref), ("dist", dist), ("mask", mask)):
        Image.fromarray(a).save(tmp_path / f"{name}.png")
    cmd = [exe, "score", "--images", str(tmp_path / "ref.png"), str(tmp_path / "dist.png"),
           "--mask", str(tmp_path / "mask.png"), "--json"]
    if which == "graphics":
        model = build_graphics_lpips("random", seed=9).eval()
        model.heads.clamp_()
        export(model, tmp_path / "model", {"name": "graphics-lpips", "version": "e2e", "description": "test"})
        cmd += ["--model", str(tmp_path / "model")]
    else:
        model = lpips_model
    want, n = expected_score(model, ref, dist, mask)
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    print(f"e2e {which}: CLI {got['score']:.6f}, torch {want:.6f} over {n} patches")
    assert abs(got["score"] - want) <= 1e-5
