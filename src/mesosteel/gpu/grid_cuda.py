"""Ghost fill on the device: :func:`mesosteel.pf.grid.fill_ghosts` as three CUDA kernels.

The CPU routine fills the z faces over the interior (i, j), then the y faces over the
interior i and every k, then the x faces over whole planes, so that edges and corners are
consistent for 27-point stencils; the three launches here keep that order (each launch
completes before the next starts on the same stream). The CUDA backend runs on one
rank, so both x faces are filled from the boundary condition (``do_xlo = do_xhi``). Codes: 0 periodic, 1 noflux,
2 fixed (ghost = 2 v − adjacent interior cell).
"""
from __future__ import annotations

from numba import cuda

#: threads per block of the 1D launches used throughout this package
THREADS = 128


def blocks(n: int) -> int:
    """Blocks of :data:`THREADS` covering ``n`` work items (at least one)."""
    return max(1, (n + THREADS - 1) // THREADS)


@cuda.jit(device=True, inline=True)
def _ghost(code, lo_v, hi_v, first, last):
    """(low ghost, high ghost) from the first and last interior values."""
    if code == 0:
        return last, first
    if code == 1:
        return first, last
    return 2.0 * lo_v - first, 2.0 * hi_v - last


@cuda.jit
def _fill_z(a, code, lo_v, hi_v):
    """z faces over the interior (i, j)."""
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    t = cuda.grid(1)
    if t >= nx * ny:
        return
    i = t // ny + 1
    j = t % ny + 1
    g0, g1 = _ghost(code, lo_v, hi_v, a[i, j, 1], a[i, j, nz])
    a[i, j, 0] = g0
    a[i, j, nz + 1] = g1


@cuda.jit
def _fill_y(a, code, lo_v, hi_v):
    """y faces over interior i and every k (z ghosts included)."""
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    t = cuda.grid(1)
    if t >= nx * (nz + 2):
        return
    i = t // (nz + 2) + 1
    k = t % (nz + 2)
    g0, g1 = _ghost(code, lo_v, hi_v, a[i, 1, k], a[i, ny, k])
    a[i, 0, k] = g0
    a[i, ny + 1, k] = g1


@cuda.jit
def _fill_x(a, code, lo_v, hi_v):
    """x faces over whole (j, k) planes."""
    nx = a.shape[0] - 2
    ny = a.shape[1] - 2
    nz = a.shape[2] - 2
    t = cuda.grid(1)
    if t >= (ny + 2) * (nz + 2):
        return
    j = t // (nz + 2)
    k = t % (nz + 2)
    g0, g1 = _ghost(code, lo_v, hi_v, a[1, j, k], a[nx, j, k])
    a[0, j, k] = g0
    a[nx + 1, j, k] = g1


def fill_ghosts_device(a, codes, lo, hi) -> None:
    """Fill the ghosts of the padded device array ``a`` in place (see module docstring).

    ``codes``, ``lo``, ``hi``: host sequences of 3 (as :class:`mesosteel.pf.grid.Grid`
    holds them). One rank: both x faces are filled here.
    """
    nx, ny, nz = (n - 2 for n in a.shape)
    _fill_z[blocks(nx * ny), THREADS](a, int(codes[2]), float(lo[2]), float(hi[2]))
    _fill_y[blocks(nx * (nz + 2)), THREADS](a, int(codes[1]), float(lo[1]), float(hi[1]))
    _fill_x[blocks((ny + 2) * (nz + 2)), THREADS](a, int(codes[0]), float(lo[0]), float(hi[0]))
