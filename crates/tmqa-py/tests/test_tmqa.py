"""The tmqa wheel against the tmqa executable: the same inputs give the CLI's `--json` numbers
(scores to 1e-6), byte-identical renders, the same stimuli sizes and content measures, the
same error messages and exit codes; the reference cache changes no number; heavy calls
release the GIL.

The executable is $TMQA_BIN, else target/release/tmqa (under $CARGO_TARGET_DIR when set).
Inputs are the built-in procedural model and stimuli made from it: no data files needed.
"""

from __future__ import annotations

import json
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import tmqa

REPO = Path(__file__).resolve().parents[3]
PEBBLE = "builtin:pebble"


def _binary() -> Path:
    if "TMQA_BIN" in os.environ:
        return Path(os.environ["TMQA_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "tmqa"


BIN = _binary()
if not BIN.is_file():
    raise RuntimeError(f"{BIN}: no tmqa executable (cargo build --release -p tmqa-cli, or set TMQA_BIN)")


def cli(*args: object, expect: int = 0) -> subprocess.CompletedProcess[str]:
    run = subprocess.run(
        [str(BIN), *map(str, args)],
        capture_output=True,
        text=True,
        env={**os.environ, "NODEVICE_SELECT": "1"},
    )
    assert run.returncode == expect, f"tmqa {args}: exit {run.returncode}\n{run.stderr}"
    return run


def cli_json(*args: object) -> dict:
    return json.loads(cli(*args, "--json").stdout)


# One level of each kind of distortion, as `tmqa distort` takes them.
LEVELS = {"lod": 6, "qp": 9, "qt": 8, "ts": 256, "tq": 40}


def distort_args(levels: dict) -> list[str]:
    return [part for key, value in levels.items() for part in (f"--{key}", str(value))]


@pytest.fixture(scope="module")
def pebble() -> tmqa.Mesh:
    return tmqa.load_mesh(PEBBLE)


@pytest.fixture(scope="module")
def stimuli(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Three stimuli of the pebble written by `tmqa distort`."""
    out = tmp_path_factory.mktemp("stimuli")
    grid = [LEVELS, {"lod": 3, "tq": 20}, {"qp": 7, "ts": 128}]
    return [Path(cli_json("distort", PEBBLE, "-o", out, *distort_args(g))["path"]) for g in grid]


@pytest.fixture(scope="module")
def metric() -> tmqa.Metric:
    return tmqa.Metric()


def test_render_is_byte_identical_to_tmqa_render(tmp_path: Path, pebble: tmqa.Mesh) -> None:
    for mode, yaw, pitch in [("full", 30, 10), ("shading", -45, 0), ("mask", 0, -20)]:
        png = tmp_path / f"{mode}.png"
        sidecar = cli_json(
            "render", PEBBLE, "-o", png, "--mode", mode, "--yaw", yaw, "--pitch", pitch,
            "--width", 320, "--height", 240,
        )
        r = tmqa.render(pebble, mode=mode, yaw=yaw, pitch=pitch, width=320, height=240)
        assert r.image.shape == (240, 320, 4) and r.image.dtype == np.uint8
        expected = tmqa.load_image(png)[:, :, :3]
        assert np.array_equal(r.image[:, :, :3], expected), mode
        assert r.camera["camera"] == sidecar["frames"][0]["camera"]
        assert r.camera["eye"] == sidecar["frames"][0]["eye"]
        # Alpha is the object mask: what the mask mode renders.
        if mode == "mask":
            assert np.array_equal(r.image[:, :, 3], expected[:, :, 0])


def test_render_with_a_reference_camera_matches_tmqa_render(
    tmp_path: Path, stimuli: list[Path]
) -> None:
    png = tmp_path / "dist.png"
    cli("render", stimuli[1], "--reference", PEBBLE, "-o", png)
    r = tmqa.render(stimuli[1], reference=PEBBLE)
    assert np.array_equal(r.image[:, :, :3], tmqa.load_image(png)[:, :, :3])


def test_distort_gives_the_stimulus_and_sizes_of_tmqa_distort(
    tmp_path: Path, pebble: tmqa.Mesh
) -> None:
    record = cli_json("distort", PEBBLE, "-o", tmp_path / "cli", *distort_args(LEVELS))
    in_memory = tmqa.distort(pebble, **LEVELS)
    written = tmqa.distort(pebble, **LEVELS, output=tmp_path / "py")
    for stimulus in (in_memory, written):
        sizes = dict(stimulus.sizes)
        assert sizes.pop("path") in ("", str(tmp_path / "py" / Path(record["path"]).name))
        assert sizes == {k: v for k, v in record.items() if k != "path"}
    cli_mesh = tmqa.load_mesh(record["path"])
    for a in (in_memory, written):
        assert np.array_equal(a.vertices, cli_mesh.vertices)
        assert np.array_equal(a.faces, cli_mesh.faces)
        assert np.array_equal(a.uvs, cli_mesh.uvs)
        assert np.array_equal(a.textures[0], cli_mesh.textures[0])
    assert in_memory.textures[0].shape == (256, 256, 4)


def test_score_equals_tmqa_score_json(metric: tmqa.Metric, stimuli: list[Path]) -> None:
    for stimulus in stimuli:
        expected = cli_json("score", PEBBLE, stimulus, "--metrics")
        got = metric.score(PEBBLE, stimulus, metrics=True)
        assert abs(got.score - expected["score"]) <= 1e-6
        assert abs(got.mos - expected["mos"]) <= 1e-6
        assert got.mos_label == expected["mos_label"]
        assert got.model == expected["model"] and got.backend == expected["backend"]
        assert got.patch_count == expected["patch_count"]
        for view, want in zip(got.views, expected["views"]):
            assert abs(view.score - want["score"]) <= 1e-6
            assert abs(view.patch_score - want["patch_score"]) <= 1e-6
            assert view.camera["view"] == want["camera"]
            scores = [p["score"] for p in want["patches"]]
            assert np.allclose(view.patch_scores, scores, rtol=0, atol=1e-6)
            assert list(view.patch_x) == [p["x"] for p in want["patches"]]
        for b, want in zip(got.baselines, expected["baselines"]):
            assert all(abs(b[k] - want[k]) <= 1e-6 for k in ("psnr", "ssim", "ms_ssim"))


def test_view_independent_score_equals_tmqa_score(stimuli: list[Path]) -> None:
    metric = tmqa.Metric("lpips-alex", backend="tract")
    expected = cli_json("score", PEBBLE, stimuli[0], "--views", 2, "--model", "lpips-alex", "--backend", "tract")
    got = metric.score(PEBBLE, stimuli[0], views=2)
    assert got.mos is None and expected["mos"] is None
    assert abs(got.score - expected["score"]) <= 1e-6
    assert [abs(v.score - w["score"]) <= 1e-6 for v, w in zip(got.views, expected["views"])] == [True, True]


def test_score_images_equals_tmqa_score_images(tmp_path: Path, stimuli: list[Path]) -> None:
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    cli("render", PEBBLE, "-o", a)
    cli("render", stimuli[0], "--reference", PEBBLE, "-o", b)
    expected = cli_json("score", a, b, "--images", "--model", "lpips-alex")
    got = tmqa.Metric("lpips-alex").score_images(tmqa.load_image(a), tmqa.load_image(b))
    assert abs(got.score - expected["score"]) <= 1e-6
    assert got.patch_count == expected["patch_count"]


def test_the_reference_cache_gives_the_numbers_of_fresh_calls(stimuli: list[Path]) -> None:
    cached = tmqa.Metric()
    reference = tmqa.load_mesh(PEBBLE)
    first = [cached.score(reference, s).score for s in stimuli]
    again = [cached.score(reference, s).score for s in reversed(stimuli)][::-1]
    many = [r.score for r in cached.score_many(reference, stimuli)]
    fresh = [tmqa.Metric().score(PEBBLE, s).score for s in stimuli]
    assert first == again == many == fresh
    # One reference object over 3 + 3 score calls and a score_many: prepared once, found 6 times.
    assert cached.cache_info() == {"hits": 6, "misses": 1}
    cached.score_many(tmqa.load_mesh(PEBBLE), stimuli)
    assert cached.cache_info()["misses"] == 2
    cached.clear_cache()
    cached.score(reference, stimuli[0])
    assert cached.cache_info()["misses"] == 3


def test_characterize_equals_tmqa_characterize(pebble: tmqa.Mesh) -> None:
    expected = json.loads(cli("characterize", PEBBLE, "--json").stdout)[0]["measures"]
    got = tmqa.characterize(pebble)
    assert got == expected


def test_bad_input_raises_the_cli_message_and_exit_code(tmp_path: Path, metric: tmqa.Metric) -> None:
    missing = tmp_path / "missing.obj"
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    for path in (missing, broken):
        run = cli("render", path, "-o", tmp_path / "out.png", expect=3)
        with pytest.raises(tmqa.BadInputError) as raised:
            tmqa.load_mesh(path)
        assert raised.value.exit_code == 3
        assert f"error: {raised.value}" == run.stderr.strip()
        with pytest.raises(tmqa.BadInputError):
            metric.score(PEBBLE, path)
    assert not (tmp_path / "out.png").exists()
    with pytest.raises(tmqa.UsageError) as raised:
        tmqa.distort(PEBBLE, lod=11)
    assert raised.value.exit_code == 2
    with pytest.raises(tmqa.UsageError):
        tmqa.render(PEBBLE, mode="wireframe")
    with pytest.raises(tmqa.BadInputError):
        metric.score_images(np.zeros((64, 64, 3), np.uint8), np.zeros((64, 32, 3), np.uint8))
    with pytest.raises(tmqa.ModelError) as raised:
        tmqa.Metric(tmp_path)
    assert raised.value.exit_code == 3


def test_distort_never_writes_over_an_existing_file(tmp_path: Path, pebble: tmqa.Mesh) -> None:
    first = tmqa.distort(pebble, lod=8, output=tmp_path)
    obj = tmp_path / Path(first.sizes["path"]).name
    before = obj.read_bytes()
    with pytest.raises(tmqa.UsageError) as raised:
        tmqa.distort(pebble, lod=8, output=tmp_path)
    assert "exists; not writing there" in str(raised.value)
    assert obj.read_bytes() == before


def _spin(until: threading.Event | None, seconds: float) -> tuple[int, float]:
    """Counts loop turns until `until` is set (or for `seconds`); returns (turns, seconds)."""
    ticks = 0
    start = time.perf_counter()
    while (until is None and time.perf_counter() - start < seconds) or (
        until is not None and not until.is_set()
    ):
        ticks += 1
    return ticks, time.perf_counter() - start


def test_scoring_releases_the_gil(metric: tmqa.Metric, stimuli: list[Path]) -> None:
    reference = tmqa.load_mesh(PEBBLE)
    alone, alone_s = _spin(None, 0.3)
    done = threading.Event()
    worker = threading.Thread(target=lambda: (metric.score_many(reference, stimuli * 2), done.set()))
    worker.start()
    ticks, elapsed = _spin(done, 0)
    worker.join()
    # Held through the call, the GIL would let this thread run a switch interval (5 ms) or
    # so of a call of a second or more: a few per cent of its rate alone. Released, it spins
    # all along, slowed only by sharing the cores with the scoring threads.
    assert elapsed > 0.5
    assert ticks / elapsed > 0.15 * alone / alone_s
