"""CUDA kernels of the bainite model, one thread per interior cell.

Loop shapes around the per-cell functions of :mod:`mesosteel.pf.bainite_kernel` (and
through them :mod:`mesosteel.pf.plate_cell` and the CALPHAD kernels of
:mod:`mesosteel.thermo.kernels`), compiled for the device by
:func:`mesosteel.gpu.twin.device_twin`: the same floating-point operations in the same
order as the CPU (see :mod:`.pf_cuda`).

- :func:`bainite_phi_step_device` ↔ :func:`~mesosteel.pf.bainite_kernel.phi_step`
  (:func:`~mesosteel.pf.bainite_kernel.bainite_cell`): the plate φ update (Eq. 3.19) with
  the local driving force K(c, T) in Q_p(K) = Q0_p + K·P_p (Eq. 3.31), growth only for
  active sub-units, the T0′ rule (ΔG(γ→α) < −E) for cells joining a sub-unit, and the
  boundary-contact flags;
- :func:`carbon_potential_device` ↔ :func:`~mesosteel.pf.bainite_kernel.carbon_potential`:
  μ = h(φ)μ_C^α + (1 − h(φ))μ_C^γ [J/mol] and the mobility M_c per cell;
- :func:`carbon_update_device` ↔ :func:`~mesosteel.pf.bainite_kernel.carbon_update`:
  the flux-form step of ∂c/∂t = ∇·(M_c∇μ) with harmonic-mean face mobilities (ghosts of
  μ and M filled by :func:`mesosteel.gpu.grid_cuda.fill_ghosts_device` first);
- :func:`plate_volumes_device` and :func:`release_device`: the two field operations of the
  sub-unit life cycle (cells with φ > 0.5 per sub-unit; stopped sub-units give their
  untransformed cells back to austenite), so that the life cycle needs no field copy.
"""
from __future__ import annotations

import numpy as np
from numba import cuda

from ..pf import bainite_kernel as BK
from ..pf import plate_cell as PC
from .grid_cuda import THREADS, blocks
from .pf_cuda import interior_cell, neighbour_table_device
from .twin import device_twin


def _n_interior(a) -> int:
    return (a.shape[0] - 2) * (a.shape[1] - 2) * (a.shape[2] - 2)


_bainite_cell = device_twin(BK.bainite_cell)
_growing_parent = device_twin(PC.growing_parent)
_potential_cell = device_twin(BK._potential_cell)
_carbon_cell = device_twin(BK._carbon_cell)


@cuda.jit
def _phi_step(phi, ids, c, phi_new, ids_new, dforce, plates, Q0, P, thermo, model, hit, contact, nbr, nclaim):
    i, j, k, inside = interior_cell(phi)
    if not inside:
        return
    cc = (i * phi.shape[1] + j) * phi.shape[2] + k
    r = _bainite_cell((phi.reshape(-1), ids.reshape(-1), c.reshape(-1)), cc, nbr, plates, Q0, P, thermo, model, hit,
                      contact, (i - 1, j - 1, k - 1), phi_new.reshape(-1), ids_new.reshape(-1), dforce.reshape(-1))
    if r == BK.JOINED:
        cuda.atomic.add(nclaim, 0, 1)


@cuda.jit
def _claimable(parent, active, out):
    b = cuda.grid(1)
    if b < out.shape[0]:
        out[b] = _growing_parent(parent, active, b)


def bainite_phi_step_device(phi, ids, c, phi_new, ids_new, dforce, parent, Q0, P, active, hit, centre,
                            hit_r2, n_grains, w, a_lap, a_well, scale, mobility, dt, claim, Qa, Pa, Qg, Pg,
                            vm, e_stored, xlo, xhi, nclaim) -> None:
    """One φ step on device arrays (arguments as :func:`mesosteel.pf.bainite_kernel.phi_step`);
    the number of cells that joined a sub-unit is added to ``nclaim`` (device int64 (1,))."""
    model = (int(n_grains), 0, float(claim), float(a_lap), float(a_well), float(scale), float(mobility), float(dt))
    thermo = (Qa, Pa, Qg, Pg, float(vm), float(e_stored), float(xlo), float(xhi))
    n = int(parent.shape[0])
    claimable = cuda.device_array(n, dtype=np.int64)
    _claimable[blocks(n), THREADS](parent, active, claimable)
    _phi_step[blocks(_n_interior(phi)), THREADS](
        phi, ids, c, phi_new, ids_new, dforce, (claimable, active), Q0, P, thermo, model, hit, (centre, float(hit_r2)),
        neighbour_table_device(w, phi.shape), nclaim)


@cuda.jit
def _carbon_potential(phi, c, mu, mob, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi, fast):
    i, j, k, inside = interior_cell(c)
    if inside:
        _potential_cell(phi, c, mu, mob, i, j, k, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi, fast)


def carbon_potential_device(phi, c, mu, mob, Qa, Pa, Qg, Pg, constant, Mc, D_a, D_g, RT, xlo, xhi, fast) -> None:
    """μ [J/mol] and M [mol m²/(J s)] of every interior cell (arguments as
    :func:`mesosteel.pf.bainite_kernel.carbon_potential`); ghosts untouched."""
    _carbon_potential[blocks(_n_interior(c)), THREADS](
        phi, c, mu, mob, Qa, Pa, Qg, Pg, int(constant), float(Mc), float(D_a), float(D_g), float(RT),
        float(xlo), float(xhi), bool(fast))


@cuda.jit
def _carbon_update(c, mu, mob, c_new, coef):
    i, j, k, inside = interior_cell(c)
    if inside:
        _carbon_cell(c, mu, mob, c_new, coef, i, j, k)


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
