"""The MS-SSIM values that tmqa-metric's baseline tests compare against (committed in
crates/tmqa-metric/tests/vectors by make_vectors.py, a NumPy transcription) agree with
pytorch-msssim itself, run on the same images in float64."""
import json

import numpy as np
import pytest
import torch
from PIL import Image
from pytorch_msssim import ms_ssim, ssim


def as_tensor(path):
    rgb = np.asarray(Image.open(path).convert("RGB"), dtype=np.float64)
    return torch.from_numpy(rgb).permute(2, 0, 1)[None]


def test_committed_ms_ssim_and_ssim_match_pytorch_msssim(repo_root):
    vectors = repo_root / "crates" / "tmqa-metric" / "tests" / "vectors"
    pairs = json.loads((vectors / "image_metrics.json").read_text())["pairs"]
    assert len(pairs) == 3
    for pair in pairs:
        ref, dist = (as_tensor(vectors / f"{pair['name']}_{side}.png") for side in ("ref", "dist"))
        got_ms = ms_ssim(ref, dist, data_range=255, size_average=True).item()
        got_ssim = ssim(ref, dist, data_range=255, size_average=True).item()
        print(f"{pair['name']}: ms-ssim {got_ms:.8f} vs {pair['ms_ssim']:.8f}, ssim {got_ssim:.8f} vs {pair['ssim']:.8f}")
        # pytorch-msssim builds its Gaussian window in float32, hence differences of about 1e-6.
        assert got_ms == pytest.approx(pair["ms_ssim"], abs=1e-5)
        assert got_ssim == pytest.approx(pair["ssim"], abs=1e-5)
