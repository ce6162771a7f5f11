"""Numba kernels of the bainite model (thesis §3.4, App. E, F): the martensite φ update with
a local, carbon-dependent driving force, and the carbon equation in flux form.

φ update (Eq. 3.19 with the sign of docs/thesis-notes.md §2.2, driving force Eq. 3.31)
-----------------------------------------------------------------
As :func:`mesosteel.pf.martensite_kernel.step_kernel` (isotropic 27-point stencils, ∇φ per
grid spacing, the same masking by ids), except that the chemical free-energy change K is
that of the cell's current carbon content, K(c, T) = ΔG_{α−γ}(c, T)/V_m [J/m³] from the
CALPHAD kernels of :mod:`mesosteel.thermo.kernels`. The driving-force matrix of sub-unit p
is linear in K (C = diag(f₁/d + K, f₂/d + K, 1/d + K), Eq. 3.29), so

    Q_p(K) = Q0_p + K · P_p,   Q0_p = Aᵀ diag(f₁/d, f₂/d, 1/d) A,   P_p = Aᵀ A,

with 1/d set by the sub-unit's aspect ratio (Eq. 3.33 with K at its nucleation site).
Two further rules (thesis §3.4, App. E):

* a sub-unit grows only while ``active[p]`` (it stops after a set number of steps or at a
  grain boundary); the φ of a stopped sub-unit is frozen;
* an austenite cell joins a growing sub-unit only if ΔG(γ→α) at its carbon content is
  below −E (E = 400 J/mol: T0′, the stored energy of bainitic ferrite).

Carbon (∂c/∂t = ∇·(M_c ∇μ), docs/thesis-notes.md §3.2)
-----------------------------------
μ = h(φ) μ_C^α(c, T) + (1 − h(φ)) μ_C^γ(c, T) [J/mol], the carbon potential of each phase
from the CALPHAD model; M_c either the atomic mobility D(φ)·c(1 − c)/(RT), D = h D_α +
(1 − h) D_γ [m²/s], or a constant [mol m²/(J s)]. Face fluxes F = M_face (μ_j − μ_i)/Δx,
M_face the harmonic mean of the two cells, are differenced, so the sum of c changes only by
round-off. Ghost values of μ and M come from the boundary condition (no-flux: the adjacent
cell, so the face flux is exactly zero; periodic: the opposite cell).
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..thermo import kernels as TK
from .martensite_kernel import JOINED, KEPT, STEPPED
from .plate_cell import claim_plate, growing_parents, neighbour_table, plate_phi
from .tiles import TILE, all_tiles, tile_box


@nb.njit(cache=True, inline="always")
def _h(p):
    if p <= 0.0:
        return 0.0
    if p >= 1.0:
        return 1.0
    return p * p * p * (6.0 * p * p - 15.0 * p + 10.0)


@nb.njit(cache=True, inline="always")
def _clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@nb.njit(cache=True, inline="always")
def mu_c_folded(Q, x):
    """μ_C [J/mol] of an interstitial phase Fe_a(C,Va)_b at x from fixed-T coefficients
    ``Q = fixed_T_coeffs(P, T)`` whose magnetic term is folded into the end members
    (``Q[9] == 1``): μ_C = G_f′(y)/b with one logarithm, ln(y/(1−y)), instead of the two
    of the general kernel (same formula as :func:`mesosteel.thermo.kernels._gf`; agrees
    with ``mu_c_fixed_T`` to ~1e-13 relative)."""
    a = Q[1]
    b = Q[2]
    y = a * x / (b * (1.0 - x))
    yv = 1.0 - y
    sg = y - yv
    S = Q[6] + sg * (Q[7] + sg * Q[8])
    dS = Q[7] + 2.0 * sg * Q[8]
    return (Q[5] - Q[4] + Q[3] * math.log(y / yv) - sg * S + 2.0 * y * yv * dS) / b


@nb.njit(cache=True, inline="always")
def _mu(Q, P, x, fast):
    if fast:
        return mu_c_folded(Q, x)
    return TK.g_mu_d2_fixed_T(Q, P, x)[2]


@nb.njit(cache=True)
def delta_g_atoms(Qa, Pa, Qg, Pg, x):
    """ΔG = G_α − G_γ [J per mole of atoms] at mole fraction x (temperature of Qa, Qg)."""
    return TK.g_mu_d2_fixed_T(Qa, Pa, x)[0] - TK.g_mu_d2_fixed_T(Qg, Pg, x)[0]


@nb.njit(cache=True, parallel=True)
def driving_force_field(c, out, Qa, Pa, Qg, Pg, vm, xlo, xhi):
    """K(c, T) = ΔG/((1 − x) V_m) [J/m³] of every cell of padded ``c`` into ``out``."""
    nx, ny, nz = c.shape[0] - 2, c.shape[1] - 2, c.shape[2] - 2
    for i in nb.prange(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                x = _clip(c[i, j, k], xlo, xhi)
                out[i, j, k] = TK.driving_force_density_fixed_T(Qa, Pa, Qg, Pg, x, vm)


@nb.njit(cache=True, inline="always")
def boundary_contact(idf, c, offs, a, hit, contact, pos):
    """Set ``hit[a] = 1`` if cell ``c`` (global interior coordinates ``pos``) of sub-unit
    ``a`` has a face neighbour of id 0 (grain boundary / face) and lies farther than
    sqrt(hit_r2) cells from the sub-unit's nucleation site; ``contact = (centre, hit_r2)``.
    (``hit`` is written, so it is an argument of its own: Numba's parallel loops drop
    writes to an array taken out of a tuple.)"""
    centre, hit_r2 = contact
    # the six faces +x, −x, +y, −y, +z, −z of the neighbour table
    if (idf[np.uint64(c + offs[22])] == 0 or idf[np.uint64(c + offs[4])] == 0
            or idf[np.uint64(c + offs[16])] == 0 or idf[np.uint64(c + offs[10])] == 0
            or idf[np.uint64(c + offs[14])] == 0 or idf[np.uint64(c + offs[12])] == 0):
        d0 = pos[0] - centre[a, 0]
        d1 = pos[1] - centre[a, 1]
        d2 = pos[2] - centre[a, 2]
        if d0 * d0 + d1 * d1 + d2 * d2 > hit_r2:
            hit[a] = 1


@nb.njit(cache=True, inline="always")
def subunit_row(Q0, P, a, K):
    """The driving-force matrix Q_a(K) = Q0_a + K P_a [J/m³] of sub-unit ``a`` at a cell
    whose chemical driving force is K [J/m³] (Eq. 3.31 with C linear in K)."""
    return (Q0[a, 0] + K * P[a, 0], Q0[a, 1] + K * P[a, 1], Q0[a, 2] + K * P[a, 2],
            Q0[a, 3] + K * P[a, 3], Q0[a, 4] + K * P[a, 4], Q0[a, 5] + K * P[a, 5])


@nb.njit(cache=True, inline="always")
def bainite_cell(fields, c, nbr, plates, Q0, P, thermo, model, hit, contact, pos, phi_new, ids_new, dforce):
    """One bainite φ step of cell ``c`` into ``phi_new``, ``ids_new``, ``dforce`` (as
    :func:`~mesosteel.pf.martensite_kernel.martensite_cell`, same return codes; ``fields =
    (phi, ids, c)``, ``thermo = (Qa, Pa, Qg, Pg, vm, e_stored, xlo, xhi)``, ``hit``,
    ``contact`` and ``pos`` as :func:`boundary_contact`).

    As the martensite cell, with the sub-unit's matrix at the cell's own carbon
    (:func:`subunit_row`), the T0′ rule for a cell joining a sub-unit (ΔG(γ→α) at its
    carbon below −E), φ frozen in a stopped sub-unit, and the boundary-contact flag of a
    cell whose φ passes 0.5. The CPU loop below and the CUDA kernel
    (:mod:`mesosteel.gpu.bainite_cuda`) both call it."""
    ph = fields[0]
    idf = fields[1]
    n_grains = model[0]
    cu = np.uint64(c)
    a = idf[cu]
    p0 = ph[cu]
    joined = False
    if a >= 1 and a <= n_grains:
        best = claim_plate(fields, c, nbr, plates, a, n_grains, model[2])
        if best >= 0:
            # growth rule: ΔG(γ→α) at this cell's carbon below −E (T0′)
            Qa, Pa, Qg, Pg, vm, e_stored, xlo, xhi = thermo
            if delta_g_atoms(Qa, Pa, Qg, Pg, _clip(fields[2][cu], xlo, xhi)) + e_stored >= 0.0:
                best = -1
        if best < 0:
            phi_new[cu] = p0
            ids_new[cu] = a
            dforce[cu] = 0.0
            return KEPT
        a = best
        joined = True
    ids_new[cu] = a
    if a <= n_grains or plates[1][a] == 0:
        # grain boundary / face, or a sub-unit that stopped growing
        phi_new[cu] = p0
        dforce[cu] = 0.0
        return JOINED if joined else KEPT
    Qa, Pa, Qg, Pg, vm, e_stored, xlo, xhi = thermo
    K = TK.driving_force_density_fixed_T(Qa, Pa, Qg, Pg, _clip(fields[2][cu], xlo, xhi), vm)
    pn, g = plate_phi(fields, c, nbr, model, a, p0, subunit_row(Q0, P, a, K))
    phi_new[cu] = pn
    dforce[cu] = g
    if pn > 0.5:
        boundary_contact(idf, c, nbr[0], a, hit, contact, pos)
    if joined:
        return JOINED
    return STEPPED if pn != p0 else KEPT


@nb.njit(cache=True, parallel=True)
def phi_tiles(tiles, ntiles, tile, changed, grow, phi, ids, c, phi_new, ids_new, dforce, parent, Q0, P, active,
              hit, centre, hit_r2, n_grains, w, a_lap, a_well, scale, mobility, dt, claim, Qa, Pa, Qg, Pg, vm,
              e_stored, xlo, xhi, i0=0, i_lo=1, i_hi=-1):
    """One explicit Euler step of φ on padded arrays (see the module docstring).

    Parameters
    ----------
    phi, phi_new : float64 (nx+2, ny+2, nz+2), ghosts 0
    ids, ids_new : int64, same shape, ghosts −1
    c : float64, same shape: carbon mole fraction (read only)
    dforce : float64, same shape; receives S·g [J/m³] on sub-unit cells, 0 elsewhere
    parent : int64 (n_ids,); Q0, P : float64 (n_ids, 6) [J/m³] and [-] (xx yy zz xy xz yz)
    active : int64 (n_ids,), 1 for growing sub-units
    hit : int64 (n_ids,), set to 1 when a cell of sub-unit p with φ > 0.5 touches a grain
        boundary / face cell (id 0) farther than sqrt(hit_r2) cells from ``centre[p]``
    centre : float64 (n_ids, 3), nucleation site in interior cell coordinates
    w : (3, 3, 3) isotropic weights; a_lap = ε²/Δx², a_well = 1/(2ω) [J/m³]; scale = S;
    mobility M_φ [m³/(J s)]; dt [s]; claim: φ threshold for joining a sub-unit
    Qa, Pa, Qg, Pg : fixed-T coefficients and packed vectors of ferrite and austenite
    vm : molar volume [m³ per mole of Fe]; e_stored : E [J/mol atoms] of the growth rule
    xlo, xhi : carbon range passed to the thermodynamic kernels
    i0 : global x index of the first interior plane (a distributed slab; ``centre`` is global)
    i_lo, i_hi : padded x-planes ``i_lo .. i_hi − 1`` to update (default all, 1 .. nx)

    tiles, ntiles, tile, changed : the tile list (first ``ntiles`` entries, ``tile``³ blocks)
        and the changed flags (φ or id changed), as :func:`mesosteel.pf.martensite_kernel.step_tiles`
    grow : uint8 per tile; set to 1 on a listed tile that holds a cell of a growing
        sub-unit after the step, to 0 on a listed tile that holds none and whose planes were
        all updated (:attr:`mesosteel.pf.tiles.ActiveTiles.growing`)

    Returns
    -------
    number of cells that joined a sub-unit in this step
    """
    nx = phi.shape[0] - 2
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    sy = nz + 2
    sx = (ny + 2) * (nz + 2)
    ph = phi.reshape(-1)
    idf = ids.reshape(-1)
    cf = c.reshape(-1)
    phn = phi_new.reshape(-1)
    idn = ids_new.reshape(-1)
    dff = dforce.reshape(-1)
    offs, wts, ex, ey, ez, sx, sy = neighbour_table(w, sx, sy)
    claimable = growing_parents(parent, active)
    nty = (ny + tile - 1) // tile
    ntz = (nz + tile - 1) // tile
    i_end = nx + 1 if i_hi < 0 else i_hi
    nclaim = np.zeros(ntiles, dtype=np.int64)
    for tt in nb.prange(ntiles):
        t = tiles[tt]
        # the argument tuples are built inside the parallel body (see .plate_cell)
        fields = (ph, idf, cf)
        nbr = (offs, wts, ex, ey, ez, sx, sy)
        plates = (claimable, active)
        model = (n_grains, 0, claim, a_lap, a_well, scale, mobility, dt)  # the isotropic stencil
        thermo = (Qa, Pa, Qg, Pg, vm, e_stored, xlo, xhi)
        contact = (centre, hit_r2)
        ia, ib, ja, jb, ka, kb = tile_box(t, tile, nty, ntz, i_lo, i_end, ny, nz)
        fa, fb, _, _, _, _ = tile_box(t, tile, nty, ntz, 1, nx + 1, ny, nz)
        ch = False
        gr = False
        for i in range(ia, ib):
            for j in range(ja, jb):
                base = i * sx + j * sy
                for k in range(ka, kb):
                    r = bainite_cell(fields, base + k, nbr, plates, Q0, P, thermo, model, hit, contact,
                                     (i - 1 + i0, j - 1, k - 1), phn, idn, dff)
                    if r == JOINED:
                        nclaim[tt] += 1
                    if r != KEPT:
                        ch = True
                    b = idn[np.uint64(base + k)]
                    if b > n_grains and claimable[b] >= 0:
                        gr = True
        if ch:
            changed[t] = 1
        if gr:
            grow[t] = 1
        elif ia == fa and ib == fb:
            grow[t] = 0
    return nclaim.sum()


def phi_step(phi, ids, c, phi_new, ids_new, dforce, parent, Q0, P, active, hit, centre, hit_r2,
             n_grains, w, a_lap, a_well, scale, mobility, dt, claim, Qa, Pa, Qg, Pg, vm, e_stored,
             xlo, xhi, i0=0, i_lo=1, i_hi=-1):
    """The dense φ step: :func:`phi_tiles` on every tile (the same arguments after the
    tile list); returns the number of cells that joined a sub-unit."""
    tiles, changed = all_tiles(phi.shape)
    return phi_tiles(tiles, tiles.size, TILE, changed, changed.copy(), phi, ids, c, phi_new, ids_new, dforce,
                     parent, Q0, P, active, hit, centre, hit_r2, n_grains, w, a_lap, a_well, scale, mobility, dt,
                     claim, Qa, Pa, Qg, Pg, vm, e_stored, xlo, xhi, i0, i_lo, i_hi)


@nb.njit(cache=True, inline="always")
def _potential_cell(phi, c, mu, mob, i, j, k, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi, fast):
    """μ and M of cell (i, j, k) (:func:`carbon_potential`; the CUDA kernel calls it too)."""
    x = _clip(c[i, j, k], xlo, xhi)
    h = _h(phi[i, j, k])
    # a phase of weight 0 is not evaluated (most cells are one phase); one call site per
    # phase keeps the inlined thermodynamics small
    ua = 0.0
    ug = 0.0
    if h != 0.0:
        ua = _mu(Qa, Pa, x, fast)
    if h != 1.0:
        ug = _mu(Qg, Pg, x, fast)
    if h == 0.0:
        mu[i, j, k] = ug
    elif h == 1.0:
        mu[i, j, k] = ua
    else:
        mu[i, j, k] = h * ua + (1.0 - h) * ug
    if constant == 1:
        mob[i, j, k] = Mc
    else:
        mob[i, j, k] = (h * D_a + (1.0 - h) * D_g) * x * (1.0 - x) / RT


@nb.njit(cache=True, parallel=True)
def carbon_potential(phi, c, mu, mob, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi, fast):
    """Carbon potential μ [J/mol] and mobility M [mol m²/(J s)] of every interior cell.

    ``constant`` = 1: M = Mc; 0: the atomic mobility M = (h D_a + (1 − h) D_g) x(1 − x)/(RT).
    ``fast``: use :func:`mu_c_folded` (both phases interstitial with a folded magnetic term,
    see :func:`fast_potential_ok`).
    """
    nx, ny, nz = c.shape[0] - 2, c.shape[1] - 2, c.shape[2] - 2
    for i in nb.prange(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                _potential_cell(phi, c, mu, mob, i, j, k, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi,
                                fast)


@nb.njit(cache=True, parallel=True)
def carbon_potential_tiles(tiles, ntiles, tile, phi, c, mu, mob, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT,
                           xlo, xhi, fast):
    """:func:`carbon_potential` on the cells of the listed tiles only (elsewhere μ and M
    keep the values of the unchanged φ and c they were computed from)."""
    nx, ny, nz = c.shape[0] - 2, c.shape[1] - 2, c.shape[2] - 2
    nty = (ny + tile - 1) // tile
    ntz = (nz + tile - 1) // tile
    for tt in nb.prange(ntiles):
        ia, ib, ja, jb, ka, kb = tile_box(tiles[tt], tile, nty, ntz, 1, nx + 1, ny, nz)
        for i in range(ia, ib):
            for j in range(ja, jb):
                for k in range(ka, kb):
                    _potential_cell(phi, c, mu, mob, i, j, k, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo,
                                    xhi, fast)


@nb.njit(cache=True, inline="always")
def _hm(a, b):
    """Harmonic mean of two mobilities (symmetric in a, b; 0 if either is 0)."""
    s = a + b
    return 2.0 * a * b / s if s > 0.0 else 0.0


@nb.njit(cache=True, inline="always")
def _carbon_cell(c, mu, mob, c_new, coef, i, j, k):
    """c_new of cell (i, j, k): the flux form of :func:`carbon_update` (the CUDA kernel
    calls it too)."""
    m0 = mob[i, j, k]
    u0 = mu[i, j, k]
    s = (_hm(m0, mob[i + 1, j, k]) * (mu[i + 1, j, k] - u0)
         + _hm(m0, mob[i - 1, j, k]) * (mu[i - 1, j, k] - u0)
         + _hm(m0, mob[i, j + 1, k]) * (mu[i, j + 1, k] - u0)
         + _hm(m0, mob[i, j - 1, k]) * (mu[i, j - 1, k] - u0)
         + _hm(m0, mob[i, j, k + 1]) * (mu[i, j, k + 1] - u0)
         + _hm(m0, mob[i, j, k - 1]) * (mu[i, j, k - 1] - u0))
    c_new[i, j, k] = c[i, j, k] + coef * s


@nb.njit(cache=True, parallel=True)
def carbon_update(c, mu, mob, c_new, coef, i_lo=1, i_hi=-1):
    """c_new = c + coef · Σ_faces M_face (μ_nb − μ) with coef = Δt/Δx² (flux form), M_face
    the harmonic mean of the two cells (a cell emptied of carbon, M → 0, cannot be drained
    below zero by a large potential step across the interface, as the arithmetic mean
    allows).

    ``mu`` and ``mob`` must have their ghosts filled by the boundary condition (and the
    halos of a distributed run). ``i_lo, i_hi``: padded x-planes to update (default all).
    """
    nx, ny, nz = c.shape[0] - 2, c.shape[1] - 2, c.shape[2] - 2
    i_end = nx + 1 if i_hi < 0 else i_hi
    for i in nb.prange(i_lo, i_end):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                _carbon_cell(c, mu, mob, c_new, coef, i, j, k)


@nb.njit(cache=True, parallel=True)
def carbon_update_tiles(tiles, ntiles, tile, changed, c, mu, mob, c_new, coef, i_lo=1, i_hi=-1):
    """:func:`carbon_update` on the cells of the listed tiles only; ``changed[t] = 1``
    where c changed."""
    nx, ny, nz = c.shape[0] - 2, c.shape[1] - 2, c.shape[2] - 2
    nty = (ny + tile - 1) // tile
    ntz = (nz + tile - 1) // tile
    i_end = nx + 1 if i_hi < 0 else i_hi
    for tt in nb.prange(ntiles):
        t = tiles[tt]
        ia, ib, ja, jb, ka, kb = tile_box(t, tile, nty, ntz, i_lo, i_end, ny, nz)
        ch = False
        for i in range(ia, ib):
            for j in range(ja, jb):
                for k in range(ka, kb):
                    _carbon_cell(c, mu, mob, c_new, coef, i, j, k)
                    if c_new[i, j, k] != c[i, j, k]:
                        ch = True
        if ch:
            changed[t] = 1


def fast_potential_ok(Qa, Qg) -> bool:
    """True if both fixed-T vectors describe interstitial phases (model 0) with the magnetic
    term folded into the end members, so that :func:`mu_c_folded` is exact."""
    return all(int(Q[0]) == 0 and Q[9] == 1.0 for Q in (Qa, Qg))


@nb.njit(cache=True, parallel=True)
def phase_planes(phi, c):
    """Per-x-plane partial sums of padded ``phi``, ``c`` (interior cells): columns
    [ferrite cells (φ > 0.5), Σc over ferrite, Σc over austenite, Σc]. Each plane is summed
    in a fixed order, so that the planes of any slab decomposition, added in global plane
    order (:func:`mesosteel.parallel.comm.ordered_sum`), give the same bits."""
    nx, ny, nz = c.shape[0] - 2, c.shape[1] - 2, c.shape[2] - 2
    out = np.zeros((nx, 4))
    for i in nb.prange(1, nx + 1):
        nf = 0.0
        sf = 0.0
        sa = 0.0
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                x = c[i, j, k]
                if phi[i, j, k] > 0.5:
                    nf += 1.0
                    sf += x
                else:
                    sa += x
        out[i - 1, 0] = nf
        out[i - 1, 1] = sf
        out[i - 1, 2] = sa
        out[i - 1, 3] = sf + sa
    return out


@nb.njit(cache=True)
def ferrite_cells(phi, ids, first):
    """(flat interior indices in C order, ids) of the interior cells of padded ``phi``,
    ``ids`` with φ > 0.5 and id >= ``first`` (the ferrite of the sub-units)."""
    nx, ny, nz = phi.shape[0] - 2, phi.shape[1] - 2, phi.shape[2] - 2
    n = 0
    for i in range(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                if phi[i, j, k] > 0.5 and ids[i, j, k] >= first:
                    n += 1
    flat = np.empty(n, dtype=np.int64)
    who = np.empty(n, dtype=np.int64)
    n = 0
    for i in range(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                if phi[i, j, k] > 0.5 and ids[i, j, k] >= first:
                    flat[n] = ((i - 1) * ny + (j - 1)) * nz + (k - 1)
                    who[n] = ids[i, j, k]
                    n += 1
    return flat, who


@nb.njit(cache=True, parallel=True)
def plate_volumes(phi, ids, first, n):
    """Cells with φ > 0.5 of each of the ids ``first .. first + n − 1`` (interior of padded
    arrays); integer counts, exact in any order."""
    nx, ny, nz = phi.shape[0] - 2, phi.shape[1] - 2, phi.shape[2] - 2
    per = np.zeros((nx, n), dtype=np.int64)
    for i in nb.prange(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                p = ids[i, j, k] - first
                if p >= 0 and p < n and phi[i, j, k] > 0.5:
                    per[i - 1, p] += 1
    return per.sum(axis=0)
