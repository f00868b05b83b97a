"""The one written definition of patches and of the ONNX model contract lives in
contract/tmqa_contract.json at the repository root, that of the rest of the paper's setup
(viewing, the distortion grid, the dataset's tables) in contract/conditions.json; the Rust
side (crates/tmqa-conditions) reads the same files. This module reads them."""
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


@cache
def conditions() -> dict:
    with open(REPO_ROOT / "contract" / "conditions.json") as f:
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
MASK_THRESHOLD = contract()["patches"]["mask_threshold"]
RENDER_SIZE = (contract()["render"]["width"], contract()["render"]["height"])
MEASURE_NAMES = tuple(contract()["fusion_graph"]["measures"])
VIEW_INDEPENDENT_VIEWS = conditions()["viewing"]["view_independent_views"]
GRID = {key: tuple(levels) for key, levels in conditions()["grid"].items()}
