"""Transfers between SPH particles and the cells of a uniform grid.

Weights: a particle ``p`` at ``x_p`` with volume ``V_p = m_p / ρ_p`` and a cell ``c`` with
centre ``x_c`` interact with ``w_cp = V_p W(|x_c − x_p|, h)``, W an SPH kernel of
:mod:`mesosteel.sph.kernels` with support ``R`` (``h`` for Lucy, ``2h`` for the others).

Intensive fields (velocity, temperature, concentration), normalised (Shepard) interpolation:

- particles → grid: ``f_c = Σ_p w_cp f_p / Σ_p w_cp`` (a cell with no particle in reach keeps
  a fill value and is flagged in the returned mask);
- grid → particles: ``f_p = Σ_c W_cp f_c / Σ_c W_cp``.

Both reproduce a constant field exactly.

Extensive quantities (solute amount in mol, energy in J), conservative partitions:

- particles → grid: each particle splits its amount over the cells in reach,
  ``Q_c = Σ_p (W_cp / S_p) Q_p`` with ``S_p = Σ_c W_cp``, so ``Σ_c Q_c = Σ_p Q_p``;
- grid → particles: each cell splits its amount over the particles in reach,
  ``Q_p = Σ_c (w_cp / S_c) Q_c`` with ``S_c = Σ_p w_cp``, so ``Σ_p Q_p = Σ_c Q_c``
  (a cell that holds an amount but has no particle in reach keeps it; it is returned).

Positions are in metres (or the model's length unit, the same for grid and particles);
the grid is cell-centred: cell ``(i, j, k)`` has centre ``lo + (i + ½, j + ½, k + ½) Δx``.
Arrays on the grid are interior arrays indexed ``[x, y(, z)]`` like
:meth:`mesosteel.pf.grid.Grid.interior`; a 2D grid is ``(nx, ny)``.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from ..errors import CaseError
from ..sph.kernels import get_kernel, kernel_w
from ..sph.neighbours import min_image


# --- binning of particles into bins of the kernel's support -----------------------------
@nb.njit(cache=True)
def _bin_particles(pos, lo, size, nbin, dim, periodic):
    n = pos.shape[0]
    cid = np.empty(n, dtype=np.int64)
    for p in range(n):
        flat = 0
        for a in range(dim - 1, -1, -1):
            b = int(np.floor((pos[p, a] - lo[a]) / size[a]))
            if periodic[a]:
                b %= nbin[a]
            else:
                b = min(max(b, 0), nbin[a] - 1)
            flat = flat * nbin[a] + b
        cid[p] = flat
    total = 1
    for a in range(dim):
        total *= nbin[a]
    start = np.zeros(total + 1, dtype=np.int64)
    for p in range(n):
        start[cid[p] + 1] += 1
    for b in range(total):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        order[fill[cid[p]]] = p
        fill[cid[p]] += 1
    return start, order


# minimum image: positions on periodic axes are wrapped into the box by Transfer.bind, so
# |d| < length and one image is enough (the support must be below half the box)
_sep = min_image


# --- cell-centric sums: Σ_p (coef_p) W_cp (val_p), parallel over cells ------------------
@nb.njit(cache=True, inline="always")
def _bin_range(b, nb_, periodic):
    """Bin offsets to scan around bin ``b`` of ``nb_`` (each bin once)."""
    if periodic:
        if nb_ >= 3:
            return -1, 1
        return -b, nb_ - 1 - b
    return max(-1, -b), min(1, nb_ - 1 - b)


@nb.njit(cache=True, parallel=True)
def _cell_sum(val, coef, pos, start, lo, dx, shape, length, periodic, nbin, size, dim, code, h, out, norm):
    # val, coef, pos in bin order: the particles of a bin are contiguous in memory
    ncell = shape[0] * shape[1] * shape[2]
    nyz = shape[1] * shape[2]
    for c in nb.prange(ncell):
        # cell centre and its bin, per axis (unused axes: 0)
        xc0 = lo[0] + (c // nyz + 0.5) * dx
        xc1 = lo[1] + ((c // shape[2]) % shape[1] + 0.5) * dx
        xc2 = lo[2] + (c % shape[2] + 0.5) * dx
        b0 = min(max(int(np.floor((xc0 - lo[0]) / size[0])), 0), nbin[0] - 1)
        b1 = min(max(int(np.floor((xc1 - lo[1]) / size[1])), 0), nbin[1] - 1) if dim > 1 else 0
        b2 = min(max(int(np.floor((xc2 - lo[2]) / size[2])), 0), nbin[2] - 1) if dim > 2 else 0
        r00, r01 = _bin_range(b0, nbin[0], periodic[0])
        r10, r11 = _bin_range(b1, nbin[1], periodic[1]) if dim > 1 else (0, 0)
        r20, r21 = _bin_range(b2, nbin[2], periodic[2]) if dim > 2 else (0, 0)
        acc = 0.0
        wsum = 0.0
        for o2 in range(r20, r21 + 1):
            q2 = (b2 + o2) % nbin[2] if dim > 2 else 0
            for o1 in range(r10, r11 + 1):
                q1 = (b1 + o1) % nbin[1] if dim > 1 else 0
                for o0 in range(r00, r01 + 1):
                    q0 = (b0 + o0) % nbin[0]
                    # flat bin index as in _bin_particles: (q2 nb1 + q1) nb0 + q0
                    flat = q0
                    if dim > 1:
                        flat = q1 * nbin[0] + q0
                    if dim > 2:
                        flat = (q2 * nbin[1] + q1) * nbin[0] + q0
                    for p in range(start[flat], start[flat + 1]):
                        d0 = _sep(xc0 - pos[p, 0], length[0], periodic[0])
                        r2 = d0 * d0
                        if dim > 1:
                            d1 = _sep(xc1 - pos[p, 1], length[1], periodic[1])
                            r2 += d1 * d1
                        if dim > 2:
                            d2 = _sep(xc2 - pos[p, 2], length[2], periodic[2])
                            r2 += d2 * d2
                        w = kernel_w(code, np.sqrt(r2), h, dim) * coef[p]
                        acc += w * val[p]
                        wsum += w
        out[c] = acc
        norm[c] = wsum


# --- particle-centric sums: Σ_c (coef_c) W_cp (val_c), parallel over particles ----------
@nb.njit(cache=True, inline="always")
def _cell_range(x, lo, dx, n, reach, periodic):
    """Cells to visit along an axis around coordinate ``x`` (periodic: may run past the
    ends, wrapped by the caller; never more than the whole axis)."""
    centre = int(np.floor((x - lo) / dx))
    a, b = centre - reach, centre + reach
    if not periodic:
        return max(a, 0), min(b, n - 1)
    if b - a + 1 > n:
        return 0, n - 1
    return a, b


@nb.njit(cache=True, parallel=True)
def _particle_sum(val, coef, pos, lo, dx, shape, length, periodic, dim, code, h, support, out, norm):
    n = pos.shape[0]
    reach = int(np.ceil(support / dx)) + 1
    for p in nb.prange(n):
        i0, i1 = _cell_range(pos[p, 0], lo[0], dx, shape[0], reach, periodic[0])
        j0, j1 = _cell_range(pos[p, 1], lo[1], dx, shape[1], reach, periodic[1]) if dim > 1 else (0, 0)
        k0, k1 = _cell_range(pos[p, 2], lo[2], dx, shape[2], reach, periodic[2]) if dim > 2 else (0, 0)
        acc = 0.0
        wsum = 0.0
        for i in range(i0, i1 + 1):
            ii = i % shape[0]
            dxx = _sep(lo[0] + (ii + 0.5) * dx - pos[p, 0], length[0], periodic[0])
            for j in range(j0, j1 + 1):
                jj = j % shape[1]
                dyy = _sep(lo[1] + (jj + 0.5) * dx - pos[p, 1], length[1], periodic[1]) if dim > 1 else 0.0
                for k in range(k0, k1 + 1):
                    kk = k % shape[2]
                    dzz = _sep(lo[2] + (kk + 0.5) * dx - pos[p, 2], length[2], periodic[2]) if dim > 2 else 0.0
                    r = np.sqrt(dxx * dxx + dyy * dyy + dzz * dzz)
                    if r >= support:
                        continue
                    c = (ii * shape[1] + jj) * shape[2] + kk
                    w = kernel_w(code, r, h, dim) * coef[c]
                    acc += w * val[c]
                    wsum += w
        out[p] = acc
        norm[p] = wsum


class Transfer:
    """Particle ↔ grid transfers for one particle configuration.

    Parameters
    ----------
    shape : cells along x, y(, z).
    spacing : cell size Δx [m, or the model's length unit].
    h : smoothing length of the transfer kernel [same unit]; it should reach at least one
        cell and one particle from everywhere that matters (``h ≥ Δx`` and ``h ≥`` the
        particle spacing).
    kernel : an SPH kernel name (``wendland_c2`` by default).
    lo : the grid's lower corner [same unit] (default the origin).
    periodic : per axis, whether the grid (and the particles) are periodic.

    Call :meth:`bind` with the particles' positions and volumes before transferring; bind
    again after the particles move.
    """

    def __init__(self, shape, spacing: float, h: float, kernel: str = "wendland_c2", lo=None, periodic=None):
        self.dim = len(shape)
        if self.dim not in (2, 3):
            raise CaseError("transfer grid: expected 2 or 3 cell counts")
        if h <= 0 or spacing <= 0:
            raise CaseError("transfer: h and the grid spacing must be > 0")
        self.shape2 = tuple(int(n) for n in shape)
        self.shape = np.array(list(self.shape2) + [1] * (3 - self.dim), dtype=np.int64)
        self.dx = float(spacing)
        self.h = float(h)
        self.kernel = get_kernel(kernel)
        self.code = self.kernel.code
        self.support = self.kernel.support * self.h
        self.lo = np.zeros(3) if lo is None else np.array(list(lo) + [0.0] * (3 - len(lo)), dtype=np.float64)
        per = [False] * self.dim if periodic is None else list(periodic)
        self.periodic = np.array(per + [False] * (3 - self.dim), dtype=np.bool_)
        self.length = self.shape * self.dx
        nbin = np.maximum(1, np.floor(self.length / self.support).astype(np.int64))
        self.nbin = nbin
        self.size = self.length / nbin  # bins at least the support wide
        if any(self.periodic[a] and 2 * self.support > self.length[a] for a in range(self.dim)):
            raise CaseError(f"transfer: the kernel support {self.support:g} exceeds half the periodic box; "
                            "reduce h or enlarge the grid")
        self.pos = None

    # --- configuration --------------------------------------------------------------
    def bind(self, pos: np.ndarray, volume: np.ndarray) -> None:
        """Particles at ``pos`` (N × dim) [m] with volumes ``volume`` = m/ρ [m^dim]."""
        pos = np.ascontiguousarray(pos, dtype=np.float64)
        if pos.ndim != 2 or pos.shape[1] != self.dim:
            raise ValueError(f"pos must be (N, {self.dim})")
        self.pos = np.zeros((pos.shape[0], 3))
        self.pos[:, : self.dim] = pos
        for a in range(self.dim):  # periodic axes: into the box (minimum image needs it)
            if self.periodic[a]:
                self.pos[:, a] = self.lo[a] + np.mod(self.pos[:, a] - self.lo[a], self.length[a])
        self.volume = np.ascontiguousarray(volume, dtype=np.float64)
        self.start, self.order = _bin_particles(self.pos, self.lo, self.size, self.nbin, self.dim, self.periodic)
        self._spos = np.ascontiguousarray(self.pos[self.order])
        self._S_c = self._S_p = None

    @property
    def S_c(self) -> np.ndarray:
        """Σ_p V_p W_cp per cell (computed on first use after :meth:`bind`)."""
        if self._S_c is None:
            self._S_c = self._to_cells(np.ones(len(self.volume)), self.volume)[1]
        return self._S_c

    @property
    def S_p(self) -> np.ndarray:
        """Σ_c W_cp per particle (computed on first use after :meth:`bind`)."""
        if self._S_p is None:
            ones_c = np.ones(int(np.prod(self.shape)))
            self._S_p = self._to_particles(ones_c, ones_c)[1]
        return self._S_p

    def _to_cells(self, val, coef):
        n = int(np.prod(self.shape))
        out, norm = np.empty(n), np.empty(n)
        o = self.order
        _cell_sum(np.asarray(val, dtype=np.float64)[o], np.asarray(coef, dtype=np.float64)[o],
                  self._spos, self.start, self.lo, self.dx, self.shape, self.length, self.periodic,
                  self.nbin, self.size, self.dim, self.code, self.h, out, norm)
        return out, norm

    def _to_particles(self, val, coef):
        n = self.pos.shape[0]
        out, norm = np.empty(n), np.empty(n)
        _particle_sum(np.ascontiguousarray(val, dtype=np.float64).ravel(), np.ascontiguousarray(coef, dtype=np.float64),
                      self.pos, self.lo, self.dx, self.shape, self.length, self.periodic, self.dim, self.code,
                      self.h, self.support, out, norm)
        return out, norm

    def _need(self):
        if self.pos is None:
            raise RuntimeError("Transfer.bind(pos, volume) first")

    def _grid(self, flat):
        return flat.reshape(self.shape2)

    # --- intensive fields -----------------------------------------------------------
    def interpolate_to_grid(self, values: np.ndarray, fill: float = 0.0):
        """Normalised interpolation of a particle field onto cell centres.

        Returns ``(field, covered)``: the grid field (``fill`` where no particle reaches)
        and the boolean mask of cells some particle reaches.
        """
        self._need()
        acc, wsum = self._to_cells(values, self.volume)
        covered = wsum > 0
        f = np.full_like(acc, float(fill))
        f[covered] = acc[covered] / wsum[covered]
        return self._grid(f), self._grid(covered)

    def interpolate_to_particles(self, field: np.ndarray) -> np.ndarray:
        """Normalised interpolation of a grid field at the particles (every particle
        inside the grid reaches some cell)."""
        self._need()
        ones_c = np.ones(int(np.prod(self.shape)))
        acc, wsum = self._to_particles(np.asarray(field, dtype=np.float64).ravel(), ones_c)
        out = np.zeros_like(acc)
        ok = wsum > 0
        out[ok] = acc[ok] / wsum[ok]
        return out

    # --- extensive quantities -------------------------------------------------------
    def deposit_to_grid(self, amounts: np.ndarray) -> np.ndarray:
        """Split each particle's amount over the cells in reach: ``Σ_c Q_c = Σ_p Q_p``."""
        self._need()
        q = np.asarray(amounts, dtype=np.float64)
        if np.any(self.S_p <= 0):
            raise ValueError("a particle reaches no cell: it lies outside the grid by more than the support")
        return self._grid(self._to_cells(q / self.S_p, np.ones_like(q))[0])

    def distribute_to_particles(self, amounts: np.ndarray) -> tuple[np.ndarray, float]:
        """Split each cell's amount over the particles in reach: ``Σ_p Q_p = Σ_c Q_c``
        minus what lies in cells no particle reaches (returned as the second value)."""
        self._need()
        q = np.asarray(amounts, dtype=np.float64).ravel()
        reached = self.S_c > 0
        coef = np.zeros_like(q)
        coef[reached] = 1.0 / self.S_c[reached]
        out = self._to_particles(q * coef, np.ones_like(q))[0] * self.volume
        return out, float(q[~reached].sum())
