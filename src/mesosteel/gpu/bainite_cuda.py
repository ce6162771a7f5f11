"""CUDA kernels of the bainite model, one thread per interior cell.

Device twins of :mod:`mesosteel.pf.bainite_kernel`, with the same floating-point
operations in the same order (see :mod:`.pf_cuda` for why):

- :func:`bainite_phi_step_device` ↔ :func:`~mesosteel.pf.bainite_kernel.phi_step`: the
  martensite φ update (Eq. 3.19 with the sign of docs/thesis-notes.md §2.2) with the local driving force
  K(c, T) in Q_p(K) = Q0_p + K·P_p (Eq. 3.31), growth only for active sub-units, the T0′
  rule (ΔG(γ→α) < −E) for cells joining a sub-unit, and the boundary-contact flags;
- :func:`carbon_potential_device` ↔ :func:`~mesosteel.pf.bainite_kernel.carbon_potential`:
  μ = h(φ)μ_C^α + (1 − h(φ))μ_C^γ [J/mol] and the mobility M_c per cell;
- :func:`carbon_update_device` ↔ :func:`~mesosteel.pf.bainite_kernel.carbon_update`:
  the flux-form step of ∂c/∂t = ∇·(M_c∇μ) with harmonic-mean face mobilities (ghosts of
  μ and M filled by :func:`mesosteel.gpu.grid_cuda.fill_ghosts_device` first);
- :func:`plate_volumes_device` and :func:`release_device`: the two field operations of the
  sub-unit life cycle (cells with φ > 0.5 per sub-unit; stopped sub-units give their
  untransformed cells back to austenite), so that the life cycle needs no field copy.

The thermodynamics (CALPHAD Gibbs energies and carbon potentials at the fixed temperature
of the run) run on the device through :mod:`.thermo_cuda`: the CPU kernels' own source,
compiled for CUDA.
"""
from __future__ import annotations

import numpy as np
from numba import cuda

from . import thermo_cuda as TC
from .grid_cuda import THREADS, blocks
from .pf_cuda import interior_cell


def _n_interior(a) -> int:
    return (a.shape[0] - 2) * (a.shape[1] - 2) * (a.shape[2] - 2)


@cuda.jit
def _phi_step(phi, ids, c, phi_new, ids_new, dforce, parent, Q0, P, active, hit, centre, hit_r2,
              n_grains, w, a_lap, a_well, scale, mobility, dt, claim, Qa, Pa, Qg, Pg, vm, e_stored,
              xlo, xhi, nclaim):
    i, j, k, inside = interior_cell(phi)
    if not inside:
        return
    a = ids[i, j, k]
    p0 = phi[i, j, k]
    if a >= 1 and a <= n_grains:
        # austenite: join the active sub-unit of this grain with the largest neighbouring phi
        best = -1
        bphi = claim
        for di in range(-1, 2):
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    b = ids[i + di, j + dj, k + dk]
                    if b > n_grains:
                        if parent[b] == a and active[b] == 1:
                            pb = phi[i + di, j + dj, k + dk]
                            if pb > bphi:
                                bphi = pb
                                best = b
        if best >= 0:
            # growth rule: ΔG(γ→α) at this cell's carbon below −E (T0′)
            x = TC.clip(c[i, j, k], xlo, xhi)
            if TC.delta_g_atoms(Qa, Pa, Qg, Pg, x) + e_stored >= 0.0:
                best = -1
        if best < 0:
            phi_new[i, j, k] = p0
            ids_new[i, j, k] = a
            dforce[i, j, k] = 0.0
            return
        a = best
        cuda.atomic.add(nclaim, 0, 1)
    ids_new[i, j, k] = a
    if a <= n_grains or active[a] == 0:
        # grain boundary / face, or a sub-unit that stopped growing
        phi_new[i, j, k] = p0
        dforce[i, j, k] = 0.0
        return
    pc = p0 if ids[i, j, k] == a else 0.0
    gx = 0.0
    gy = 0.0
    gz = 0.0
    sw = 0.0
    for di in range(-1, 2):
        for dj in range(-1, 2):
            for dk in range(-1, 2):
                if ids[i + di, j + dj, k + dk] == a:
                    wv = w[di + 1, dj + 1, dk + 1] * phi[i + di, j + dj, k + dk]
                    sw += wv
                    gx += float(di) * wv
                    gy += float(dj) * wv
                    gz += float(dk) * wv
    gx *= 3.0
    gy *= 3.0
    gz *= 3.0
    lap = 6.0 * (sw - pc)
    x = TC.clip(c[i, j, k], xlo, xhi)
    K = TC.driving_force_density(Qa, Pa, Qg, Pg, x, vm)
    q00 = Q0[a, 0] + K * P[a, 0]
    q11 = Q0[a, 1] + K * P[a, 1]
    q22 = Q0[a, 2] + K * P[a, 2]
    q01 = Q0[a, 3] + K * P[a, 3]
    q02 = Q0[a, 4] + K * P[a, 4]
    q12 = Q0[a, 5] + K * P[a, 5]
    g = scale * (q00 * gx * gx + q11 * gy * gy + q22 * gz * gz
                 + 2.0 * (q01 * gx * gy + q02 * gx * gz + q12 * gy * gz))
    hp = 30.0 * pc * pc * (1.0 - pc) * (1.0 - pc)
    rate = mobility * (a_lap * lap - a_well * pc * (1.0 - pc) * (1.0 - 2.0 * pc) - hp * g)
    pn = pc + dt * rate
    phi_new[i, j, k] = pn
    dforce[i, j, k] = g
    if pn > 0.5:
        # the six face neighbours, in the CPU kernel's order (+x, −x, +y, −y, +z, −z)
        touch = (ids[i + 1, j, k] == 0 or ids[i - 1, j, k] == 0 or ids[i, j + 1, k] == 0
                 or ids[i, j - 1, k] == 0 or ids[i, j, k + 1] == 0 or ids[i, j, k - 1] == 0)
        if touch:
            d0 = i - 1 - centre[a, 0]
            d1 = j - 1 - centre[a, 1]
            d2 = k - 1 - centre[a, 2]
            if d0 * d0 + d1 * d1 + d2 * d2 > hit_r2:
                hit[a] = 1


def bainite_phi_step_device(phi, ids, c, phi_new, ids_new, dforce, parent, Q0, P, active, hit, centre,
                            hit_r2, n_grains, w, a_lap, a_well, scale, mobility, dt, claim, Qa, Pa, Qg, Pg,
                            vm, e_stored, xlo, xhi, nclaim) -> None:
    """One φ step on device arrays (arguments as :func:`mesosteel.pf.bainite_kernel.phi_step`);
    the number of cells that joined a sub-unit is added to ``nclaim`` (device int64 (1,))."""
    _phi_step[blocks(_n_interior(phi)), THREADS](
        phi, ids, c, phi_new, ids_new, dforce, parent, Q0, P, active, hit, centre, float(hit_r2), int(n_grains),
        w, float(a_lap), float(a_well), float(scale), float(mobility), float(dt), float(claim), Qa, Pa, Qg, Pg,
        float(vm), float(e_stored), float(xlo), float(xhi), nclaim)


@cuda.jit
def _carbon_potential(phi, c, mu, mob, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi, fast):
    i, j, k, inside = interior_cell(c)
    if not inside:
        return
    x = TC.clip(c[i, j, k], xlo, xhi)
    h = TC.interp_h(phi[i, j, k])
    # a phase of weight 0 is not evaluated (most cells are one phase); one call site per
    # phase keeps the inlined thermodynamics small
    ua = 0.0
    ug = 0.0
    if h != 0.0:
        ua = TC.mu_c(Qa, Pa, x, fast)
    if h != 1.0:
        ug = TC.mu_c(Qg, Pg, x, fast)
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


def carbon_potential_device(phi, c, mu, mob, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi, fast) -> None:
    """μ [J/mol] and M [mol m²/(J s)] of every interior cell (arguments as
    :func:`mesosteel.pf.bainite_kernel.carbon_potential`); ghosts untouched."""
    _carbon_potential[blocks(_n_interior(c)), THREADS](
        phi, c, mu, mob, Qa, Pa, Qg, Pg, int(constant), float(Mc), float(D_a), float(D_g), float(RT),
        float(xlo), float(xhi), bool(fast))


@cuda.jit
def _carbon_update(c, mu, mob, c_new, coef):
    i, j, k, inside = interior_cell(c)
    if not inside:
        return
    m0 = mob[i, j, k]
    u0 = mu[i, j, k]
    s = (TC.harmonic_mean(m0, mob[i + 1, j, k]) * (mu[i + 1, j, k] - u0)
         + TC.harmonic_mean(m0, mob[i - 1, j, k]) * (mu[i - 1, j, k] - u0)
         + TC.harmonic_mean(m0, mob[i, j + 1, k]) * (mu[i, j + 1, k] - u0)
         + TC.harmonic_mean(m0, mob[i, j - 1, k]) * (mu[i, j - 1, k] - u0)
         + TC.harmonic_mean(m0, mob[i, j, k + 1]) * (mu[i, j, k + 1] - u0)
         + TC.harmonic_mean(m0, mob[i, j, k - 1]) * (mu[i, j, k - 1] - u0))
    c_new[i, j, k] = c[i, j, k] + coef * s


def carbon_update_device(c, mu, mob, c_new, coef) -> None:
    """c_new = c + coef Σ_faces M_face(μ_nb − μ), coef = Δt/Δx² (as
    :func:`mesosteel.pf.bainite_kernel.carbon_update`; ghosts of ``mu``, ``mob`` filled)."""
    _carbon_update[blocks(_n_interior(c)), THREADS](c, mu, mob, c_new, float(coef))


@cuda.jit
def _plate_volumes(phi, ids, first, out):
    """out[p] += cells of sub-unit first + p with φ > 0.5 (one thread per (i, j) row)."""
    nx = phi.shape[0] - 2
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    t = cuda.grid(1)
    if t >= nx * ny:
        return
    i = t // ny + 1
    j = t % ny + 1
    n = out.shape[0]
    for k in range(1, nz + 1):
        p = ids[i, j, k] - first
        if p >= 0 and p < n and phi[i, j, k] > 0.5:
            cuda.atomic.add(out, p, 1)


def plate_volumes_device(phi, ids, first: int, n: int) -> np.ndarray:
    """Cells with φ > 0.5 of sub-units ``first .. first + n − 1`` (host int64 (n,); exact:
    integer atomics)."""
    out = cuda.to_device(np.zeros(max(n, 1), dtype=np.int64))
    nx, ny = phi.shape[0] - 2, phi.shape[1] - 2
    _plate_volumes[blocks(nx * ny), THREADS](phi, ids, int(first), out)
    return out.copy_to_host()[:n]


@cuda.jit
def _release(phi, ids, base_ids, stopped):
    i, j, k, inside = interior_cell(phi)
    if not inside:
        return
    a = ids[i, j, k]
    if a >= 0 and a < stopped.shape[0]:
        if stopped[a] == 1 and phi[i, j, k] <= 0.5:
            ids[i, j, k] = base_ids[i - 1, j - 1, k - 1]
            phi[i, j, k] = 0.0


def release_device(phi, ids, base_ids, stopped) -> None:
    """Cells of the sub-units flagged in ``stopped`` (device int64 (n_ids,), 1 = stopped
    now) with φ ≤ 0.5 return to their austenite id ``base_ids`` (device, interior shape)
    with φ = 0 — :meth:`mesosteel.pf.bainite.Bainite._release` on the device."""
    _release[blocks(_n_interior(phi)), THREADS](phi, ids, base_ids, stopped)


def bytes_per_cell_bainite() -> int:
    """DRAM bytes one bainite step moves per cell at best: φ step reads φ, ids, c and writes
    φ_new, ids_new, dforce; the potential reads φ, c and writes μ, M; the ghost fill is
    faces only; the carbon update reads c, μ, M and writes c_new (float64/int64)."""
    return 8 * (6 + 4 + 4)


__all__ = ["bainite_phi_step_device", "carbon_potential_device", "carbon_update_device",
           "plate_volumes_device", "release_device", "bytes_per_cell_bainite"]
