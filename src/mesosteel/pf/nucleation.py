"""Martensite nuclei: the seed profile of App. D.

φ = 1 for r ≤ Δx, 2/(1 + exp(r − 1)) for Δx < r < 4Δx, 0 beyond, r in cells (App. D,
the equation after Eq. 24).
"""
from __future__ import annotations

import numpy as np

#: radius (cells) beyond which the seed profile is zero
SEED_RADIUS = 4.0


def seed_profile(r_cells):
    """App. D seed: φ(r) with r the distance from the seed centre in cells."""
    r = np.asarray(r_cells, dtype=float)
    return np.where(r <= 1.0, 1.0, np.where(r < SEED_RADIUS, 2.0 / (1.0 + np.exp(r - 1.0)), 0.0))


def seed_box(shape, centre):
    """Index slices of the cells within ``SEED_RADIUS`` of ``centre`` (clipped to the grid)
    and the distances (cells) of those cells from the centre."""
    c = np.asarray(centre, dtype=float)
    sl, axes = [], []
    for n, x in zip(shape, c):
        lo = max(int(np.floor(x - SEED_RADIUS)), 0)
        hi = min(int(np.ceil(x + SEED_RADIUS)) + 1, n)
        sl.append(slice(lo, hi))
        axes.append(np.arange(lo, hi, dtype=float) - x)
    r = np.sqrt(axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2 + axes[2][None, None, :] ** 2)
    return tuple(sl), r
