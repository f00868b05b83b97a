"""The one written definition of patches and of the ONNX model contract lives in
contract/tmqa_contract.json at the repository root; this module reads it."""
import json
import os
from functools import cache
from pathlib import Path

PKG_DIR = Path(__file__).resolve().parent
REPO_ROOT = PKG_DIR.parent.parent.parent  # python/train/tmqa_train -> repo root


@cache
def contract() -> dict:
    path = Path(os.environ.get("TMQA_CONTRACT", REPO_ROOT / "contract" / "tmqa_contract.json"))
    with open(path) as f:
        return json.load(f)


def shared_dir() -> Path | None:
    """The project's shared data: ../shared relative to the repo root (or $TMQA_SHARED)."""
    p = Path(os.environ.get("TMQA_SHARED", REPO_ROOT.parent / "shared"))
    return p if p.is_dir() else None


PATCH = contract()["patches"]["size"]
STRIDE = contract()["patches"]["stride"]
MIN_COVERAGE = contract()["patches"]["min_coverage"]
CHANNELS = tuple(contract()["features_graph"]["channels"])
FEATURE_NAMES = tuple(contract()["features_graph"]["outputs"])
PATCH_CLIP = contract()["score"]["patch_clip"]
