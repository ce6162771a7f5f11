"""Numba kernel of the martensite phase-field update (thesis Eq. 3.19 with the sign of docs/thesis-notes.md §2.2,
driving force Eq. 3.31 per cell, the cell's id selecting its plate).

Everything here works in *grid units for the gradients*: ∇φ is the difference of φ per grid
spacing (dimensionless), as the thesis' driving force needs (docs/thesis-notes.md §2.4); the Laplacian is
∇²φ·Δx² and is multiplied by ε²/Δx² [J/m³] by the caller's coefficient. All energy
coefficients are J/m³, so ``rate`` is in 1/s with the mobility in m³/(J s).

Stencils
--------
``stencil = 0`` (isotropic, default): the D3Q27 lattice weights w₀ = 8/27 (rest),
2/27 (6 faces), 1/54 (12 edges), 1/216 (8 corners), c_s² = 1/3:

    ∇φ  ≈ (1/c_s²) Σ_e w_e e φ(x+e),        ∇²φ ≈ (2/c_s²) Σ_e w_e [φ(x+e) − φ(x)],

both isotropic to leading order in the error term (no cubic lattice anisotropy at O(Δx²)).
``stencil = 1``: 2-point central differences and the 7-point Laplacian (the thesis'
"6-neighbour" scheme), kept to show the lattice misorientation it causes.

Ids and masking
---------------
``ids`` (padded, ghosts −1): 0 grain boundary / domain face, 1..n_grains austenite grains,
larger ids plates. ``parent[id]`` is the austenite grain of a plate (−1 for other ids);
``Q[id]`` the symmetric driving-force matrix [J/m³] (xx, yy, zz, xy, xz, yz) in the sample
frame. A plate cell sees every neighbour of another id as φ = 0 (other plates, boundaries,
other grains act as austenite walls it cannot enter). An austenite cell joins plate p
(``ids_new = p``) when one of its 26 neighbours belongs to p, p's parent is this grain and
that neighbour's φ exceeds ``claim``; the neighbour with the largest φ wins.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .tiles import TILE, all_tiles, tile_box

_W_ISO = np.zeros((3, 3, 3))
for _a in range(3):
    for _b in range(3):
        for _c in range(3):
            _n = abs(_a - 1) + abs(_b - 1) + abs(_c - 1)
            _W_ISO[_a, _b, _c] = (8 / 27, 2 / 27, 1 / 54, 1 / 216)[_n]
_W_ISO.setflags(write=False)


def isotropic_weights() -> np.ndarray:
    """D3Q27 weights w[di+1, dj+1, dk+1] (sum 1)."""
    return _W_ISO.copy()


@nb.njit(cache=True, inline="always")
def _dwell(p):
    return p * (1.0 - p) * (1.0 - 2.0 * p)


@nb.njit(cache=True, inline="always")
def _neighbour_table(w, sx, sy):
    """Flat offsets, weights and unit vectors of the 27 neighbours (C order of di, dj, dk)."""
    offs = np.empty(27, dtype=np.int64)
    wts = np.empty(27)
    ex = np.empty(27)
    ey = np.empty(27)
    ez = np.empty(27)
    m = 0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dk in range(-1, 2):
                offs[m] = di * sx + dj * sy + dk
                wts[m] = w[di + 1, dj + 1, dk + 1]
                ex[m] = di
                ey[m] = dj
                ez[m] = dk
                m += 1
    return offs, wts, ex, ey, ez


@nb.njit(cache=True, parallel=True, fastmath=False)
def step_tiles(tiles, ntiles, tile, changed, phi, ids, phi_new, ids_new, dforce, parent, Q, n_grains, w,
               stencil, a_lap, a_well, scale, mobility, dt, claim, i_lo=1, i_hi=-1):
    """One explicit Euler step on the cells of the listed tiles of padded arrays.

    Parameters
    ----------
    tiles : int64, the first ``ntiles`` entries flat indices (C order) of ``tile``³ blocks of
        the interior (:mod:`mesosteel.pf.tiles`); the cells of the other tiles must be left
        unchanged by this step (no cell of their neighbourhoods changed) and hold the same
        values in both buffers
    changed : uint8 (number of tiles,); set to 1 for every tile in which φ or an id changed
    phi, phi_new : float64 (nx+2, ny+2, nz+2); ghosts 0
    ids, ids_new : int64, same shape; ghosts −1
    dforce : float64, same shape; receives the scaled driving force S·g [J/m³] (0 off plates)
    parent : int64 (n_ids,); Q : float64 (n_ids, 6) [J/m³]
    w : float64 (3, 3, 3) isotropic weights
    stencil : 0 isotropic 27-point, 1 central 2-point / 7-point
    a_lap : ε²/Δx² [J/m³]; a_well : 1/(2ω) [J/m³]; scale : S; mobility [m³/(J s)]; dt [s]
    claim : φ a plate neighbour must exceed for an austenite cell to join the plate
    i_lo, i_hi : padded x-planes ``i_lo .. i_hi − 1`` to update (default all, 1 .. nx): a
        distributed run updates the planes that need no halo while the halo is in flight

    Returns
    -------
    number of cells that changed id (joined a plate) in this step
    """
    nx = phi.shape[0] - 2
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    sy = nz + 2
    sx = (ny + 2) * (nz + 2)
    # flat views and neighbour tables: unsigned flat indices let Numba skip the
    # negative-index wraparound test on every neighbour access
    ph = phi.reshape(-1)
    idf = ids.reshape(-1)
    phn = phi_new.reshape(-1)
    idn = ids_new.reshape(-1)
    dff = dforce.reshape(-1)
    offs, wts, ex, ey, ez = _neighbour_table(w, sx, sy)
    nty = (ny + tile - 1) // tile
    ntz = (nz + tile - 1) // tile
    i_end = nx + 1 if i_hi < 0 else i_hi
    nclaim = np.zeros(ntiles, dtype=np.int64)
    for tt in nb.prange(ntiles):
        t = tiles[tt]
        ia, ib, ja, jb, ka, kb = tile_box(t, tile, nty, ntz, i_lo, i_end, ny, nz)
        ch = False
        for i in range(ia, ib):
            for j in range(ja, jb):
                base = i * sx + j * sy
                for k in range(ka, kb):
                    c = np.uint64(base + k)
                    a = idf[c]
                    p0 = ph[c]
                    if a >= 1 and a <= n_grains:
                        # austenite: join the plate of this grain with the largest neighbouring phi
                        best = -1
                        bphi = claim
                        for di in range(-1, 2):
                            for dj in range(-1, 2):
                                row = base + k + di * sx + dj * sy
                                for dk in range(-1, 2):
                                    q = np.uint64(row + dk)
                                    b = idf[q]
                                    if b > n_grains:
                                        if parent[b] == a:
                                            pb = ph[q]
                                            if pb > bphi:
                                                bphi = pb
                                                best = b
                        if best < 0:
                            phn[c] = p0
                            idn[c] = a
                            dff[c] = 0.0
                            continue
                        a = best
                        nclaim[tt] += 1
                        ch = True
                    idn[c] = a
                    if a <= n_grains:
                        # grain boundary / face (id 0): never transforms
                        phn[c] = p0
                        dff[c] = 0.0
                        continue
                    # plate cell: masked neighbourhood (other ids read as phi = 0)
                    pc = p0 if idf[c] == a else 0.0  # 0 for a cell joining the plate now
                    gx = 0.0
                    gy = 0.0
                    gz = 0.0
                    lap = 0.0
                    if stencil == 0:
                        sw = 0.0
                        for m in range(27):
                            q = np.uint64(base + k + offs[m])
                            if idf[q] == a:
                                wv = wts[m] * ph[q]
                                sw += wv
                                gx += ex[m] * wv
                                gy += ey[m] * wv
                                gz += ez[m] * wv
                        gx *= 3.0
                        gy *= 3.0
                        gz *= 3.0
                        lap = 6.0 * (sw - pc)  # sum of the weights is 1
                    else:
                        # 2-point central gradient, 7-point Laplacian
                        c0 = base + k
                        q = np.uint64(c0 + sx)
                        vxp = ph[q] if idf[q] == a else 0.0
                        q = np.uint64(c0 - sx)
                        vxm = ph[q] if idf[q] == a else 0.0
                        q = np.uint64(c0 + sy)
                        vyp = ph[q] if idf[q] == a else 0.0
                        q = np.uint64(c0 - sy)
                        vym = ph[q] if idf[q] == a else 0.0
                        q = np.uint64(c0 + 1)
                        vzp = ph[q] if idf[q] == a else 0.0
                        q = np.uint64(c0 - 1)
                        vzm = ph[q] if idf[q] == a else 0.0
                        lap = vxp + vxm + vyp + vym + vzp + vzm - 6.0 * pc
                        gx = 0.5 * (vxp - vxm)
                        gy = 0.5 * (vyp - vym)
                        gz = 0.5 * (vzp - vzm)
                    g = scale * (Q[a, 0] * gx * gx + Q[a, 1] * gy * gy + Q[a, 2] * gz * gz
                                 + 2.0 * (Q[a, 3] * gx * gy + Q[a, 4] * gx * gz + Q[a, 5] * gy * gz))
                    hp = 30.0 * pc * pc * (1.0 - pc) * (1.0 - pc)
                    rate = mobility * (a_lap * lap - a_well * _dwell(pc) - hp * g)
                    pn = pc + dt * rate
                    phn[c] = pn
                    dff[c] = g
                    if pn != p0:
                        ch = True
        if ch:
            changed[t] = 1
    return nclaim.sum()


def step_kernel(phi, ids, phi_new, ids_new, dforce, parent, Q, n_grains, w,
                stencil, a_lap, a_well, scale, mobility, dt, claim, i_lo=1, i_hi=-1):
    """The dense step: :func:`step_tiles` on every tile (same arguments after ``tiles``,
    ``ntiles``, ``tile``, ``changed``); returns the number of cells that joined a plate."""
    tiles, changed = all_tiles(phi.shape)
    return step_tiles(tiles, tiles.size, TILE, changed, phi, ids, phi_new, ids_new, dforce, parent, Q, n_grains,
                      w, stencil, a_lap, a_well, scale, mobility, dt, claim, i_lo, i_hi)


@nb.njit(cache=True)
def boundary_cells(ids):
    """Flat indices (C order of the interior) of the interior cells of padded ``ids`` with
    id 0 (grain boundaries and domain faces)."""
    nx, ny, nz = ids.shape[0] - 2, ids.shape[1] - 2, ids.shape[2] - 2
    n = 0
    for i in range(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                if ids[i, j, k] == 0:
                    n += 1
    out = np.empty(n, dtype=np.int64)
    n = 0
    for i in range(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                if ids[i, j, k] == 0:
                    out[n] = ((i - 1) * ny + (j - 1)) * nz + (k - 1)
                    n += 1
    return out


@nb.njit(cache=True)
def surviving(ids, flat):
    """The entries of ``flat`` (interior flat indices) whose cell still has id 0."""
    ny, nz = ids.shape[1] - 2, ids.shape[2] - 2
    keep = np.empty(flat.size, dtype=np.bool_)
    for m in range(flat.size):
        f = flat[m]
        keep[m] = ids[f // (ny * nz) + 1, (f // nz) % ny + 1, f % nz + 1] == 0
    return flat[keep]
