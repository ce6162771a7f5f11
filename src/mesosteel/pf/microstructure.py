"""Polycrystalline austenite and the global id field of the martensite/bainite models.

A Voronoi tessellation of the grid from ``n`` seed points gives every cell a grain label
1..n (:func:`voronoi_labels`). The id field (:func:`grain_ids`) is those labels with the
grain-boundary cells and the domain faces set to 0 (thesis App. D: "the austenite grain
boundary is denoted by gg_id = 0"). Plates get ids above n (see the models). Cell
coordinates are cell indices (cell i has its centre at i), 0-based.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def voronoi_labels(shape, seeds) -> np.ndarray:
    """Grain label 1..len(seeds) of every cell: the nearest seed (cell-index coordinates,
    non-periodic). Returns int64 of ``shape``."""
    seeds = np.asarray(seeds, dtype=float).reshape(-1, len(shape))
    grids = np.meshgrid(*[np.arange(n, dtype=float) for n in shape], indexing="ij")
    pts = np.column_stack([g.ravel() for g in grids])
    _, idx = cKDTree(seeds).query(pts)
    return (idx + 1).reshape(shape).astype(np.int64)


def boundary_mask(labels: np.ndarray) -> np.ndarray:
    """Cells on a grain boundary or a domain face.

    A cell is a boundary cell if its +x, +y or +z face neighbour has another label (a
    one-sided rule, so boundaries are one cell thick), or if it lies on a face of the domain.
    """
    m = np.zeros(labels.shape, dtype=bool)
    for ax in range(labels.ndim):
        a = np.swapaxes(labels, 0, ax)
        mm = np.swapaxes(m, 0, ax)
        mm[:-1] |= a[:-1] != a[1:]
        mm[0] = True
        mm[-1] = True
    return m


def grain_ids(labels: np.ndarray) -> np.ndarray:
    """Id field: the labels, with grain-boundary and domain-face cells set to 0."""
    ids = labels.copy()
    ids[boundary_mask(labels)] = 0
    return ids
