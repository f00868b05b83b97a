"""The feature bank computes what the network computes: the channels-last heads equal
Heads.forward, relu4 through conv5 gives the last tap, and the bank's rows are the trunk's
features of the right patches (float16)."""
import numpy as np
import torch
from synthetic import make_dataset
from tmqa_train.bank import FeatureBank, f4_from_r4, heads_channels_last
from tmqa_train.data import PatchStore, patchify, read_split
from tmqa_train.model import build_graphics_lpips, build_lpips_v01


def channels_last(feats):
    return [f.flatten(2).transpose(1, 2) for f in feats]


def test_channels_last_heads_equal_conv_heads(lpips_model):
    g = torch.Generator().manual_seed(1)
    ref, dist = torch.rand(5, 3, 64, 64, generator=g) * 2 - 1, torch.rand(5, 3, 64, 64, generator=g) * 2 - 1
    for model in (lpips_model, build_graphics_lpips("random", seed=2).eval()):
        with torch.no_grad():
            fr, fd = model.features(ref), model.features(dist)
            want = model.heads(fr, fd)
            got = heads_channels_last(model.heads, channels_last(fr), channels_last(fd), training=False)
        assert torch.allclose(got, want, rtol=1e-5, atol=1e-6), (got, want)


def test_relu4_through_conv5_is_the_last_tap():
    trunk = build_lpips_v01().features
    x = torch.rand(3, 3, 64, 64, generator=torch.Generator().manual_seed(3)) * 2 - 1
    with torch.no_grad():
        taps, r4 = trunk.taps_and_relu4(x)
        assert all(torch.equal(a, b) for a, b in zip(taps, trunk(x)))
        assert torch.allclose(f4_from_r4(trunk.conv5, r4), channels_last([taps[4]])[0], atol=1e-6)


def test_bank_rows_are_the_trunk_features(tmp_path):
    csv_path = patchify(make_dataset(tmp_path / "raw", 2), tmp_path / "layout")
    stimuli = read_split(csv_path)[:3]
    store = PatchStore(tmp_path / "layout")
    trunk = build_lpips_v01().features
    bank = FeatureBank.build(tmp_path / "bank", store, stimuli, trunk, batch=7, progress=False)
    s = stimuli[2]
    ids = s.patch_ids([0])[0][::-1][:4]  # any order
    (ref, _), (dist, dist_r4) = bank.pair(s, ids)
    ref_t, dist_t = store.pair(s, ids)
    with torch.no_grad():
        want_ref, want_dist = channels_last(trunk(ref_t)), channels_last(trunk(dist_t))
    for got, want in zip(ref + dist, want_ref + want_dist):
        assert got.shape == want.shape
        assert torch.allclose(got, want, atol=2e-3)  # float16 storage of values in [0, 1]
    assert dist_r4.shape == (4, 256, 3, 3)
    again = FeatureBank.build(tmp_path / "bank", store, stimuli, trunk, progress=False)  # reopened, not rebuilt
    assert np.array_equal(again.taps[0][0], bank.taps[0][0])
