"""Cell-linked neighbour lists (rebuilt every step), with periodic images, in O(N).

Particles are binned into cubic cells at least one support radius wide and sorted by
cell with a counting sort (O(N + cells)); each particle then scans the 3^d cells around
its own. The result is a compressed neighbour list: the neighbours of particle ``i`` are
``indices[offsets[i]:offsets[i+1]]`` (the particle itself excluded), every pair with
``|r_i − r_j| < radius`` under the minimum-image convention on periodic axes.

The same cells serve the pair loops of :mod:`.equations` directly: :func:`cell_list`
keeps the sorted order (slots), the cell of each slot and the positions in slot order, and
:func:`cell_runs` gives the contiguous slot ranges around a cell, visited in the order
:func:`neighbour_list` visits them (so sums over neighbours add up in the same order).

Positions are (N, 3) float64 arrays; unused dimensions are zero and get one cell.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def min_image(d, length, periodic):
    """Displacement component ``d`` [m] folded to the nearest periodic image."""
    if periodic:
        if d > 0.5 * length:
            d -= length
        elif d < -0.5 * length:
            d += length
    return d


@nb.njit(cache=True, inline="always")
def separation2(pos, i, j, length, periodic):
    """``(dx, dy, dz, r²)`` of the pair ``x_i − x_j`` [m, m²], each component the nearest
    periodic image (the preamble of every pair loop, on the CPU and in the CUDA kernels)."""
    dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
    dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
    dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@nb.njit(cache=True, inline="always")
def pair_separation(pos, i, j, length, periodic):
    """``(dx, dy, dz, r)`` of the pair ``x_i − x_j`` [m] (:func:`separation2` and its root)."""
    dx, dy, dz, r2 = separation2(pos, i, j, length, periodic)
    return dx, dy, dz, math.sqrt(r2)


@nb.njit(cache=True)
def _bounds(pos):
    """Per-axis minimum and maximum of the (N >= 1, 3) positions, in one pass (NaN if a
    position is NaN, as NumPy's min and max)."""
    lo = pos[0].copy()
    hi = pos[0].copy()
    for i in range(1, pos.shape[0]):
        for a in range(3):
            v = pos[i, a]
            if v < lo[a] or v != v:
                lo[a] = v
            if v > hi[a] or v != v:
                hi[a] = v
    return lo, hi


@nb.njit(cache=True)
def _bin(pos, lo, cell, ncell):
    n = pos.shape[0]
    ntot = ncell[0] * ncell[1] * ncell[2]
    cid = np.empty(n, np.int64)
    for i in range(n):
        lin = 0
        for a in range(3):
            k = int(np.floor((pos[i, a] - lo[a]) / cell[a]))
            if k < 0:
                k = 0
            elif k >= ncell[a]:
                k = ncell[a] - 1
            lin = lin * ncell[a] + k
        cid[i] = lin
    # counting sort by cell
    start = np.zeros(ntot + 1, np.int64)
    for i in range(n):
        start[cid[i] + 1] += 1
    for c in range(ntot):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cid[i]]] = i
        fill[cid[i]] += 1
    return cid, start, order


@nb.njit(cache=True, inline="always")
def _axis_cell(c, d, ncell, periodic):
    """The ``d``-th cell along one axis around cell ``c`` (−1 if outside a closed axis).
    Axes with fewer than 3 cells are scanned whole (``d`` = cell index)."""
    if ncell < 3:
        return d
    k = c - 1 + d
    if k < 0 or k >= ncell:
        if not periodic:
            return -1
        k %= ncell
    return k


@nb.njit(cache=True, inline="always")
def cell_walk(c, ncell):
    """The scan around linear cell ``c``: ``(cx, cy, cz, nx, ny, nz)``, its cell coordinates
    and the cells scanned per axis (3, or the whole axis when it has fewer than 3); the
    scan visits ``nx·ny·nz`` cells, :func:`walk_cell` ``m`` of them."""
    n1 = ncell[1]
    n2 = ncell[2]
    return (c // (n2 * n1), (c // n2) % n1, c % n2, ncell[0] if ncell[0] < 3 else 3, n1 if n1 < 3 else 3,
            n2 if n2 < 3 else 3)


@nb.njit(cache=True, inline="always")
def walk_cell(m, walk, ncell, periodic):
    """Cell ``m`` (0 ≤ m < nx·ny·nz) of the scan ``walk`` of :func:`cell_walk`, x-major (the
    order in which every pair loop, CPU and CUDA, sums), as a linear index; −1 beyond a
    closed axis."""
    cx, cy, cz, nx, ny, nz = walk
    kx = _axis_cell(cx, m // (ny * nz), ncell[0], periodic[0])
    ky = _axis_cell(cy, (m // nz) % ny, ncell[1], periodic[1])
    kz = _axis_cell(cz, m % nz, ncell[2], periodic[2])
    if kx < 0 or ky < 0 or kz < 0:
        return -1
    return (kx * ncell[1] + ky) * ncell[2] + kz


@nb.njit(cache=True, parallel=True)
def _scan(pos, radius, length, periodic, ncell, cid, start, order, offsets, indices, count_only, cap):
    n = pos.shape[0]
    r2max = radius * radius
    counts = np.zeros(n, np.int64)
    for i in nb.prange(n):
        walk = cell_walk(cid[i], ncell)
        m = 0
        base = 0 if count_only else (offsets[i] if cap == 0 else i * cap)
        for q in range(walk[3] * walk[4] * walk[5]):
            cell = walk_cell(q, walk, ncell, periodic)
            if cell < 0:
                continue
            for s in range(start[cell], start[cell + 1]):
                j = order[s]
                if j == i:
                    continue
                if separation2(pos, i, j, length, periodic)[3] < r2max:
                    if not count_only and (cap == 0 or m < cap):
                        indices[base + m] = j
                    m += 1
        counts[i] = m
    return counts


@nb.njit(cache=True, parallel=True)
def _compact(buf, cap, counts, offsets, indices):
    for i in nb.prange(counts.shape[0]):
        o = offsets[i]
        for k in range(counts[i]):
            indices[o + k] = buf[i * cap + k]


@nb.njit(cache=True, inline="always")
def cell_runs(cell, ncell, periodic, start, runs):
    """The slots of the 3^d cells around ``cell`` (a linear cell index), in the scan order
    of :func:`neighbour_list` (cells x-major, then by slot), as half-open slot ranges
    ``runs[k, 0]:runs[k, 1]``; ranges that touch are merged (in 2D the three cells of a
    column are one range). Returns the number of ranges (at most 27)."""
    walk = cell_walk(cell, ncell)
    nr = 0
    for q in range(walk[3] * walk[4] * walk[5]):
        k = walk_cell(q, walk, ncell, periodic)
        if k < 0:
            continue
        s0 = start[k]
        s1 = start[k + 1]
        if s1 == s0:
            continue
        if nr > 0 and runs[nr - 1, 1] == s0:
            runs[nr - 1, 1] = s1
        else:
            runs[nr, 0] = s0
            runs[nr, 1] = s1
            nr += 1
    return nr


@nb.njit(cache=True, parallel=True)
def _sort_positions(order, cid, pos, scell, spos):
    for s in nb.prange(order.shape[0]):
        i = order[s]
        scell[s] = cid[i]
        spos[s, 0] = pos[i, 0]
        spos[s, 1] = pos[i, 1]
        spos[s, 2] = pos[i, 2]


@dataclass
class CellList:
    """Particles sorted by cell (a stable counting sort, rebuilt every step).

    Slot ``s`` holds particle ``order[s]``; cell ``k`` holds slots ``start[k]:start[k+1]``
    in ascending particle index; ``scell[s]`` is the cell of slot ``s`` and ``spos`` the
    positions in slot order [m]. :func:`cell_runs` gives the slots around a cell, so pair
    loops run over contiguous memory without a stored neighbour list. ``ncell``,
    ``length`` and ``periodic`` as in :func:`cell_geometry`; ``radius`` the search radius [m]."""

    order: np.ndarray
    start: np.ndarray
    scell: np.ndarray
    spos: np.ndarray
    ncell: np.ndarray
    length: np.ndarray
    periodic: np.ndarray
    radius: float


def cell_list(pos: np.ndarray, radius: float, box_lo: np.ndarray, box_hi: np.ndarray,
              periodic: np.ndarray, geometry: tuple | None = None) -> CellList:
    """Bin the (N, 3) positions [m] into cells at least ``radius`` [m] wide and sort them
    by cell (arguments as :func:`neighbour_list`), in O(N)."""
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    periodic = np.asarray(periodic, dtype=np.bool_)
    lo, length, ncell, cell = geometry or cell_geometry(pos, radius, box_lo, box_hi, periodic)
    cid, start, order = _bin(pos, lo, cell, ncell)
    scell = np.empty_like(cid)
    spos = np.empty_like(pos)
    _sort_positions(order, cid, pos, scell, spos)
    return CellList(order, start, scell, spos, ncell, length, periodic, float(radius))


@dataclass
class NeighbourList:
    """Compressed neighbour list: neighbours of ``i`` are ``indices[offsets[i]:offsets[i+1]]``."""

    offsets: np.ndarray
    indices: np.ndarray
    radius: float

    def of(self, i: int) -> np.ndarray:
        return self.indices[self.offsets[i]:self.offsets[i + 1]]

    @property
    def n_pairs(self) -> int:
        return int(self.indices.size)


def cell_geometry(pos: np.ndarray, radius: float, box_lo: np.ndarray, box_hi: np.ndarray,
                  periodic: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cell grid for a search radius [m]: origin ``lo`` [m], periodic lengths ``length``
    [m] (0 on closed axes), cells per axis ``ncell`` and cell size ``cell`` [m]. Cells are
    at least one radius wide; on closed axes they cover the particles' bounding box; the
    table is coarsened to keep it O(N) for sparse clouds."""
    n = pos.shape[0]
    pmin, pmax = _bounds(pos) if n else (np.zeros(3), np.zeros(3))
    return cell_geometry_of_bounds(pmin, pmax, n, radius, box_lo, box_hi, periodic)


def cell_geometry_of_bounds(pmin: np.ndarray, pmax: np.ndarray, n: int, radius: float, box_lo: np.ndarray,
                            box_hi: np.ndarray, periodic: np.ndarray):
    """:func:`cell_geometry` of ``n`` particles whose per-axis bounds are ``pmin, pmax``
    [m] (a distributed run reduces the bounds over the ranks and so gets the serial cells)."""
    lo = np.empty(3)
    length = np.zeros(3)
    ncell = np.ones(3, np.int64)
    cell = np.ones(3)
    for a in range(3):
        if periodic[a]:
            lo[a], length[a] = box_lo[a], box_hi[a] - box_lo[a]
            if length[a] < 2 * radius:
                raise ValueError(f"periodic axis {a} is {length[a]:g} m long, shorter than 2 x the support {radius:g} m")
            ncell[a] = max(1, int(length[a] // radius))
            cell[a] = length[a] / ncell[a]
        else:
            lo[a] = pmin[a]
            ext = pmax[a] - lo[a]
            ncell[a] = max(1, int(ext // radius) + 1)
            cell[a] = radius
    # keep the cell table O(N) for sparse clouds
    while ncell.prod() > 8 * n + 1024:
        for a in range(3):
            if ncell[a] > 1:
                ncell[a] = max(1, ncell[a] // 2)
                cell[a] = (length[a] / ncell[a]) if periodic[a] else cell[a] * 2.0
    return lo, length, ncell, cell


def neighbour_list(pos: np.ndarray, radius: float, box_lo: np.ndarray, box_hi: np.ndarray,
                   periodic: np.ndarray, capacity: int = 0, geometry: tuple | None = None) -> NeighbourList:
    """All pairs closer than ``radius`` [m].

    Parameters
    ----------
    pos : (N, 3) float64 positions [m]; on periodic axes inside ``[box_lo, box_hi)``.
    radius : search radius [m] (the kernel support).
    box_lo, box_hi : (3,) box corners [m]; used on periodic axes (elsewhere the cells
        cover the particles' bounding box).
    periodic : (3,) bool, periodic axes. A periodic axis must be at least 2 radii long.
    capacity : expected maximum number of neighbours of a particle. With 0 the cells are
        scanned twice (count, then fill); otherwise once into a buffer of N x capacity
        (rescanned with a larger one if a particle has more neighbours), then compacted.
    geometry : ``(lo, length, ncell, cell)`` of the cells (default: :func:`cell_geometry`
        of ``pos``); a distributed run passes the cells of the whole particle set.
    """
    pos = np.ascontiguousarray(pos, dtype=np.float64)
    periodic = np.asarray(periodic, dtype=np.bool_)
    n = pos.shape[0]
    lo, length, ncell, cell = geometry or cell_geometry(pos, radius, box_lo, box_hi, periodic)
    cid, start, order = _bin(pos, lo, cell, ncell)
    dummy = np.zeros(1, np.int64)
    offsets = np.zeros(n + 1, np.int64)
    if capacity > 0:
        buf = np.empty(n * capacity, np.int64)
        counts = _scan(pos, radius, length, periodic, ncell, cid, start, order, dummy, buf, False, capacity)
        if n and counts.max() > capacity:
            return neighbour_list(pos, radius, box_lo, box_hi, periodic, int(counts.max()), geometry)
        np.cumsum(counts, out=offsets[1:])
        indices = np.empty(offsets[-1], np.int64)
        _compact(buf, capacity, counts, offsets, indices)
    else:
        counts = _scan(pos, radius, length, periodic, ncell, cid, start, order, dummy, dummy, True, 0)
        np.cumsum(counts, out=offsets[1:])
        indices = np.empty(offsets[-1], np.int64)
        _scan(pos, radius, length, periodic, ncell, cid, start, order, offsets, indices, False, 0)
    return NeighbourList(offsets, indices, float(radius))
