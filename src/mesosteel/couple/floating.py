"""Floating crystals on the grid: connected solid regions, and moving a body's φ with it.

The grid side of the floating solids of :mod:`mesosteel.couple.model` (the particle side,
forces and motion, is :mod:`mesosteel.sph.bodies`):

- :func:`solid_regions` labels the connected regions of φ > threshold (4-connected in 2D)
  and says which of them touch a closed (non-periodic) edge of the grid: those are attached
  to a wall and stay fixed; the others float;
- :func:`move_region` moves one body's part of φ rigidly: ψ = (φ + 1)/2 restricted to the
  cells nearer to this region than to any other solid (within ``reach`` cells) is taken out
  and put back displaced; U (temperature or solute) on that support moves with it. A pure translation is applied in whole cells (exact, no
  smearing); a rotation (or a translation with one) is resampled with bilinear
  interpolation. The caller keeps, per body, the pose at which its φ was last written and
  moves φ once the body has moved by a cell, so φ lags the particles by under one cell.

Lengths in grid units (cells of ``spacing``); arrays are the grid's interior (nx, ny).
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage


def solid_regions(phi: np.ndarray, threshold: float, periodic: tuple[bool, bool]):
    """Labels (0 = liquid, 1..n regions) of φ > threshold and a boolean array
    ``attached[0..n]`` (True: the region touches a closed edge of the grid). Regions that
    meet across a periodic edge are joined."""
    labels, n = ndimage.label(phi > threshold)
    if n:
        for a, per in enumerate(periodic):
            if not per:
                continue
            lo = np.take(labels, 0, axis=a)
            hi = np.take(labels, -1, axis=a)
            for p, q in zip(lo[(lo > 0) & (hi > 0)], hi[(lo > 0) & (hi > 0)]):
                if p != q:
                    labels[labels == max(p, q)] = min(p, q)
        # renumber 1..n
        ids = np.unique(labels)
        ids = ids[ids > 0]
        remap = np.zeros(labels.max() + 1, np.int64)
        remap[ids] = np.arange(1, ids.size + 1)
        labels = remap[labels]
        n = int(ids.size)
    attached = np.zeros(n + 1, bool)
    for a, per in enumerate(periodic):
        if per:
            continue
        for edge in (np.take(labels, 0, axis=a), np.take(labels, -1, axis=a)):
            attached[np.unique(edge)] = True
    attached[0] = False
    return labels, n, attached


def cells_of(pos: np.ndarray, spacing: float, shape) -> tuple[np.ndarray, np.ndarray]:
    """The (i, j) cell of each position (rows of x, y [grid length]), clipped to the grid."""
    i = np.clip(np.floor(pos[:, 0] / spacing).astype(np.int64), 0, shape[0] - 1)
    j = np.clip(np.floor(pos[:, 1] / spacing).astype(np.int64), 0, shape[1] - 1)
    return i, j


def nearest_solid(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For every cell, the label of the nearest solid cell and the distance to it [cells]."""
    dist, inds = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    return labels[tuple(inds)], dist


def support(labels: np.ndarray, region: int, reach: int, nearest=None) -> np.ndarray:
    """Cells whose nearest solid cell is in ``region`` and lies within ``reach`` cells: the
    solid and the diffuse interface of that region, none of another's. ``nearest``: the
    result of :func:`nearest_solid` for these labels, if already computed."""
    if region <= 0:
        return np.zeros(labels.shape, bool)
    near, dist = nearest if nearest is not None else nearest_solid(labels)
    return (near == region) & (dist <= reach)


def _shift(a: np.ndarray, s, periodic) -> np.ndarray:
    """``a`` moved by whole cells ``s`` (zeros enter across closed edges)."""
    out = a
    for ax, (k, per) in enumerate(zip(s, periodic)):
        if k == 0:
            continue
        out = np.roll(out, k, axis=ax)
        if not per:
            sl = [slice(None)] * a.ndim
            sl[ax] = slice(0, k) if k > 0 else slice(k, None)
            out[tuple(sl)] = 0.0
    return out


def _moved(a: np.ndarray, spacing: float, periodic, cells, rotation, old_centre, new_centre, order: int = 1):
    """``a`` moved rigidly: by whole ``cells`` or by x ↦ new_centre + R (x − old_centre)."""
    if rotation is None:
        return _shift(a, cells, periodic)
    nx, ny = a.shape
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * spacing, (np.arange(ny) + 0.5) * spacing, indexing="ij")
    L = np.array([nx, ny]) * spacing
    dx = X - new_centre[0]
    dy = Y - new_centre[1]
    if periodic[0]:
        dx -= L[0] * np.round(dx / L[0])
    if periodic[1]:
        dy -= L[1] * np.round(dy / L[1])
    R = np.asarray(rotation)
    sx = old_centre[0] + R[0, 0] * dx + R[1, 0] * dy  # Rᵀ (x − new centre) + old centre
    sy = old_centre[1] + R[0, 1] * dx + R[1, 1] * dy
    ix, iy = sx / spacing - 0.5, sy / spacing - 0.5
    if periodic[0]:
        ix = np.mod(ix, nx)
    if periodic[1]:
        iy = np.mod(iy, ny)
    mode = "grid-wrap" if all(periodic) else "constant"
    return ndimage.map_coordinates(a, [ix, iy], order=order, mode=mode, cval=0.0)


def move_region(phi: np.ndarray, mask: np.ndarray, spacing: float, periodic, cells=None,
                rotation: np.ndarray | None = None, old_centre=None, new_centre=None, U: np.ndarray | None = None):
    """φ with the part under ``mask`` moved rigidly: by whole ``cells`` (a pair of ints) or,
    with ``rotation`` (2×2) about ``old_centre`` → ``new_centre`` [grid length], by the map
    x ↦ new_centre + R (x − old_centre), resampled bilinearly. Returns the new φ, or
    (φ, U) when ``U`` is given: U moves with the body on the moved support (the solid's
    temperature or composition travels with it), elsewhere it is kept."""
    args = (spacing, periodic, cells, rotation, old_centre, new_centre)
    psi = 0.5 * (phi + 1.0)
    part = np.where(mask, psi, 0.0)
    new_phi = 2.0 * np.clip(psi - part + _moved(part, *args), 0.0, 1.0) - 1.0
    if U is None:
        return new_phi
    on = _moved(mask.astype(float), *args, order=0) > 0.5
    moved_U = _moved(np.where(mask, U, 0.0), *args)
    if rotation is not None:  # bilinear weights at the edge of the support mix in the zeros outside
        w = _moved(mask.astype(float), *args)
        moved_U = np.where(w > 1e-12, moved_U / np.maximum(w, 1e-12), 0.0)
    return new_phi, np.where(on, moved_U, U)
