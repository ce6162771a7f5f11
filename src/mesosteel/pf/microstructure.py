"""Polycrystalline austenite and the global id field of the martensite/bainite models.

A Voronoi tessellation of the grid from ``n`` seed points gives every cell a grain label
1..n (:func:`voronoi_labels`). The id field (:func:`grain_ids`) is those labels with the
grain-boundary cells and the domain faces set to 0 (thesis App. D: "the austenite grain
boundary is denoted by gg_id = 0"). Plates get ids above n (see the models). Cell
coordinates are cell indices (cell i has its centre at i), 0-based.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from scipy.spatial import cKDTree


@nb.njit(cache=True, parallel=True)
def _nearest_kernel(out, seeds):
    nx, ny, nz = out.shape
    for i in nb.prange(nx):
        for j in range(ny):
            for k in range(nz):
                best = 0
                bd = np.inf
                for s in range(seeds.shape[0]):
                    d = (i - seeds[s, 0]) ** 2 + (j - seeds[s, 1]) ** 2 + (k - seeds[s, 2]) ** 2
                    if d < bd:
                        bd = d
                        best = s
                out[i, j, k] = best + 1


def voronoi_labels(shape, seeds) -> np.ndarray:
    """Grain label 1..len(seeds) of every cell: the nearest seed (cell-index coordinates,
    non-periodic; ties go to the lower label). Returns int64 of ``shape`` (3D).

    A brute-force Numba kernel for up to 64 seeds, a k-d tree beyond.
    """
    seeds = np.ascontiguousarray(np.asarray(seeds, dtype=float).reshape(-1, 3))
    shape = tuple(int(n) for n in shape)
    if len(seeds) <= 64:
        out = np.empty(shape, dtype=np.int64)
        _nearest_kernel(out, seeds)
        return out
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
