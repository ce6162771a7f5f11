"""Active tiles: the blocks of a grid whose cells can change in the next explicit step.

The martensite and bainite updates are local: the new φ, id and carbon of a cell are a
fixed function of the old values in its 3×3×3 neighbourhood (and of the plate tables). So if
no cell of that neighbourhood changed in the last step, the cell keeps its value in this
one, bit for bit. The grid's interior is cut into cubes of ``size``³ cells (tiles); a tile
is *changed* when a kernel wrote a different value into any of its cells (or a nucleus, a
release or a restart wrote there), and *active* in the next step when it or one of its 26
neighbour tiles changed. Only active tiles are updated; an inactive tile keeps its value in
both time-level buffers (it held the same value in both since it last changed), so the
swap of the buffers needs no copy. This is exactly the dense update, and in particular
untransformed austenite of uniform carbon far from any plate, plate interiors that have
reached their fixed point and frozen sub-units cost nothing.

The plate tables may change between steps only in ways that keep an unchanged cell
unchanged: a new plate's id appears only in the cells its seed writes (marked changed), and
a sub-unit that stops growing freezes its cells and can claim no more austenite.

A model with two coupled fields (bainite: φ and carbon) may *split* the flags. The φ step
keeps its own changed flags (φ or id changed) and a *growing* flag per tile (the tile holds a
cell of a sub-unit that still grows). A cell's new φ depends on its carbon only if it
belongs to a growing sub-unit or may join one (a growing cell among its neighbours), so the
φ step needs only the active tiles next to a φ change or to a growing tile: where only
carbon moves, through austenite far from any growing sub-unit, φ is not stepped. The
carbon potential is pointwise, so it needs only the tiles that changed (not their
neighbours). Both are again exactly the dense update.

:class:`ActiveTiles` holds the per-tile flags of one slab; periodic axes wrap the
neighbourhood of the tiles (a periodic boundary reads the opposite face). A distributed
slab learns of changes in its neighbours' planes by comparing the halo planes it receives
with those of the last step (:meth:`ActiveTiles.halo_tiles`).
"""
from __future__ import annotations

import numba as nb
import numpy as np

#: tile edge [cells]: 8³ = 512 cells, the size the tiled kernels were measured with
#: (docs/performance.md)
TILE = 8


@nb.njit(cache=True, inline="always")
def tile_box(t, tile, nty, ntz, i_lo, i_end, ny, nz):
    """Padded index ranges (ia, ib, ja, jb, ka, kb) of tile ``t``'s cells, x clipped to the
    planes ``i_lo .. i_end − 1``."""
    ia = 1 + (t // (nty * ntz)) * tile
    ja = 1 + ((t // ntz) % nty) * tile
    ka = 1 + (t % ntz) * tile
    return max(ia, i_lo), min(ia + tile, i_end), ja, min(ja + tile, ny + 1), ka, min(ka + tile, nz + 1)


def all_tiles(padded_shape, size: int = TILE):
    """(every tile's flat index, a zeroed changed-flag array) of a padded array's interior:
    the tile list of the dense update."""
    n = 1
    for m in padded_shape:
        n *= -(-(m - 2) // size)
    return np.arange(n, dtype=np.int64), np.zeros(n, dtype=np.uint8)


@nb.njit(cache=True)
def _dilate(changed, active, wrap):
    """active = changed dilated by one tile along each axis (wrapping where ``wrap``);
    returns the flat indices of the active tiles in C order."""
    nx, ny, nz = changed.shape
    active[...] = 0
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                if changed[i, j, k]:
                    for di in range(-1, 2):
                        a = i + di
                        if a < 0 or a >= nx:
                            if not wrap[0]:
                                continue
                            a %= nx
                        for dj in range(-1, 2):
                            b = j + dj
                            if b < 0 or b >= ny:
                                if not wrap[1]:
                                    continue
                                b %= ny
                            for dk in range(-1, 2):
                                c = k + dk
                                if c < 0 or c >= nz:
                                    if not wrap[2]:
                                        continue
                                    c %= nz
                                active[a, b, c] = 1
    return np.flatnonzero(active.reshape(-1))


@nb.njit(cache=True)
def _refresh_split(changed, changed_phi, growing, active, need, wrap):
    """The split flags' lists (:meth:`ActiveTiles.refresh`): (changed tiles, active
    tiles, the active tiles the φ step needs); clears both changed flags."""
    flat = changed.reshape(-1)
    fphi = changed_phi.reshape(-1)
    fgrow = growing.reshape(-1)
    for t in range(flat.size):
        if fphi[t]:
            flat[t] = 1
    changed_tiles = np.flatnonzero(flat)
    tiles = _dilate(changed, active, wrap)
    for t in range(fphi.size):
        if fgrow[t]:
            fphi[t] = 1
    _dilate(changed_phi, need, wrap)
    fneed = need.reshape(-1)
    keep = np.empty(tiles.size, dtype=np.bool_)
    for n in range(tiles.size):
        keep[n] = fneed[tiles[n]] != 0
    flat[:] = 0
    fphi[:] = 0
    return changed_tiles, tiles, tiles[keep]


@nb.njit(cache=True, parallel=True)
def _differing_tiles(changed, tile, a, b):
    """Set ``changed`` on every tile where padded arrays ``a`` and ``b`` differ (interior)."""
    ntx, nty, ntz = changed.shape
    nx, ny, nz = a.shape[0] - 2, a.shape[1] - 2, a.shape[2] - 2
    for t in nb.prange(ntx * nty * ntz):
        ti = t // (nty * ntz)
        tj = (t // ntz) % nty
        tk = t % ntz
        if changed[ti, tj, tk]:
            continue
        ia, ib, ja, jb, ka, kb = tile_box(t, tile, nty, ntz, 1, nx + 1, ny, nz)
        for i in range(ia, ib):
            for j in range(ja, jb):
                for k in range(ka, kb):
                    if a[i, j, k] != b[i, j, k]:
                        changed[ti, tj, tk] = 1
                        break
                if changed[ti, tj, tk]:
                    break
            if changed[ti, tj, tk]:
                break


def _grow(a: np.ndarray, axis: int, wrap: bool) -> np.ndarray:
    """``a`` or its neighbours ±1 along ``axis`` (wrapping if ``wrap``)."""
    out = a.copy()
    for d in (-1, 1):
        r = np.roll(a, d, axis=axis)
        if not wrap:
            edge = [slice(None)] * a.ndim
            edge[axis] = 0 if d == 1 else -1
            r[tuple(edge)] = False
        out |= r
    return out


class ActiveTiles:
    """Changed/active flags of the tiles of one slab's interior (``shape`` cells).

    Per step: :meth:`refresh` turns the flags of the last step into the list of active
    tiles (``self.tiles``) and clears them; the tiled kernels set ``self.changed`` where
    they wrote a different value; :meth:`mark_box` / :meth:`mark_mask` flag the tiles an
    outside write touched. ``wrap`` per axis: a periodic axis held whole by this slab.
    """

    def __init__(self, shape, size: int = TILE, wrap=(False, False, False), split: bool = False):
        self.size = int(size)
        self.shape = tuple(int(n) for n in shape)
        self.nt = tuple(-(-n // self.size) for n in self.shape)
        self.changed = np.ones(self.nt, dtype=np.uint8)
        self._active = np.zeros(self.nt, dtype=np.uint8)
        self.wrap = np.array(wrap, dtype=np.bool_)
        self.tiles = np.arange(int(np.prod(self.nt)), dtype=np.int64)
        #: split flags (module docstring): the φ step writes ``changed_phi`` and
        #: ``growing``, the other field's kernels ``changed``; :meth:`refresh` lists
        #: ``tiles`` (active for any field), ``changed_tiles`` (changed, undilated) and
        #: ``phi_tiles`` (the active tiles the φ step needs)
        self.split = bool(split)
        if self.split:
            self.changed_phi = np.ones(self.nt, dtype=np.uint8)
            self.growing = np.ones(self.nt, dtype=np.uint8)
            self._need = np.zeros(self.nt, dtype=np.uint8)
            self.changed_tiles = self.tiles
            self.phi_tiles = self.tiles
        self._halo: dict[str, np.ndarray] = {}
        self.tile_updates = 0   # tiles listed active, summed over steps (statistics)
        self.phi_tile_updates = 0
        self.refreshes = 0

    @property
    def n_tiles(self) -> int:
        return int(np.prod(self.nt))

    @property
    def _flags(self) -> tuple[np.ndarray, ...]:
        """The changed flags a write from outside the step sets: with split flags, those of
        every field (the write may have touched any of them)."""
        return (self.changed, self.changed_phi) if self.split else (self.changed,)

    def mark_all(self) -> None:
        """Every tile changed (a new or restored state: the next step is dense)."""
        for f in self._flags:
            f[...] = 1
        if self.split:
            self.growing[...] = 1
        self._halo.clear()

    def mark_box(self, lo, hi) -> None:
        """Flag the tiles of interior cells ``lo[d] <= i < hi[d]`` (local indices)."""
        s = self.size
        sl = tuple(slice(max(int(a), 0) // s, -(-min(int(b), n) // s)) for a, b, n in zip(lo, hi, self.shape))
        for f in self._flags:
            f[sl] = 1

    def mark_mask(self, mask: np.ndarray) -> None:
        """Flag the tiles holding a True cell of the interior-shaped ``mask``."""
        if not mask.any():
            return
        s = self.size
        pad = [(0, -n % s) for n in mask.shape]
        m = np.pad(mask, pad).reshape(self.nt[0], s, self.nt[1], s, self.nt[2], s).any(axis=(1, 3, 5))
        for f in self._flags:
            f |= m

    def mark_differences(self, pairs) -> None:
        """Flag the tiles where the two buffers of any (current, other) pair differ: a
        write from outside the model's step (both buffers agree on every tile that did not
        change in the last step)."""
        diff = np.zeros(self.nt, dtype=np.uint8)
        for a, b in pairs:
            if a is not None and b is not None:
                _differing_tiles(diff, self.size, a, b)
        for f in self._flags:
            f |= diff

    def refresh(self) -> np.ndarray:
        """The active tiles of this step (flat indices, C order); clears the flags."""
        if self.split:
            # the φ step: the active tiles next to a φ change or to a growing tile
            self.changed_tiles, self.tiles, self.phi_tiles = _refresh_split(
                self.changed, self.changed_phi, self.growing, self._active, self._need, self.wrap)
            self.phi_tile_updates += self.phi_tiles.size
        else:
            self.tiles = _dilate(self.changed, self._active, self.wrap)
            self.changed[...] = 0
        self.tile_updates += self.tiles.size
        self.refreshes += 1
        return self.tiles

    def threads(self, most: int) -> int:
        """Threads for this step's tiled kernels: one while the active cells are fewer
        than :data:`mesosteel.pf.base.PARALLEL_MIN_CELLS` (a parallel launch then costs
        more than it saves, and waits for a second core on a loaded machine), else ``most``."""
        from .base import PARALLEL_MIN_CELLS

        return most if self.tiles.size * self.size**3 >= PARALLEL_MIN_CELLS else 1

    @property
    def active_fraction(self) -> float:
        return self.tiles.size / self.n_tiles

    def halo_tiles(self, arrays: dict[str, np.ndarray], side: int) -> np.ndarray:
        """The active tiles of the first (``side = 0``) or last (1) layer of x tiles plus
        those whose halo plane (padded plane 0 or nx + 1 of any of ``arrays``) differs from
        the one received in the last step, dilated along y and z; for the update of the
        plane next to that halo once it has arrived."""
        nx = self.shape[0]
        plane = 0 if side == 0 else nx + 1
        col = np.zeros(self.nt[1:], dtype=bool)
        s = self.size
        for name, a in arrays.items():
            key = f"{name}{side}"
            h = a[plane, 1:-1, 1:-1]
            old = self._halo.get(key)
            if old is None:
                col[...] = True
            else:
                diff = h != old
                if diff.any():
                    pad = [(0, -n % s) for n in diff.shape]
                    col |= np.pad(diff, pad).reshape(self.nt[1], s, self.nt[2], s).any(axis=(1, 3))
            self._halo[key] = h.copy()
        layer = 0 if side == 0 else self.nt[0] - 1
        per_layer = self.nt[1] * self.nt[2]
        if col.any():
            col = _grow(_grow(col, 0, self.wrap[1]), 1, self.wrap[2])
        mine = self.tiles[(self.tiles // per_layer) == layer] - layer * per_layer
        flags = col.reshape(-1).copy()
        flags[mine] = True
        return layer * per_layer + np.flatnonzero(flags)
