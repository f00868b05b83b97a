"""Shared pieces of bench/simplify_compare.py and bench/simplify_bench.py: the shared models,
our simplifier (the `simplify_levels` example of tmqa-distort) and MeshLab's texture-aware
quadric edge collapse through pymeshlab, with the settings of paper section 3.3."""

import json
import os
import subprocess
from pathlib import Path

import pymeshlab

REPO = Path(__file__).resolve().parent.parent
SHARED_MODELS = REPO.parent / "shared" / "models"
TARGET_DIR = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
OURS = TARGET_DIR / "release" / "examples" / "simplify_levels"
FACES_AT_LAST_LEVEL = json.loads((REPO / "contract" / "conditions.json").read_text())["distortions"]["faces_at_last_level"]


def lod_face_targets(f0):
    """Faces of L1..L10 (paper section 3.3), as tmqa_distort::simplify::lod_face_targets."""
    if f0 <= FACES_AT_LAST_LEVEL:
        return [f0] * 10
    return [f0 - int(round_half_away((f0 - FACES_AT_LAST_LEVEL) * k / 10)) for k in range(1, 11)]


def round_half_away(x):
    return int(x + 0.5) if x >= 0 else -int(-x + 0.5)


def shared_models():
    """(name, obj path) of every shared model, sorted by name."""
    models = []
    for d in sorted(SHARED_MODELS.iterdir()):
        objs = sorted(d.glob("*.obj"))
        if objs:
            models.append((d.name, objs[0]))
    return models


def build_ours():
    subprocess.run(
        ["cargo", "build", "--release", "-p", "tmqa-distort", "--example", "simplify_levels"],
        cwd=REPO, check=True, env={**os.environ, "CARGO_TARGET_DIR": str(TARGET_DIR)},
    )


def run_ours(obj, out_dir, levels):
    """Writes out_dir/L<k>.obj for each level k (out_dir/F<n>.obj for a level "f<n>", n faces);
    returns the example's JSON report."""
    out = subprocess.run([str(OURS), str(obj), str(out_dir), *map(str, levels)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def meshlab_decimate(ms, target):
    """MeshLab's 'Quadric Edge Collapse Decimation (with texture)' with the paper's settings (docs/paper-conditions.md)."""
    ms.meshing_decimation_quadric_edge_collapse_with_texture(
        targetfacenum=target, qualitythr=0.3, extratcoordw=1.0, preserveboundary=False, optimalplacement=True,
    )


def load(obj):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(obj))
    return ms
