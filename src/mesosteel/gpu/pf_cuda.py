"""CUDA kernels of the phase-field updates, one thread per interior cell.

Each kernel is the device twin of a CPU kernel and performs the same floating-point
operations in the same order (so that the simulator reproduces the CPU result to
rounding, and a GPU to the few ulps that fused multiply-adds change):

- :func:`allen_cahn_step_device` ↔ :func:`mesosteel.pf.kernels.allen_cahn_step`
  (∂φ/∂t = −L [f'(φ) − κ∇²φ] + S, 7-point Laplacian, explicit Euler);
- :func:`cahn_hilliard_mu_device` and :func:`cahn_hilliard_update_device` ↔
  :func:`mesosteel.pf.kernels.cahn_hilliard_mu` and ``cahn_hilliard_update``
  (μ = f'(c) − κ∇²c, then c ← c + Δt M ∇²μ in place: flux form, Σc conserved);
- :func:`martensite_step_device` ↔ :func:`mesosteel.pf.martensite_kernel.step_kernel`
  (thesis Eq. 3.19 with the sign of docs/thesis-notes.md §2.2, driving force Eq. 3.31 per cell, plate ids,
  27-point isotropic or 2/7-point central stencils; grid units for the gradients as
  documented there).

Threads run over the interior cells flattened with k fastest (coalesced loads along the
contiguous axis); work item t ↦ (i, j, k) = (t // (ny nz), (t // nz) % ny, t % nz) + 1.
"""
from __future__ import annotations

import math

import numpy as np
from numba import cuda

from .grid_cuda import THREADS, blocks


@cuda.jit(device=True, inline=True)
def _dwell_d(u, W, a, b):
    """f'(u) = 2W (u − a)(b − u)(a + b − 2u), as in :mod:`mesosteel.pf.kernels`."""
    return 2.0 * W * (u - a) * (b - u) * (a + b - 2.0 * u)


@cuda.jit(device=True, inline=True)
def _lap7(u, i, j, k, inv_dx2):
    """7-point Laplacian, the terms in the order of ``mesosteel.pf.kernels._lap_row``."""
    return (u[i - 1, j, k] + u[i + 1, j, k] + u[i, j - 1, k] + u[i, j + 1, k]
            + u[i, j, k - 1] + u[i, j, k + 1] - 6.0 * u[i, j, k]) * inv_dx2


@cuda.jit(device=True, inline=True)
def interior_cell(a):
    """(i, j, k, inside) of this thread's interior cell of the padded array ``a``."""
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    t = cuda.grid(1)
    return t // (nz * ny) + 1, (t // nz) % ny + 1, t % nz + 1, t < nx * ny * nz


@cuda.jit
def _allen_cahn(phi, out, L, kappa, W, a, b, inv_dx2, dt, src, has_src):
    i, j, k, inside = interior_cell(phi)
    if not inside:
        return
    p = phi[i, j, k]
    lap = _lap7(phi, i, j, k, inv_dx2)
    if has_src:
        out[i, j, k] = p + dt * (-L * (_dwell_d(p, W, a, b) - kappa * lap) + src[i - 1, j - 1, k - 1])
    else:
        out[i, j, k] = p + dt * (-L * (_dwell_d(p, W, a, b) - kappa * lap))


def allen_cahn_step_device(phi, out, L, kappa, W, a, b, inv_dx2, dt, src, has_src) -> None:
    """One explicit Euler step into ``out`` (device arrays, ghosts of ``phi`` filled).

    ``src`` (device, interior shape) is read when ``has_src``; pass a (1, 1, 1) array
    otherwise.
    """
    n = (phi.shape[0] - 2) * (phi.shape[1] - 2) * (phi.shape[2] - 2)
    _allen_cahn[blocks(n), THREADS](phi, out, float(L), float(kappa), float(W), float(a), float(b),
                                    float(inv_dx2), float(dt), src, bool(has_src))


@cuda.jit
def _cahn_hilliard_mu(c, mu, kappa, W, a, b, inv_dx2):
    i, j, k, inside = interior_cell(c)
    if inside:
        mu[i, j, k] = _dwell_d(c[i, j, k], W, a, b) - kappa * _lap7(c, i, j, k, inv_dx2)


@cuda.jit
def _cahn_hilliard_update(c, mu, f, inv_dx2):
    i, j, k, inside = interior_cell(c)
    if inside:
        c[i, j, k] += f * _lap7(mu, i, j, k, inv_dx2)


def cahn_hilliard_mu_device(c, mu, kappa, W, a, b, inv_dx2) -> None:
    """μ = f'(c) − κ∇²c on the interior (device arrays, ghosts of ``c`` filled)."""
    n = (c.shape[0] - 2) * (c.shape[1] - 2) * (c.shape[2] - 2)
    _cahn_hilliard_mu[blocks(n), THREADS](c, mu, float(kappa), float(W), float(a), float(b), float(inv_dx2))


def cahn_hilliard_update_device(c, mu, M, inv_dx2, dt) -> None:
    """c ← c + Δt M ∇²μ in place (ghosts of ``mu`` filled); Δt·M formed as on the CPU."""
    n = (c.shape[0] - 2) * (c.shape[1] - 2) * (c.shape[2] - 2)
    _cahn_hilliard_update[blocks(n), THREADS](c, mu, float(dt) * float(M), float(inv_dx2))


@cuda.jit(device=True, inline=True)
def _mdwell(p):
    return p * (1.0 - p) * (1.0 - 2.0 * p)


@cuda.jit(device=True, inline=True)
def _masked(phi, ids, i, j, k, a):
    return phi[i, j, k] if ids[i, j, k] == a else 0.0


@cuda.jit
def _martensite(phi, ids, phi_new, ids_new, dforce, parent, Q, n_grains, w,
                stencil, a_lap, a_well, scale, mobility, dt, claim, nclaim):
    i, j, k, inside = interior_cell(phi)
    if not inside:
        return
    a = ids[i, j, k]
    p0 = phi[i, j, k]
    if a >= 1 and a <= n_grains:
        # austenite: join the plate of this grain with the largest neighbouring phi
        best = -1
        bphi = claim
        for di in range(-1, 2):
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    b = ids[i + di, j + dj, k + dk]
                    if b > n_grains:
                        if parent[b] == a:
                            pb = phi[i + di, j + dj, k + dk]
                            if pb > bphi:
                                bphi = pb
                                best = b
        if best < 0:
            phi_new[i, j, k] = p0
            ids_new[i, j, k] = a
            dforce[i, j, k] = 0.0
            return
        a = best
        cuda.atomic.add(nclaim, 0, 1)
    ids_new[i, j, k] = a
    if a <= n_grains:
        # grain boundary / face (id 0): never transforms
        phi_new[i, j, k] = p0
        dforce[i, j, k] = 0.0
        return
    pc = p0 if ids[i, j, k] == a else 0.0  # 0 for a cell joining the plate now
    gx = 0.0
    gy = 0.0
    gz = 0.0
    lap = 0.0
    if stencil == 0:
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
    else:
        vxp = _masked(phi, ids, i + 1, j, k, a)
        vxm = _masked(phi, ids, i - 1, j, k, a)
        vyp = _masked(phi, ids, i, j + 1, k, a)
        vym = _masked(phi, ids, i, j - 1, k, a)
        vzp = _masked(phi, ids, i, j, k + 1, a)
        vzm = _masked(phi, ids, i, j, k - 1, a)
        lap = vxp + vxm + vyp + vym + vzp + vzm - 6.0 * pc
        gx = 0.5 * (vxp - vxm)
        gy = 0.5 * (vyp - vym)
        gz = 0.5 * (vzp - vzm)
    g = scale * (Q[a, 0] * gx * gx + Q[a, 1] * gy * gy + Q[a, 2] * gz * gz
                 + 2.0 * (Q[a, 3] * gx * gy + Q[a, 4] * gx * gz + Q[a, 5] * gy * gz))
    hp = 30.0 * pc * pc * (1.0 - pc) * (1.0 - pc)
    rate = mobility * (a_lap * lap - a_well * _mdwell(pc) - hp * g)
    phi_new[i, j, k] = pc + dt * rate
    dforce[i, j, k] = g


def martensite_step_device(phi, ids, phi_new, ids_new, dforce, parent, Q, n_grains, w,
                           stencil, a_lap, a_well, scale, mobility, dt, claim, nclaim) -> None:
    """One martensite step on device arrays (arguments as
    :func:`mesosteel.pf.martensite_kernel.step_kernel`); ``nclaim`` is a device int64
    array of length 1 to which the number of cells that joined a plate is added (the CPU
    kernel returns it). Ghosts: φ 0, ids −1, never written."""
    n = (phi.shape[0] - 2) * (phi.shape[1] - 2) * (phi.shape[2] - 2)
    _martensite[blocks(n), THREADS](phi, ids, phi_new, ids_new, dforce, parent, Q, int(n_grains), w,
                                    int(stencil), float(a_lap), float(a_well), float(scale), float(mobility),
                                    float(dt), float(claim), nclaim)


@cuda.jit
def _count_above(a, level, out):
    """out[0] += number of interior cells with a > level (one thread per (i, j) row)."""
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    t = cuda.grid(1)
    if t >= nx * ny:
        return
    i = t // ny + 1
    j = t % ny + 1
    m = 0
    for k in range(1, nz + 1):
        if a[i, j, k] > level:
            m += 1
    if m:
        cuda.atomic.add(out, 0, m)


def count_above(a, level: float) -> int:
    """Number of interior cells of the padded device array ``a`` above ``level`` (exact:
    integer atomics, so the order of the additions does not matter)."""
    out = cuda.to_device(np.zeros(1, dtype=np.int64))
    nx, ny = a.shape[0] - 2, a.shape[1] - 2
    _count_above[blocks(nx * ny), THREADS](a, float(level), out)
    return int(out.copy_to_host()[0])


@cuda.jit
def _count_bad(a, lo, hi, out):
    """out[0] += interior cells that are not finite or outside [lo, hi] (per (i, j) row)."""
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    t = cuda.grid(1)
    if t >= nx * ny:
        return
    i = t // ny + 1
    j = t % ny + 1
    m = 0
    for k in range(1, nz + 1):
        v = a[i, j, k]
        if not (math.isfinite(v) and v >= lo and v <= hi):
            m += 1
    if m:
        cuda.atomic.add(out, 0, m)


def count_bad(a, lo: float = -math.inf, hi: float = math.inf) -> int:
    """Interior cells of the padded device array ``a`` that are NaN/Inf or outside
    [lo, hi]: the driver's periodic check without copying the field back."""
    out = cuda.to_device(np.zeros(1, dtype=np.int64))
    nx, ny = a.shape[0] - 2, a.shape[1] - 2
    _count_bad[blocks(nx * ny), THREADS](a, float(lo), float(hi), out)
    return int(out.copy_to_host()[0])


def bytes_per_cell_martensite() -> int:
    """DRAM bytes a martensite step must move per cell at best (each array read or written
    once: φ, ids read; φ_new, ids_new, dforce written; float64/int64), for the bandwidth
    figure of the benchmark."""
    return 8 * 5


def bytes_per_cell_cahn_hilliard() -> int:
    """c read, μ written; μ read, c read and written (float64), ideal caching."""
    return 8 * 5


def bytes_per_cell_allen_cahn() -> int:
    """φ read once, φ_new written once (float64), ideal caching of the neighbours."""
    return 8 * 2


__all__ = ["allen_cahn_step_device", "cahn_hilliard_mu_device", "cahn_hilliard_update_device",
           "martensite_step_device", "count_above", "count_bad"]
