"""`convert`: an authors' Graphics-LPIPS checkpoint (their key names and shapes) -> ONNX."""
import subprocess
import sys

import numpy as np
import onnxruntime as ort
import pytest
import torch
from tmqa_train import onnx_export as E
from tmqa_train.model import (
    SCALE,
    SHIFT,
    build_graphics_lpips,
    from_authors_state_dict,
    to_authors_state_dict,
)
from tmqa_train.weights import WeightError


def authors_checkpoint(seed=11):
    """A checkpoint with exactly the authors' keys: net.slice1..5.<i>.weight/bias,
    lin0..4.model.1.weight [C,C,1,1], lin0..4.model.4.weight [1,C,1,1] (+ LPIPS's buffers)."""
    m = build_graphics_lpips("random", seed=seed).eval()
    m.heads.clamp_()
    sd = to_authors_state_dict(m)
    sd["scaling_layer.shift"] = torch.tensor(SHIFT).view(1, 3, 1, 1)
    sd["scaling_layer.scale"] = torch.tensor(SCALE).view(1, 3, 1, 1)
    return m, sd


def test_authors_keys_are_exact():
    _, sd = authors_checkpoint()
    assert sorted(k for k in sd if k.startswith("net.")) == sorted(
        f"net.slice{s}.{i}.{p}" for s, i in zip(range(1, 6), (0, 3, 6, 8, 10)) for p in ("weight", "bias"))
    assert tuple(sd["lin2.model.1.weight"].shape) == (384, 384, 1, 1)
    assert tuple(sd["lin2.model.4.weight"].shape) == (1, 384, 1, 1)


def run_convert(pth, out):
    return subprocess.run([sys.executable, "-m", "tmqa_train", "convert", str(pth), "--out", str(out)],
                          capture_output=True, text=True)


def test_convert_authors_checkpoint(tmp_path):
    m, sd = authors_checkpoint()
    torch.save(sd, tmp_path / "latest_net_.pth")
    r = run_convert(tmp_path / "latest_net_.pth", tmp_path / "onnx")
    assert r.returncode == 0, r.stderr
    fs = ort.InferenceSession(str(tmp_path / "onnx" / "features.onnx"), providers=["CPUExecutionProvider"])
    hs = ort.InferenceSession(str(tmp_path / "onnx" / "head.onnx"), providers=["CPUExecutionProvider"])
    ref, dist = E.parity_inputs(seed=2, n=5)
    fr, fd = fs.run(None, {"patch": ref.numpy()}), fs.run(None, {"patch": dist.numpy()})
    got = hs.run(None, {f"ref_f{k}": fr[k] for k in range(5)} | {f"dist_f{k}": fd[k] for k in range(5)})[0]
    with torch.no_grad():
        want = m(ref, dist).numpy()
    assert np.abs(got - want).max() <= 1e-5


@pytest.mark.parametrize("mutate, message", [
    (lambda sd: sd.pop("lin3.model.4.weight"), "missing keys ['lin3.model.4.weight']"),
    (lambda sd: sd.__setitem__("lin0.model.2.weight", torch.zeros(1)), "unexpected keys ['lin0.model.2.weight']"),
    (lambda sd: sd.__setitem__("lin1.model.1.weight", torch.zeros(1, 192, 1, 1)),
     "key 'lin1.model.1.weight' has shape (1, 192, 1, 1), expected (192, 192, 1, 1)"),
    (lambda sd: sd.__setitem__("net.slice2.3.weight", sd.pop("net.slice2.3.weight")[:, :, :3, :3]),
     "key 'net.slice2.3.weight' has shape (192, 64, 3, 3)"),
    (lambda sd: sd.__setitem__("scaling_layer.scale", torch.ones(1, 3, 1, 1)), "scaling_layer.scale"),
])
def test_wrong_checkpoint_fails_naming_keys(tmp_path, mutate, message):
    _, sd = authors_checkpoint()
    mutate(sd)
    with pytest.raises(WeightError) as e:
        from_authors_state_dict(sd)
    assert message in str(e.value)
    torch.save(sd, tmp_path / "bad.pth")
    r = run_convert(tmp_path / "bad.pth", tmp_path / "onnx")
    assert r.returncode != 0 and message in r.stderr
    assert not (tmp_path / "onnx").exists()


def test_lpips_v01_file_is_not_an_authors_checkpoint():
    from tmqa_train.weights import find_lpips_alex_v01
    sd = torch.load(find_lpips_alex_v01(), map_location="cpu", weights_only=True)
    with pytest.raises(WeightError, match=r"key 'lin0.model.1.weight' has shape \(1, 64, 1, 1\)"):
        from_authors_state_dict(sd)
