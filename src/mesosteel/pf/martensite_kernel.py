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

from .plate_cell import ROW_MIN, claim_plate, neighbour_table, plate_of_row, plate_phi, plate_row, plate_row_step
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


#: what a cell function returns: the cell kept its id and φ, its φ changed, it joined a plate
KEPT, STEPPED, JOINED = 0, 1, 2


@nb.njit(cache=True, inline="always")
def martensite_cell(fields, c, nbr, plates, Q, model, phi_new, ids_new, dforce):
    """One martensite step of cell ``c`` (arguments: the tuples of
    :mod:`mesosteel.pf.plate_cell`), written into the flat output views ``phi_new``,
    ``ids_new``, ``dforce`` [J/m³]; returns :data:`KEPT`, :data:`STEPPED` or :data:`JOINED`.

    An austenite cell may join a plate (:func:`~mesosteel.pf.plate_cell.claim_plate`); a
    grain-boundary or face cell (id 0) or an austenite cell that joins none keeps its φ; a
    plate cell steps φ (:func:`~mesosteel.pf.plate_cell.plate_phi`) with its plate's
    matrix ``Q[id]``. The CPU loop below and the CUDA kernel (:mod:`mesosteel.gpu.pf_cuda`)
    both call it. (The outputs are written here rather than returned: returning them from
    the several branches compiled 20 % slower.)"""
    ph = fields[0]
    idf = fields[1]
    n_grains = model[0]
    cu = np.uint64(c)
    a = idf[cu]
    p0 = ph[cu]
    joined = False
    if a >= 1 and a <= n_grains:
        best = claim_plate(fields, c, nbr, plates, a, n_grains, model[2])
        if best < 0:
            phi_new[cu] = p0
            ids_new[cu] = a
            dforce[cu] = 0.0
            return KEPT
        a = best
        joined = True
    ids_new[cu] = a
    if a <= n_grains or plates[1][a] == 0:
        # grain boundary / face (id 0)
        phi_new[cu] = p0
        dforce[cu] = 0.0
        return JOINED if joined else KEPT
    pn, g = plate_phi(fields, c, nbr, model, a, p0, plate_row(Q, a))
    phi_new[cu] = pn
    dforce[cu] = g
    if joined:
        return JOINED
    return STEPPED if pn != p0 else KEPT


@nb.njit(cache=True, inline="always")
def _tile_step(fields, box, nbr, plates, Q, model, phn, idn, dff, rows):
    """The cells of one tile (``box`` of :func:`~mesosteel.pf.tiles.tile_box`), cell by
    cell, or with ``rows`` (a constant) each z-row that lies in one plate as one
    :func:`~mesosteel.pf.plate_cell.plate_row_step`; returns (whether a cell changed, the
    number of cells that joined a plate)."""
    ia, ib, ja, jb, ka, kb = box
    sx, sy = nbr[5], nbr[6]
    n_grains = model[0]
    ch = False
    nclaim = 0
    for i in range(ia, ib):
        for j in range(ja, jb):
            base = i * sx + j * sy
            if rows:
                a = plate_of_row(fields[1], base, ka, kb, n_grains)
                if a > 0:
                    if plate_row_step(fields, base, ka, kb, nbr, model, a, plate_row(Q, a), phn, idn, dff):
                        ch = True
                    continue
            for k in range(ka, kb):
                r = martensite_cell(fields, base + k, nbr, plates, Q, model, phn, idn, dff)
                if r == JOINED:
                    nclaim += 1
                if r != KEPT:
                    ch = True
    return ch, nclaim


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
    ph = phi.reshape(-1)
    idf = ids.reshape(-1)
    phn = phi_new.reshape(-1)
    idn = ids_new.reshape(-1)
    dff = dforce.reshape(-1)
    offs, wts, ex, ey, ez, sx, sy = neighbour_table(w, sx, sy)
    grows = np.ones_like(parent)  # every plate grows: claimable = parent
    nty = (ny + tile - 1) // tile
    ntz = (nz + tile - 1) // tile
    i_end = nx + 1 if i_hi < 0 else i_hi
    nclaim = np.zeros(ntiles, dtype=np.int64)
    rows = tile >= ROW_MIN
    for tt in nb.prange(ntiles):
        t = tiles[tt]
        # the argument tuples are built inside the parallel body (see .plate_cell)
        fields = (ph, idf)
        nbr = (offs, wts, ex, ey, ez, sx, sy)
        plates = (parent, grows)
        model = (n_grains, stencil, claim, a_lap, a_well, scale, mobility, dt)
        box = tile_box(t, tile, nty, ntz, i_lo, i_end, ny, nz)
        # the row path compiled only into the first call: the cell loop of the second is
        # the loop of tiles below ROW_MIN without it (docs/performance.md)
        if rows:
            ch, nclaim[tt] = _tile_step(fields, box, nbr, plates, Q, model, phn, idn, dff, True)
        else:
            ch, nclaim[tt] = _tile_step(fields, box, nbr, plates, Q, model, phn, idn, dff, False)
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
