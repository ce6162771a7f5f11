"""CUDA kernels of the SPH hot loops, with the particles resident on the device.

Device twins of the CPU code of :mod:`mesosteel.sph` (thesis ch. 4):

- cell-linked list: cell of every particle, counting sort by cell (counts by atomics,
  exclusive scan, scatter, then each cell's slice sorted by particle index so that the
  order is the CPU's stable counting sort of :mod:`mesosteel.sph.neighbours`); the cell
  geometry (origin, size, counts per axis, the shrinking of sparse tables) is computed
  as :func:`mesosteel.sph.neighbours.neighbour_list` computes it, from the particles'
  bounding box reduced on the device;
- summation density (Eq. 4.5) and the pair rates — momentum with Monaghan's viscosity
  (Eqs 4.11, 4.25, 4.51), internal energy (Eq. 4.13) with heat conduction (Eq. 4.76),
  continuity (Eq. 4.21), XSPH (Eq. 4.57), Lennard-Jones walls (Eq. 4.58), max |φ_ij| — as
  :func:`mesosteel.sph.equations.summation_density` and
  :func:`mesosteel.sph.equations.rates`; the equation of state
  (:func:`mesosteel.sph.eos.eos_kernel`), reflective walls and periodic wrap
  (:mod:`mesosteel.sph.boundaries`), the time-step limits (Eqs 4.55–4.56) and the two
  integrators of :class:`mesosteel.sph.model.SPH`.

No neighbour list is stored: each particle's thread scans the 3^d cells around its own,
in the order the CPU list is built (cells x-major, then particles by index), so that
every sum is accumulated in the CPU's order.

:class:`SPHDevice` holds a copy of an :class:`~mesosteel.sph.model.SPH` model's particles
on the device and steps them; only the time-step limits (three scalars per step, when
the step is adaptive) and the requested output come back to the host.
"""
from __future__ import annotations

import contextlib
import math
import warnings

import numpy as np
from numba import cuda

from ..clock import Clock
from ..sph import boundaries as _bd
from ..sph import equations as _eq
from ..sph import neighbours as _nb
from ..sph.eos import eos_values
from ..sph.equations import lennard_jones_over_r
from ..sph.kernels import kernel_w
from .device import check_device_memory, simulator_enabled
from .grid_cuda import THREADS, blocks
from .twin import device_twin

FLUID, FIXED, VIRTUAL = 0, 1, 2

# the CPU's cell scan, pair separation and wall reflection, compiled for the device (arrays
# among their arguments: device twins, which the simulator runs as Python)
cell_walk = device_twin(_nb.cell_walk)
walk_cell = device_twin(_nb.walk_cell)
separation2 = device_twin(_nb.separation2)
reflect_particle = device_twin(_bd.reflect_particle)
pair_terms = device_twin(_eq.pair_terms)
xsph_term = device_twin(_eq._xsph_term)

# --------------------------------------------------------------------------------------
# The per-pair physics is the CPU code's own: the smoothing kernels (mesosteel.sph.kernels),
# the equation of state (mesosteel.sph.eos.eos_values), Monaghan's viscosity and the
# Lennard-Jones wall force (mesosteel.sph.equations), the cell scan and pair separation
# (mesosteel.sph.neighbours) and the wall reflection (mesosteel.sph.boundaries) are plain
# Numba functions that the CUDA target compiles into these kernels. Only the loop shapes
# are written here.


# --------------------------------------------------------------------------------------
# cell-linked list


@cuda.jit
def _bounds(pos, n, bmin, bmax):
    """Per-block min/max of the positions, then one atomic per block and axis."""
    smin = cuda.shared.array((THREADS, 3), dtype=np.float64)
    smax = cuda.shared.array((THREADS, 3), dtype=np.float64)
    t = cuda.threadIdx.x
    i = cuda.grid(1)
    for a in range(3):
        if i < n:
            smin[t, a] = pos[i, a]
            smax[t, a] = pos[i, a]
        else:
            smin[t, a] = math.inf
            smax[t, a] = -math.inf
    cuda.syncthreads()
    s = THREADS // 2
    while s > 0:
        if t < s:
            for a in range(3):
                smin[t, a] = min(smin[t, a], smin[t + s, a])
                smax[t, a] = max(smax[t, a], smax[t + s, a])
        cuda.syncthreads()
        s //= 2
    if t == 0:
        for a in range(3):
            cuda.atomic.min(bmin, a, smin[0, a])
            cuda.atomic.max(bmax, a, smax[0, a])


@cuda.jit
def _cell_ids(pos, lo0, lo1, lo2, c0, c1, c2, n0, n1, n2, cid, start):
    i = cuda.grid(1)
    if i >= pos.shape[0]:
        return
    k0 = int(math.floor((pos[i, 0] - lo0) / c0))
    k1 = int(math.floor((pos[i, 1] - lo1) / c1))
    k2 = int(math.floor((pos[i, 2] - lo2) / c2))
    k0 = min(max(k0, 0), n0 - 1)
    k1 = min(max(k1, 0), n1 - 1)
    k2 = min(max(k2, 0), n2 - 1)
    lin = (k0 * n1 + k1) * n2 + k2
    cid[i] = lin
    cuda.atomic.add(start, lin + 1, 1)


#: one block of this many threads scans the chunk totals of the cell counts; in the
#: simulator every thread is a Python thread, so it uses fewer (same algorithm, more
#: cells per chunk)
_SCAN_CHUNKS = 64 if simulator_enabled() else 1024


@cuda.jit
def _scan_chunks(start, ntot, csize, part):
    t = cuda.grid(1)
    if t >= part.shape[0]:
        return
    s = 0
    for e in range(t * csize, min((t + 1) * csize, ntot)):
        s += start[1 + e]
    part[t] = s


@cuda.jit
def _scan_parts(part):
    """Exclusive scan of ``part`` (at most 1024 entries) by one block (Hillis–Steele)."""
    sh = cuda.shared.array(_SCAN_CHUNKS, dtype=np.int64)
    t = cuda.threadIdx.x
    m = part.shape[0]
    v = part[t] if t < m else 0
    sh[t] = v
    cuda.syncthreads()
    off = 1
    while off < _SCAN_CHUNKS:
        x = sh[t - off] if t >= off else 0
        cuda.syncthreads()
        sh[t] += x
        cuda.syncthreads()
        off *= 2
    if t < m:
        part[t] = sh[t] - v


@cuda.jit
def _scan_apply(start, ntot, csize, part):
    t = cuda.grid(1)
    if t >= part.shape[0]:
        return
    s = part[t]
    for e in range(t * csize, min((t + 1) * csize, ntot)):
        s += start[1 + e]
        start[1 + e] = s


@cuda.jit
def _scatter(cid, fill, order):
    i = cuda.grid(1)
    if i >= cid.shape[0]:
        return
    slot = cuda.atomic.add(fill, cid[i], 1)
    order[slot] = i


@cuda.jit
def _sort_cells(start, order, ntot):
    """Insertion sort of each cell's slice by particle index (the CPU's stable order)."""
    c = cuda.grid(1)
    if c >= ntot:
        return
    for s in range(start[c] + 1, start[c + 1]):
        v = order[s]
        q = s - 1
        while q >= start[c] and order[q] > v:
            order[q + 1] = order[q]
            q -= 1
        order[q + 1] = v


class DeviceCells:
    """A cell-linked list on the device: ``order[start[c]:start[c+1]]`` are the particles
    of cell ``c`` by index; ``cid[i]`` the cell of particle ``i``; ``ncell``, ``length``
    (periodic lengths, 0 elsewhere) and ``periodic`` as device arrays for the kernels."""

    def __init__(self, pos, radius, box_lo, box_hi, periodic):
        n = pos.shape[0]
        self.radius = float(radius)
        bmin = cuda.to_device(np.full(3, np.inf))
        bmax = cuda.to_device(np.full(3, -np.inf))
        if n:
            _bounds[blocks(n), THREADS](pos, n, bmin, bmax)
        pmin, pmax = (bmin.copy_to_host(), bmax.copy_to_host()) if n else (np.zeros(3), np.zeros(3))
        lo, length, ncell, cell = _nb.cell_geometry_of_bounds(pmin, pmax, n, radius, np.asarray(box_lo, float),
                                                          np.asarray(box_hi, float), periodic)
        self.lo, self.cell, self.ncell_host = lo, cell, ncell
        ntot = int(ncell.prod())
        self.ntot = ntot
        self.cid = cuda.device_array(n, np.int64)
        self.start = cuda.to_device(np.zeros(ntot + 1, np.int64))
        _cell_ids[blocks(n), THREADS](pos, lo[0], lo[1], lo[2], cell[0], cell[1], cell[2],
                                      int(ncell[0]), int(ncell[1]), int(ncell[2]), self.cid, self.start)
        nchunk = min(_SCAN_CHUNKS, ntot)
        csize = (ntot + nchunk - 1) // nchunk
        part = cuda.device_array(nchunk, np.int64)
        with warnings.catch_warnings():
            # the chunk scans are small launches by design (at most 1024 threads)
            warnings.filterwarnings("ignore", message="Grid size .* under-utilization")
            _scan_chunks[blocks(nchunk), THREADS](self.start, ntot, csize, part)
            _scan_parts[1, _SCAN_CHUNKS](part)
            _scan_apply[blocks(nchunk), THREADS](self.start, ntot, csize, part)
        fill = cuda.device_array(ntot, np.int64)
        _copy[blocks(ntot), THREADS](fill, self.start)  # fill[c] = start[c], c < ntot
        self.order = cuda.device_array(n, np.int64)
        _scatter[blocks(n), THREADS](self.cid, fill, self.order)
        _sort_cells[blocks(ntot), THREADS](self.start, self.order, ntot)
        self.ncell = cuda.to_device(ncell)
        self.length = cuda.to_device(length)
        self.periodic = cuda.to_device(np.asarray(periodic, dtype=np.bool_))


@cuda.jit
def _neighbour_counts(pos, radius, length, periodic, ncell, cid, start, order, counts):
    i = cuda.grid(1)
    n = pos.shape[0]
    if i >= n:
        return
    r2max = radius * radius
    m = 0
    walk = cell_walk(cid[i], ncell)
    for q in range(walk[3] * walk[4] * walk[5]):
        cell = walk_cell(q, walk, ncell, periodic)
        if cell < 0:
            continue
        for s in range(start[cell], start[cell + 1]):
            j = order[s]
            if j == i:
                continue
            if separation2(pos, i, j, length, periodic)[3] < r2max:
                m += 1
    counts[i] = m


def neighbour_counts(pos, cells: DeviceCells):
    """Device array: number of neighbours of every particle (pairs closer than the radius)."""
    n = pos.shape[0]
    counts = cuda.device_array(n, np.int64)
    _neighbour_counts[blocks(n), THREADS](pos, cells.radius, cells.length, cells.periodic, cells.ncell,
                                          cells.cid, cells.start, cells.order, counts)
    return counts


# --------------------------------------------------------------------------------------
# density, EOS, rates


@cuda.jit
def _summation_density(pos, mass, kind, radius, length, periodic, ncell, cid, start, order, kcode, h, dim, rho):
    i = cuda.grid(1)
    n = pos.shape[0]
    if i >= n or kind[i] == 2:
        return
    r2max = radius * radius
    sm = mass[i] * kernel_w(kcode, 0.0, h, dim)
    walk = cell_walk(cid[i], ncell)
    for q in range(walk[3] * walk[4] * walk[5]):
        cell = walk_cell(q, walk, ncell, periodic)
        if cell < 0:
            continue
        for s in range(start[cell], start[cell + 1]):
            j = order[s]
            if j == i:
                continue
            dx, dy, dz, r2 = separation2(pos, i, j, length, periodic)
            if r2 < r2max and kind[j] != 2:
                sm += mass[j] * kernel_w(kcode, math.sqrt(r2), h, dim)
    rho[i] = sm


def summation_density(pos, mass, kind, cells: DeviceCells, kcode: int, h: float, dim: int, rho) -> None:
    """Eq. 4.5 into the device array ``rho`` (virtual particles keep theirs)."""
    n = pos.shape[0]
    _summation_density[blocks(n), THREADS](pos, mass, kind, cells.radius, cells.length, cells.periodic, cells.ncell,
                                           cells.cid, cells.start, cells.order, int(kcode), float(h), int(dim), rho)


@cuda.jit
def _eos(rho, u, ftype, kind, code, gamma, rho0, b, chi, cv, pmin, p, c, T, s):
    i = cuda.grid(1)
    if i >= rho.shape[0] or kind[i] == 2:
        return
    f = ftype[i]
    p[i], c[i], T[i], s[i] = eos_values(rho[i], u[i], code[f], gamma[f], rho0[f], b[f], chi[f], cv[f], pmin[f], True)


@cuda.jit
def _rates(pos, vel, vcont, mass, rho, p, c, T, ftype, kind, radius, length, periodic, ncell, cid, start, order,
           kcode, h, dim, alpha, beta, g0, g1, g2, conductivity, lj_d, lj_r0, xsph_eps, wall_friction, energy,
           acc, dudt, drhodt, dvx, phimax):
    i = cuda.grid(1)
    n = pos.shape[0]
    if i >= n:
        return
    eta2 = 0.01 * h * h
    r2max = radius * radius
    ax = 0.0
    ay = 0.0
    az = 0.0
    du = 0.0
    dr = 0.0
    xx = 0.0
    xy = 0.0
    xz = 0.0
    pm = 0.0
    if kind[i] != 2:
        fi = ftype[i]
        pi_r2 = p[i] / (rho[i] * rho[i])
        ki = conductivity[fi]
        walk = cell_walk(cid[i], ncell)
        for q in range(walk[3] * walk[4] * walk[5]):
            cell = walk_cell(q, walk, ncell, periodic)
            if cell < 0:
                continue
            for s in range(start[cell], start[cell + 1]):
                j = order[s]
                if j == i:
                    continue
                dx, dy, dz, r2 = separation2(pos, i, j, length, periodic)
                if not r2 < r2max:
                    continue
                r = math.sqrt(r2)
                if r == 0.0:
                    continue
                if kind[j] == 2:
                    if kind[i] == 0 and r < lj_r0:
                        f = lennard_jones_over_r(r2, lj_d, lj_r0)
                        ax += f * dx
                        ay += f * dy
                        az += f * dz
                    if wall_friction and xsph_eps > 0.0:
                        tx, ty, tz = xsph_term(2, True, xsph_eps, kernel_w(kcode, r, h, dim), mass[i], rho[i], 0.0,
                                               0.0, vel[i, 0], vel[i, 1], vel[i, 2], 0.0, 0.0, 0.0)
                        xx += tx
                        xy += ty
                        xz += tz
                    continue
                vx = vel[i, 0] - vel[j, 0]
                vy = vel[i, 1] - vel[j, 1]
                vz = vel[i, 2] - vel[j, 2]
                gx, gy, gz, term, visc, mphi, vdotg, dvcg, irb, heat, wf = pair_terms(
                    kcode, h, dim, eta2, alpha, beta, xsph_eps, r, r2, (dx, dy, dz), (vx, vy, vz),
                    (vcont[i, 0] - vcont[j, 0], vcont[i, 1] - vcont[j, 1], vcont[i, 2] - vcont[j, 2]),
                    (pi_r2, rho[i], c[i], T[i], ki), (p[j] / (rho[j] * rho[j]), rho[j], c[j], T[j], conductivity[ftype[j]]))
                if mphi > pm:
                    pm = mphi
                mj = mass[j]
                ax -= mj * term * gx
                ay -= mj * term * gy
                az -= mj * term * gz
                du += mj * ((pi_r2 + 0.5 * visc) * vdotg + heat)
                dr += mj * irb * dvcg
                xx -= mj * wf * vx
                xy -= mj * wf * vy
                xz -= mj * wf * vz
        if kind[i] == 0:
            ax += g0
            ay += g1
            az += g2
        else:
            ax = 0.0
            ay = 0.0
            az = 0.0
            xx = 0.0
            xy = 0.0
            xz = 0.0
        dr *= rho[i]
    acc[i, 0] = ax
    acc[i, 1] = ay
    acc[i, 2] = az
    dudt[i] = du if energy else 0.0
    drhodt[i] = dr
    dvx[i, 0] = xx
    dvx[i, 1] = xy
    dvx[i, 2] = xz
    phimax[i] = pm


@cuda.jit
def _xsph_velocity(pos, vel, mass, rho, kind, radius, length, periodic, ncell, cid, start, order, kcode, h, dim,
                   xsph_eps, wall_friction, out):
    """XSPH velocity ṽ_i = v_i + ε Σ_j (m_j/ρ̄_ij)(v_j − v_i) W_ij (Eq. 4.57; virtual
    neighbours with v = 0 when wall friction is on), as
    :func:`mesosteel.sph.equations.xsph_velocity`; fixed and virtual particles keep v."""
    i = cuda.grid(1)
    n = pos.shape[0]
    if i >= n:
        return
    ox = vel[i, 0]
    oy = vel[i, 1]
    oz = vel[i, 2]
    if kind[i] == 0:
        r2max = radius * radius
        walk = cell_walk(cid[i], ncell)
        for q in range(walk[3] * walk[4] * walk[5]):
            cell = walk_cell(q, walk, ncell, periodic)
            if cell < 0:
                continue
            for s in range(start[cell], start[cell + 1]):
                j = order[s]
                if j == i:
                    continue
                dx, dy, dz, r2 = separation2(pos, i, j, length, periodic)
                if not r2 < r2max:
                    continue
                if kind[j] == 2 and not wall_friction:
                    continue
                wij = kernel_w(kcode, math.sqrt(r2), h, dim)
                tx, ty, tz = xsph_term(kind[j], wall_friction, xsph_eps, wij, mass[i], rho[i], mass[j], rho[j],
                                       vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1], vel[j, 2])
                ox += tx
                oy += ty
                oz += tz
    out[i, 0] = ox
    out[i, 1] = oy
    out[i, 2] = oz


@cuda.jit
def _dt_limits(h, c, phimax, acc, rho, ftype, kind, cv, conductivity, alpha, beta, out):
    """Atomic minima of the three limits of Eqs 4.55–4.56 into ``out`` (min is exact in
    any order)."""
    i = cuda.grid(1)
    if i >= c.shape[0] or kind[i] == 2:
        return
    f = ftype[i]
    k = conductivity[f]
    if k > 0.0:
        cuda.atomic.min(out, 2, rho[i] * cv[f] * h * h / k)
    if kind[i] != 0:
        return
    den = c[i] + 0.6 * (alpha * c[i] + beta * phimax[i])
    if den > 0.0:
        cuda.atomic.min(out, 0, h / den)
    a = math.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2)
    if a > 0.0:
        cuda.atomic.min(out, 1, math.sqrt(h / a))


# --------------------------------------------------------------------------------------
# integrator pieces (fused per particle: each kernel does what the CPU integrator does
# with whole-array NumPy expressions between two force evaluations, same operations)


@cuda.jit
def _verlet_pre(kind, pos, vel, acc, u, dudt, rho, drhodt, dvx, hdt, dt, cont, vh, uh, rh, old, new):
    """vh = v + ½dt a, uh = U + ½dt U̇, rh = ρ + ½dt ρ̇ (continuity), old = x,
    new = x + dt (vh + δv) for fluid particles (x + dt·0 otherwise)."""
    i = cuda.grid(1)
    if i >= pos.shape[0]:
        return
    for a in range(3):
        v = vel[i, a] + hdt * acc[i, a]
        vh[i, a] = v
        old[i, a] = pos[i, a]
        new[i, a] = pos[i, a] + dt * ((v + dvx[i, a]) if kind[i] == 0 else 0.0)
    uh[i] = u[i] + hdt * dudt[i]
    if cont:
        rh[i] = rho[i] + hdt * drhodt[i]


@cuda.jit
def _verlet_mid(vh, acc, uh, dudt, rho, rh, drhodt, hdt, cont, vp, up, rp):
    """Predicted state for the rates at t+dt: vp = vh + ½dt a, up = uh + ½dt U̇,
    rp = ρ (summation: overwritten by the density) or rh + ½dt ρ̇."""
    i = cuda.grid(1)
    if i >= vh.shape[0]:
        return
    for a in range(3):
        vp[i, a] = vh[i, a] + hdt * acc[i, a]
    up[i] = uh[i] + hdt * dudt[i]
    rp[i] = (rh[i] + hdt * drhodt[i]) if cont else rho[i]


@cuda.jit
def _verlet_post(kind, vh, acc, uh, dudt, rh, drhodt, hdt, cont, vel, u, rho):
    """Second half kick: v = vh + ½dt a (fluid; 0 otherwise), U = uh + ½dt U̇,
    ρ = rh + ½dt ρ̇ (continuity)."""
    i = cuda.grid(1)
    if i >= vh.shape[0]:
        return
    for a in range(3):
        vel[i, a] = (vh[i, a] + hdt * acc[i, a]) if kind[i] == 0 else 0.0
    u[i] = uh[i] + hdt * dudt[i]
    if cont:
        rho[i] = rh[i] + hdt * drhodt[i]


@cuda.jit
def _pc_half(kind, pos, vel, acc, u, dudt, rho, drhodt, dvx, hdt, cont, xh, vh, uh, rh):
    """Midpoint rule, half step: xh = x + ½dt (v + δv) (fluid), vh = v + ½dt a,
    uh = U + ½dt U̇, rh = ρ (+ ½dt ρ̇ with continuity)."""
    i = cuda.grid(1)
    if i >= pos.shape[0]:
        return
    for a in range(3):
        xh[i, a] = pos[i, a] + hdt * ((vel[i, a] + dvx[i, a]) if kind[i] == 0 else 0.0)
        vh[i, a] = vel[i, a] + hdt * acc[i, a]
    uh[i] = u[i] + hdt * dudt[i]
    rh[i] = (rho[i] + hdt * drhodt[i]) if cont else rho[i]


@cuda.jit
def _pc_full(kind, pos, vel, vh, acc, u, dudt, rho, drhodt, dvx, dt, cont, xn, vn, un, rn):
    """Midpoint rule, full step from t with the half-step rates: xn = x + dt (vh + δv)
    (fluid), vn = v + dt a (fluid; 0 otherwise), un = U + dt U̇, rn = ρ (+ dt ρ̇)."""
    i = cuda.grid(1)
    if i >= pos.shape[0]:
        return
    for a in range(3):
        xn[i, a] = pos[i, a] + dt * ((vh[i, a] + dvx[i, a]) if kind[i] == 0 else 0.0)
        vn[i, a] = (vel[i, a] + dt * acc[i, a]) if kind[i] == 0 else 0.0
    un[i] = u[i] + dt * dudt[i]
    rn[i] = (rho[i] + dt * drhodt[i]) if cont else rho[i]


@cuda.jit
def _copy(out, x):
    """out[i] = x[i] for i < len(out) (1D)."""
    i = cuda.grid(1)
    if i < out.shape[0]:
        out[i] = x[i]


@cuda.jit
def _walls(pos_new, pos_old, vel, kind, walls, lo, hi, reflective, segments, nseg, mirror, hits, length, periodic):
    """Reflective walls (box faces, 2D segments) as :func:`mesosteel.sph.boundaries.reflect`
    when ``walls`` — back to the previous position, or with ``mirror`` to the mirror image
    across the wall — then the periodic wrap of
    :func:`~mesosteel.sph.boundaries.wrap_periodic` (both per particle, so one kernel does
    both in the CPU's order)."""
    i = cuda.grid(1)
    if i >= pos_new.shape[0]:
        return
    if walls and kind[i] == 0 and reflect_particle(i, pos_new, pos_old, vel, lo, hi, reflective, segments, nseg,
                                                   mirror):
        cuda.atomic.add(hits, 0, 1)
    for a in range(3):
        if periodic[a]:
            x = pos_new[i, a] - lo[a]
            x -= length[a] * math.floor(x / length[a])
            if x >= length[a]:
                x = 0.0
            pos_new[i, a] = lo[a] + x


# --------------------------------------------------------------------------------------


class SPHDevice:
    """The particles of an :class:`mesosteel.sph.model.SPH` model on the device, stepped
    there with the model's equations, integrator and boundaries.

    Built from a model right after its construction (or after any step): copies the
    particle state and the parameters; :meth:`advance` then runs ``nsteps`` steps exactly
    as ``model.advance`` would (fixed or adaptive Δt; ``sph.end_time_s`` is not
    handled: advance to it on the CPU model). :meth:`to_host` returns the state.
    """

    STATE = ("pos", "vel", "u", "rho", "mass", "acc", "dudt", "drhodt", "dvx", "phimax", "p", "c", "T", "s")

    def __init__(self, model):
        m = model
        s = m.case.sph
        self.n = n = m.pos.shape[0]
        self.dim, self.h, self.support, self.kcode = m.dim, float(m.h), float(m.support), int(m.kernel.code)
        self.summation = s.density == "summation"
        self.verlet = s.integrator == "verlet"
        self.energy = bool(s.energy)
        self.alpha, self.beta, self.xsph, self.cfl, self.force_cfl = (float(s.av_alpha), float(s.av_beta),
                                                                     float(s.xsph_epsilon), float(s.cfl),
                                                                     float(s.force_cfl))
        self.friction = bool(m.case.virtual.friction)
        self.lj_d, self.lj_r0 = float(m.lj_d), float(m.lj_r0)
        self.gravity = tuple(float(v) for v in m.gravity)
        self.fixed_dt = m.fixed_dt
        self.box_lo, self.box_hi = np.array(m.lo, float), np.array(m.hi, float)
        self.periodic_h = np.asarray(m.periodic, np.bool_)
        self.any_walls = bool(m.reflective.any() or m.segments.shape[0])
        self.mirror = getattr(m.case.domain, "reflection", "previous") == "mirror"
        self.clock = Clock(m.step, m.time)
        self.dt = m.dt
        # state (5 vectors, 9 scalars), work (4 vectors, 4 scalars), cells (~4 int64)
        check_device_memory(8 * n * (5 * 3 + 9 + 4 * 3 + 4 + 4), "block", "use fewer particles (larger spacing_m)")
        td = cuda.to_device
        self.d = {k: td(np.ascontiguousarray(getattr(m, k))) for k in self.STATE}
        self.d["kind"] = td(np.ascontiguousarray(m.kind))
        self.d["ftype"] = td(np.ascontiguousarray(m.ftype_eos))
        f = m.fluids
        self.fl = {k: td(np.ascontiguousarray(getattr(f, k))) for k in ("code", "gamma", "rho0", "b", "chi", "cv",
                                                                          "conductivity")}
        # Tait pressure floor per fluid (−inf: none)
        self.fl["pmin"] = td(np.ascontiguousarray(getattr(f, "pmin", np.full(f.code.size, -np.inf)), dtype=float))
        self.lo_d, self.hi_d = td(self.box_lo), td(self.box_hi)
        self.length_d = td(np.asarray(m.length, float))
        self.periodic_d = td(self.periodic_h)
        self.reflective_d = td(np.asarray(m.reflective, np.bool_))
        self.segments_d = td(np.ascontiguousarray(m.segments, dtype=float).reshape(-1, 4)
                             if m.segments.shape[0] else np.zeros((1, 4)))
        self.n_segments = int(m.segments.shape[0])
        self.hits = td(np.zeros(1, np.int64))
        self._reflections0 = int(m.n_reflections)
        self.cells = None
        # work arrays
        self.w = {k: cuda.device_array((n, 3)) for k in ("vh", "old", "new", "vp", "vcont")}
        self.w.update({k: cuda.device_array(n) for k in ("uh", "rh", "up", "rp")})

    # ----------------------------------------------------------------------------------
    def _launch(self, kern, *args):
        kern[blocks(self.n), THREADS](*args)

    def evaluate(self, pos, vel, u, rho) -> None:
        """Cells, density (summation), EOS and rates at the given state (device arrays);
        fills ``rho`` (summation) and p, c, T, s, acc, dudt, drhodt, dvx, phimax."""
        d, fl = self.d, self.fl
        self.cells = cl = DeviceCells(pos, self.support, self.box_lo, self.box_hi, self.periodic_h)
        if self.summation:
            summation_density(pos, d["mass"], d["kind"], cl, self.kcode, self.h, self.dim, rho)
        self._launch(_eos, rho, u, d["ftype"], d["kind"], fl["code"], fl["gamma"], fl["rho0"], fl["b"], fl["chi"],
                     fl["cv"], fl["pmin"], d["p"], d["c"], d["T"], d["s"])
        vcont = vel
        if not self.summation and self.xsph > 0.0:
            # continuity with the XSPH velocity (§4.7), as the CPU model
            vcont = self.w["vcont"]
            self._launch(_xsph_velocity, pos, vel, d["mass"], rho, d["kind"], cl.radius, cl.length, cl.periodic,
                         cl.ncell, cl.cid, cl.start, cl.order, self.kcode, self.h, self.dim, self.xsph, self.friction,
                         vcont)
        g = self.gravity
        self._launch(_rates, pos, vel, vcont, d["mass"], rho, d["p"], d["c"], d["T"], d["ftype"], d["kind"], cl.radius,
                     cl.length, cl.periodic, cl.ncell, cl.cid, cl.start, cl.order, self.kcode, self.h, self.dim,
                     self.alpha, self.beta, g[0], g[1], g[2], fl["conductivity"], self.lj_d, self.lj_r0, self.xsph,
                     self.friction, self.energy, d["acc"], d["dudt"], d["drhodt"], d["dvx"], d["phimax"])

    def dt_limit(self) -> float:
        """min(λ₁Δt₁, λ₂Δt₂, 0.1Δt₃) at the current state (as ``SPH._dt_limit``) [s]."""
        d, fl = self.d, self.fl
        out = cuda.to_device(np.full(3, np.inf))
        self._launch(_dt_limits, 0.5 * self.support, d["c"], d["phimax"], d["acc"], d["rho"], d["ftype"], d["kind"],
                     fl["cv"], fl["conductivity"], self.alpha, self.beta, out)
        dt1, dt2, dt3 = out.copy_to_host()
        return min(self.cfl * dt1, self.force_cfl * dt2, 0.1 * dt3)

    def _boundaries(self, new, old, vel) -> None:
        if self.any_walls or self.periodic_h.any():
            self._launch(_walls, new, old, vel, self.d["kind"], self.any_walls, self.lo_d, self.hi_d,
                         self.reflective_d, self.segments_d, self.n_segments, self.mirror, self.hits, self.length_d,
                         self.periodic_d)

    def _step(self, dt: float) -> None:
        d, w, L = self.d, self.w, self._launch
        hdt = 0.5 * dt
        cont = not self.summation
        if self.verlet:
            L(_verlet_pre, d["kind"], d["pos"], d["vel"], d["acc"], d["u"], d["dudt"], d["rho"], d["drhodt"],
              d["dvx"], hdt, dt, cont, w["vh"], w["uh"], w["rh"], w["old"], w["new"])
            self._boundaries(w["new"], w["old"], w["vh"])
            L(_verlet_mid, w["vh"], d["acc"], w["uh"], d["dudt"], d["rho"], w["rh"], d["drhodt"], hdt, cont,
              w["vp"], w["up"], w["rp"])
            self.evaluate(w["new"], w["vp"], w["up"], w["rp"])
            d["pos"], w["new"] = w["new"], d["pos"]
            L(_verlet_post, d["kind"], w["vh"], d["acc"], w["uh"], d["dudt"], w["rh"], d["drhodt"], hdt, cont,
              d["vel"], d["u"], d["rho"])
            if self.summation:
                d["rho"], w["rp"] = w["rp"], d["rho"]
        else:
            L(_pc_half, d["kind"], d["pos"], d["vel"], d["acc"], d["u"], d["dudt"], d["rho"], d["drhodt"], d["dvx"],
              hdt, cont, w["new"], w["vh"], w["uh"], w["rh"])
            self._boundaries(w["new"], d["pos"], w["vh"])
            self.evaluate(w["new"], w["vh"], w["uh"], w["rh"])
            L(_pc_full, d["kind"], d["pos"], d["vel"], w["vh"], d["acc"], d["u"], d["dudt"], d["rho"], d["drhodt"],
              d["dvx"], dt, cont, w["old"], w["vp"], w["up"], w["rp"])
            self._boundaries(w["old"], d["pos"], w["vp"])
            self.evaluate(w["old"], w["vp"], w["up"], w["rp"])
            d["pos"], w["old"] = w["old"], d["pos"]
            d["vel"], w["vp"] = w["vp"], d["vel"]
            d["u"], w["up"] = w["up"], d["u"]
            d["rho"], w["rp"] = w["rp"], d["rho"]
        fl = self.fl
        L(_eos, d["rho"], d["u"], d["ftype"], d["kind"], fl["code"], fl["gamma"], fl["rho0"], fl["b"], fl["chi"],
          fl["cv"], fl["pmin"], d["p"], d["c"], d["T"], d["s"])

    # the clock's stepping protocol (mesosteel.clock.Clock.run), for stepping the device
    # state on its own (tests); SPHCuda steps it through the CPU model's clock instead
    finished = False
    stop_time = None

    @property
    def step(self) -> int:
        return self.clock.step

    @property
    def time(self) -> float:
        return self.clock.time

    def stepping(self):
        return contextlib.nullcontext()

    def next_dt(self) -> float:
        return self.fixed_dt if self.fixed_dt is not None else self.dt_limit()

    def take_step(self, dt: float) -> None:
        self.dt = dt
        self._step(dt)

    def stepped(self) -> None:
        pass

    def advance(self, nsteps: int) -> None:
        """``nsteps`` steps (Δt fixed, or adaptive from the device state)."""
        self.clock.run(self, nsteps)

    @property
    def n_reflections(self) -> int:
        """Reflections at walls so far (counted on the device; read on demand)."""
        return self._reflections0 + int(self.hits.copy_to_host()[0])

    def to_host(self) -> dict[str, np.ndarray]:
        """Copies of the particle state (names as ``SPH.state_arrays``)."""
        return {k: v.copy_to_host() for k, v in self.d.items() if k in self.STATE}

    def copy_to_model(self, model) -> None:
        """Write the device state, step, time and Δt into the CPU model (for output)."""
        for k, v in self.to_host().items():
            setattr(model, k, v)
        model.clock.set(self.step, self.time)
        model.dt, model.n_reflections = self.dt, self.n_reflections

    def bytes_per_step(self) -> int:
        """Ideal DRAM bytes of one step: every array a kernel touches read or written
        once per particle (neighbours' data assumed served from cache), summed over the
        kernels of a step. An estimate for the bandwidth figure of benchmarks/gpu.py."""
        cells = 24 + (24 + 8) + (8 + 8 + 8) + 16          # bounds; cell ids; scatter; sort
        dens = (24 + 8 + 1 + 8) if self.summation else 0  # pos, mass, kind -> rho
        eos = (8 + 8 + 8 + 1) + 4 * 8                     # rho, u, ftype, kind -> p, c, T, s
        rates = (24 + 24 + 5 * 8 + 8 + 1 + 8 + 8) + (24 + 8 + 8 + 24 + 8)  # own state, cid, order -> rates
        evaluate = cells + dens + eos + rates
        walls = (24 + 24 + 24 + 1) + (24 + 24) if (self.any_walls or self.periodic_h.any()) else 0
        if self.verlet:
            integ = (129 + 88) + walls + (80 + 40) + (81 + 40) + eos  # pre, walls, mid, post, final EOS
            return int((evaluate + integ) * self.n)
        integ = 2 * (121 + 80) + 2 * walls + eos  # half, full, their walls, final EOS
        return int((2 * evaluate + integ) * self.n)
