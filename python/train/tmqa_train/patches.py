"""The contract's patch rules (contract/tmqa_contract.json, "patches"), as the CLI applies them.

- per axis n = floor((L - size) / stride) + 1 positions; x_k = k * stride for k < n - 1 and
  the last one flush with the border, x_(n-1) = L - size;
- row-major order (y outer, x inner);
- a patch is kept when the fraction of its pixels that are object in the REFERENCE's mask
  (mask value >= mask_threshold) is >= min_coverage; the same positions are cut from every stimulus;
- tensor: float32 RGB, v / 127.5 - 1.
"""
import numpy as np
from PIL import Image

from .contract import MASK_THRESHOLD, MIN_COVERAGE, PATCH, STRIDE


def axis_positions(length: int, size: int = PATCH, stride: int = STRIDE) -> list[int]:
    if length < size:
        return []
    n = (length - size) // stride + 1
    return [k * stride for k in range(n - 1)] + [length - size]


def grid(width: int, height: int, size: int = PATCH, stride: int = STRIDE) -> list[tuple[int, int]]:
    """Top-left (x, y) of every patch position, row-major."""
    return [(x, y) for y in axis_positions(height, size, stride) for x in axis_positions(width, size, stride)]


def coverage(mask: np.ndarray, x: int, y: int, size: int = PATCH) -> float:
    return float((mask[y:y + size, x:x + size] >= MASK_THRESHOLD).mean())


def kept_positions(mask: np.ndarray, min_coverage: float = MIN_COVERAGE, size: int = PATCH,
                   stride: int = STRIDE) -> list[tuple[int, int]]:
    h, w = mask.shape
    return [(x, y) for (x, y) in grid(w, h, size, stride) if coverage(mask, x, y, size) >= min_coverage]


def load_rgb(path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.uint8)


def load_mask(path) -> np.ndarray:
    """A mask PNG as 8-bit gray: the alpha channel if it has one, else its luminance."""
    im = Image.open(path)
    if im.mode in ("RGBA", "LA") or (im.mode == "P" and "transparency" in im.info):
        return np.asarray(im.convert("RGBA"), dtype=np.uint8)[..., 3]
    return np.asarray(im.convert("L"), dtype=np.uint8)


def cut(image: np.ndarray, positions, size: int = PATCH) -> np.ndarray:
    """uint8 [n, size, size, 3] patches at the given top-left positions."""
    return np.stack([image[y:y + size, x:x + size] for (x, y) in positions]) if positions else \
        np.zeros((0, size, size, 3), np.uint8)


def to_tensor_array(patches_u8: np.ndarray) -> np.ndarray:
    """uint8 NHWC -> float32 NCHW in [-1, 1] (v / 127.5 - 1)."""
    return (patches_u8.astype(np.float32) / 127.5 - 1.0).transpose(0, 3, 1, 2).copy()
