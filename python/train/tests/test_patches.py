"""The contract's patch grid and coverage rule (hand-computed cases)."""
import numpy as np
from tmqa_train import patches as P
from tmqa_train.contract import RENDER_SIZE, contract


def test_contract_values():
    c = contract()["patches"]
    assert (c["size"], c["stride"], c["min_coverage"]) == (64, 32, 0.65)


def test_grid_650_by_550():
    xs, ys = P.axis_positions(RENDER_SIZE[0]), P.axis_positions(RENDER_SIZE[1])
    assert len(xs) == 19 and len(ys) == 16
    assert xs[:3] == [0, 32, 64] and xs[-2:] == [544, 586]  # centres 32 .. 576, then 618
    assert ys[-2:] == [448, 486]                               # centre 518
    g = P.grid(*RENDER_SIZE)
    assert len(g) == 19 * 16 and g[0] == (0, 0) and g[1] == (32, 0) and g[19] == (0, 32)


def test_small_axes():
    assert P.axis_positions(64) == [0]
    assert P.axis_positions(100) == [0, 36]   # n = 2: 0, then flush at 36
    assert P.axis_positions(63) == []


def test_coverage_threshold():
    mask = np.zeros((64, 128), np.uint8)
    mask[:, :42] = 255           # left patch: 42/64 = 0.656 >= 0.65 kept
    mask[:, 64:64 + 41] = 200    # right patch: 41/64 = 0.640 dropped
    mask[:, 110:] = 127          # below 128: background
    assert P.axis_positions(128) == [0, 32, 64]
    kept = P.kept_positions(mask)
    assert (0, 0) in kept and (64, 0) not in kept
    assert abs(P.coverage(mask, 32, 0) - (10 + 32) / 64) < 1e-12  # cols 32..41 and 64..95


def test_tensor_encoding():
    u8 = np.array([[[[0, 127, 255]]]], np.uint8)
    t = P.to_tensor_array(u8)
    assert t.shape == (1, 3, 1, 1)
    np.testing.assert_allclose(t.ravel(), [-1.0, 127 / 127.5 - 1, 1.0], atol=1e-7)
