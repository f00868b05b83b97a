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
    cmd = [exe, "score", "--images", *_images(tmp_path), "--json"]
    ref, dist, mask = (np.asarray(Image.open(tmp_path / f"{n}.png")) for n in ("ref", "dist", "mask"))
    if which == "graphics":
        model = build_graphics_lpips("random", seed=9).eval()
        model.heads.clamp_()
        export(model, tmp_path / "model", {"name": "graphics-lpips", "version": "e2e", "description": "test"})
        cmd += ["--model", str(tmp_path / "model")]
    else:
        model = lpips_model
        cmd += ["--model", "lpips-alex"]
    want, n = expected_score(model, ref, dist, mask)
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    print(f"e2e {which}: CLI {got['score']:.6f}, torch {want:.6f} over {n} patches")
    assert abs(got["score"] - want) <= 1e-5


def _images(tmp_path):
    ref = source_image(5, 224)[:180]
    dist = np.asarray(Image.fromarray(ref).filter(ImageFilter.GaussianBlur(1.5)))
    mask = np.zeros(ref.shape[:2], np.uint8)
    mask[20:170, 10:200] = 255
    for name, a in (("ref", ref), ("dist", dist), ("mask", mask)):
        Image.fromarray(a).save(tmp_path / f"{name}.png")
    return [str(tmp_path / f"{n}.png") for n in ("ref", "dist")] + ["--mask", str(tmp_path / "mask.png")]


def test_cli_runs_a_fused_model_as_torch_does(tmp_path, repo_root, lpips_model):
    """A contract 2 model: the shared trunk, LPIPS heads, a fusion graph and a MOS mapping."""
    import onnx
    from tmqa_train.__main__ import LPIPS_META
    from tmqa_train.contract import contract
    from tmqa_train.fusion import MonotoneFusion, fusion_graph, mapped_mos, predict
    exe = tmqa_binary(repo_root)
    names = contract()["fusion_graph"]["measures"]
    fusion = MonotoneFusion(names, np.full(len(names), 0.05), hidden=4, seed=2)
    fusion.clamp_()
    b = [1.5, 4.8, 0.4, 0.15]
    meta = {"name": "fused-e2e", "version": "1", "description": "test", "tmqa.min_coverage": "0.5",
            "tmqa.mos_logistic": ",".join(map(str, b))}
    export(lpips_model, tmp_path / "model", meta, trunk_meta=LPIPS_META)
    onnx.save(fusion_graph(fusion, meta), tmp_path / "model" / "fusion.onnx")
    r = subprocess.run([exe, "score", "--images", *_images(tmp_path), "--model", str(tmp_path / "model"), "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    assert got["model"]["name"] == "fused-e2e" and got["model"]["min_coverage"] == 0.5
    measures = got["views"][0]["measures"]
    # the patch distance is the head's, over the model's own coverage threshold
    mask = np.asarray(Image.open(tmp_path / "mask.png"))
    ref, dist = (np.asarray(Image.open(tmp_path / f"{n}.png").convert("RGB")) for n in ("ref", "dist"))
    pos = P.kept_positions(mask, 0.5)
    with torch.no_grad():
        want_patch = float(lpips_model(torch.from_numpy(P.to_tensor_array(P.cut(ref, pos))),
                                       torch.from_numpy(P.to_tensor_array(P.cut(dist, pos)))).clamp(max=1).mean())
    assert abs(measures["patch_distance"] - want_patch) <= 1e-5
    assert measures["silhouette_change"] == 0.0  # --images: the reference's mask stands in
    want = float(predict(fusion, np.array([[measures[n] for n in names]]))[0])
    assert abs(got["score"] - want) <= 1e-5
    assert abs(got["mos"] - float(mapped_mos(b, [want])[0])) <= 1e-6


def test_cli_refuses_a_model_with_negative_distances(tmp_path, repo_root):
    import onnx
    from tmqa_train.onnx_export import features_graph, head_graph
    exe = tmqa_binary(repo_root)
    model = build_graphics_lpips("random", seed=9).eval()
    with torch.no_grad():
        for k in range(5):
            getattr(model.heads, f"lin{k}").out.weight.copy_(-getattr(model.heads, f"lin{k}").out.weight.abs())
    meta = {"name": "broken", "version": "1", "description": "negative head weights"}
    (tmp_path / "model").mkdir()
    onnx.save(features_graph(model, meta), tmp_path / "model" / "features.onnx")
    onnx.save(head_graph(model, meta), tmp_path / "model" / "head.onnx")
    r = subprocess.run([exe, "score", "--images", *_images(tmp_path), "--model", str(tmp_path / "model")],
                       capture_output=True, text=True)
    assert r.returncode == 3, (r.returncode, r.stdout, r.stderr)
    assert "broken" in r.stderr and "head.onnx" in r.stderr and ">= 0" in r.stderr, r.stderr


def test_cli_refuses_a_model_whose_inputs_have_other_shapes(tmp_path, repo_root):
    """Right names, wrong shapes: refused when the model loads (exit 3), naming the input,
    not a backend failure at the first inference."""
    import onnx
    from tmqa_train.onnx_export import features_graph, head_graph
    exe = tmqa_binary(repo_root)
    model = build_graphics_lpips("random", seed=9).eval()
    meta = {"name": "reshaped", "version": "1", "description": "head input of 32 channels"}
    head = head_graph(model, meta)
    head.graph.input[0].type.tensor_type.shape.dim[1].dim_value = 32
    (tmp_path / "model").mkdir()
    onnx.save(features_graph(model, meta), tmp_path / "model" / "features.onnx")
    onnx.save(head, tmp_path / "model" / "head.onnx")
    for backend in ("tract", "auto"):
        r = subprocess.run([exe, "score", "--images", *_images(tmp_path), "--model", str(tmp_path / "model"),
                            "--backend", backend], capture_output=True, text=True)
        assert r.returncode == 3, (backend, r.returncode, r.stderr)
        assert "head.onnx" in r.stderr and "shape" in r.stderr and "64" in r.stderr, r.stderr
