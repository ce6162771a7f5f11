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
def _nearest_kernel(out, seeds, i0=0):
    nx, ny, nz = out.shape
    for i in nb.prange(nx):
        for j in range(ny):
            for k in range(nz):
                best = 0
                bd = np.inf
                for s in range(seeds.shape[0]):
                    d = (i + i0 - seeds[s, 0]) ** 2 + (j - seeds[s, 1]) ** 2 + (k - seeds[s, 2]) ** 2
                    if d < bd:
                        bd = d
                        best = s
                out[i, j, k] = best + 1


def voronoi_labels(shape, seeds, planes: tuple[int, int] | None = None) -> np.ndarray:
    """Grain label 1..len(seeds) of every cell: the nearest seed (cell-index coordinates,
    non-periodic; ties go to the lower label). Returns int64 of ``shape`` (3D), or of the
    x-planes ``planes = (start, count)`` only (a slab of a distributed run, the same labels).

    A brute-force Numba kernel for up to 64 seeds, a k-d tree beyond.
    """
    seeds = np.ascontiguousarray(np.asarray(seeds, dtype=float).reshape(-1, 3))
    shape = tuple(int(n) for n in shape)
    i0, nx = planes if planes is not None else (0, shape[0])
    shape = (nx,) + shape[1:]
    if len(seeds) <= 64:
        out = np.empty(shape, dtype=np.int64)
        _nearest_kernel(out, seeds, i0)
        return out
    grids = np.meshgrid(*[np.arange(n, dtype=float) + s for n, s in zip(shape, (i0, 0, 0))], indexing="ij")
    pts = np.column_stack([g.ravel() for g in grids])
    _, idx = cKDTree(seeds).query(pts)
    return (idx + 1).reshape(shape).astype(np.int64)


def slab_labels_and_ids(shape, seeds, i0: int, nx: int) -> tuple[np.ndarray, np.ndarray]:
    """(labels, ids) of the global x-planes ``i0 .. i0 + nx − 1`` of a ``shape`` grid: the
    same values as ``voronoi_labels(shape, seeds)[i0:i0 + nx]`` and ``grain_ids`` of the
    whole grid (the one-sided boundary rule reads the plane after the slab)."""
    n_x = int(shape[0])
    hi = min(i0 + nx + 1, n_x)
    lab = voronoi_labels(shape, seeds, (i0, hi - i0))
    m = np.zeros(lab.shape, dtype=bool)
    m[:-1] |= lab[:-1] != lab[1:]
    if i0 == 0:
        m[0] = True
    if hi == n_x:
        m[-1] = True
    for ax in (1, 2):
        a = np.swapaxes(lab, 0, ax)
        mm = np.swapaxes(m, 0, ax)
        mm[:-1] |= a[:-1] != a[1:]
        mm[0] = True
        mm[-1] = True
    lab, m = np.ascontiguousarray(lab[:nx]), m[:nx]
    ids = lab.copy()
    ids[m] = 0
    return lab, ids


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
