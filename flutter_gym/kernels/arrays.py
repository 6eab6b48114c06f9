"""Small compiled array helpers of the envs: a frame's RGB channels and the action box check."""

from __future__ import annotations

import numpy as np

from .cache import cached_njit

__all__ = ["in_unit_box", "rgb_channels"]


@cached_njit
def rgb_channels(rgba: np.ndarray) -> np.ndarray:
    """A new (H, W, 3) array of the RGB channels of rgba (H, W, 4): numpy's strided copy
    of a frame takes several times longer."""
    h, w, _ = rgba.shape
    out = np.empty((h, w, 3), np.uint8)
    for i in range(h):
        for j in range(w):
            out[i, j, 0] = rgba[i, j, 0]
            out[i, j, 1] = rgba[i, j, 1]
            out[i, j, 2] = rgba[i, j, 2]
    return out


@cached_njit
def in_unit_box(a: np.ndarray) -> bool:
    """Whether every entry lies in [-1, 1] (NaN does not): one pass, no temporaries."""
    for v in a:
        if not (-1.0 <= v <= 1.0):
            return False
    return True
