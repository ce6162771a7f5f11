"""CUDA kernels of the phase-field updates, one thread per interior cell.

The per-cell physics is the CPU kernels' own: each kernel here is a loop shape (thread ↦
cell, writes, reductions) around the functions the CPU loops call, compiled for the
device by :func:`mesosteel.gpu.twin.device_twin`. The device therefore performs the CPU's
floating-point operations in the CPU's order (the simulator reproduces the CPU result to
rounding, a GPU to the few ulps that fused multiply-adds change):

- :func:`allen_cahn_step_device` ↔ :func:`mesosteel.pf.kernels.allen_cahn_step`
  (∂φ/∂t = −L [f'(φ) − κ∇²φ] + S, 7-point Laplacian, explicit Euler: ``_lap_row``,
  ``allen_cahn_rate``);
- :func:`cahn_hilliard_mu_device` and :func:`cahn_hilliard_update_device` ↔
  :func:`mesosteel.pf.kernels.cahn_hilliard_mu` and ``cahn_hilliard_update``
  (μ = f'(c) − κ∇²c, then c ← c + Δt M ∇²μ in place: flux form, Σc conserved);
- :func:`martensite_step_device` ↔ :func:`mesosteel.pf.martensite_kernel.step_kernel`
  (:func:`~mesosteel.pf.martensite_kernel.martensite_cell` and the shared plate physics
  of :mod:`mesosteel.pf.plate_cell`: thesis Eq. 3.19, driving force Eq. 3.31 per cell,
  plate ids, 27-point isotropic or 2/7-point central stencils).

Threads run over the interior cells flattened with k fastest (coalesced loads along the
contiguous axis); work item t ↦ (i, j, k) = (t // (ny nz), (t // nz) % ny, t % nz) + 1.
"""
from __future__ import annotations

import math

import numpy as np
from numba import cuda

from ..pf import kernels as PK
from ..pf import martensite_kernel as MK
from ..pf.plate_cell import neighbour_table
from .grid_cuda import THREADS, blocks
from .twin import device_twin


@cuda.jit(device=True, inline=True)
def interior_cell(a):
    """(i, j, k, inside) of this thread's interior cell of the padded array ``a``."""
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    t = cuda.grid(1)
    return t // (nz * ny) + 1, (t // nz) % ny + 1, t % nz + 1, t < nx * ny * nz


_lap_row = device_twin(PK._lap_row)
_allen_cahn_rate = device_twin(PK.allen_cahn_rate)
_cahn_hilliard_potential = device_twin(PK.cahn_hilliard_potential)


@cuda.jit(device=True, inline=True)
def _lap7(u, i, j, k, inv_dx2):
    """The 7-point Laplacian of the CPU kernels at (i, j, k), from the rows through it."""
    return _lap_row(u[i - 1, j], u[i + 1, j], u[i, j - 1], u[i, j + 1], u[i, j], k, inv_dx2)


@cuda.jit
def _allen_cahn(phi, out, L, kappa, W, a, b, inv_dx2, dt, src, has_src):
    i, j, k, inside = interior_cell(phi)
    if not inside:
        return
    p = phi[i, j, k]
    rate = _allen_cahn_rate(p, _lap7(phi, i, j, k, inv_dx2), L, kappa, W, a, b)
    if has_src:
        out[i, j, k] = p + dt * (rate + src[i - 1, j - 1, k - 1])
    else:
        out[i, j, k] = p + dt * rate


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
        mu[i, j, k] = _cahn_hilliard_potential(c[i, j, k], _lap7(c, i, j, k, inv_dx2), kappa, W, a, b)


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


#: small constant tables kept on the device: key -> (the object they derive from, tables)
_CONSTANTS: dict = {}


def _constant(key, source, make):
    hit = _CONSTANTS.get(key)
    if hit is None or hit[0] is not source:
        if len(_CONSTANTS) > 64:
            _CONSTANTS.clear()
        hit = _CONSTANTS[key] = (source, make())
    return hit[1]


def neighbour_table_device(w, padded_shape):
    """The 27-neighbour table (:func:`mesosteel.pf.plate_cell.neighbour_table`) of the
    weights ``w`` (device or host (3, 3, 3), not changed afterwards) for padded arrays of
    ``padded_shape``, on the device; built once per (w, shape)."""
    sy = int(padded_shape[2])
    sx = int(padded_shape[1]) * sy

    def make():
        host = w.copy_to_host() if hasattr(w, "copy_to_host") else np.asarray(w, dtype=np.float64)
        # the Python source of the CPU function, run by NumPy on the host (27 entries and
        # the two strides)
        *tables, sx_, sy_ = neighbour_table.py_func(host, sx, sy)
        return tuple(cuda.to_device(t) for t in tables) + (sx_, sy_)

    return _constant(("nbr", id(w), sx, sy), w, make)


def ones_like_device(table):
    """A device int64 array of ones as long as ``table`` (the ``active`` flags of a model
    whose plates all grow)."""
    n = int(table.shape[0])
    return _constant(("ones", n), None, lambda: cuda.to_device(np.ones(n, dtype=np.int64)))


_martensite_cell = device_twin(MK.martensite_cell)


@cuda.jit
def _martensite(phi, ids, phi_new, ids_new, dforce, plates, Q, nbr, model, nclaim):
    i, j, k, inside = interior_cell(phi)
    if not inside:
        return
    c = (i * phi.shape[1] + j) * phi.shape[2] + k
    r = _martensite_cell((phi.reshape(-1), ids.reshape(-1)), c, nbr, plates, Q, model, phi_new.reshape(-1),
                         ids_new.reshape(-1), dforce.reshape(-1))
    if r == MK.JOINED:
        cuda.atomic.add(nclaim, 0, 1)


def martensite_step_device(phi, ids, phi_new, ids_new, dforce, parent, Q, n_grains, w,
                           stencil, a_lap, a_well, scale, mobility, dt, claim, nclaim) -> None:
    """One martensite step on device arrays (arguments as
    :func:`mesosteel.pf.martensite_kernel.step_kernel`); ``nclaim`` is a device int64
    array of length 1 to which the number of cells that joined a plate is added (the CPU
    kernel returns it). Ghosts: φ 0, ids −1, never written."""
    n = (phi.shape[0] - 2) * (phi.shape[1] - 2) * (phi.shape[2] - 2)
    model = (int(n_grains), int(stencil), float(claim), float(a_lap), float(a_well), float(scale),
             float(mobility), float(dt))
    plates = (parent, ones_like_device(parent))  # every plate grows
    _martensite[blocks(n), THREADS](phi, ids, phi_new, ids_new, dforce, plates, Q,
                                    neighbour_table_device(w, phi.shape), model, nclaim)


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
