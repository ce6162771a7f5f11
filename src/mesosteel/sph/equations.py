"""The SPH particle equations (thesis §4.2, §4.5–4.7, App. B), as Numba pair loops.

The hot path of a step (:func:`gather`, :func:`summation_density_cells`,
:func:`xsph_velocity_cells`, :func:`rates`) scans the cells of a
:class:`~mesosteel.sph.neighbours.CellList` over copies of the particle arrays in cell
(slot) order, with no stored neighbour list; the other passes (viscous stress, multiphase,
entropy, and the list forms :func:`summation_density`, :func:`xsph_velocity`) read a
compressed neighbour list (see :mod:`.neighbours`). Both visit the neighbours in the same
order, except :func:`rates`, which evaluates each pair once for both particles and sums
per-chunk buffers in a fixed order (:func:`pair_plan`).

Particle kinds: 0 fluid, 1 fixed (takes part in every sum, does not move), 2 virtual
(boundary particles: only Lennard-Jones repulsion, Eq. 4.58, and optionally XSPH friction),
3 rigid (a fixed particle that moves with its body, :mod:`~mesosteel.sph.bodies`; its
acceleration is summed from the fluid neighbours only: the force of the liquid on the body).

Equations, for fluid/fixed particles i and neighbours j (∇W = ∇_i W_ij, r = r_i − r_j):

- summation density, Eq. 4.5: ρ_i = Σ_j m_j W_ij (self term included);
- continuity, Eq. 4.21: dρ_i/dt = ρ_i Σ_j (m_j/ρ̄_ij) v_ij·∇W;
- momentum, Eqs 4.11, 4.25 with Monaghan's viscosity (Eq. 4.51, 0.01h² in the
  denominator of φ, docs/thesis-notes.md §4.3):
  dv_i/dt = −Σ_j m_j (P_i/ρ_i² + P_j/ρ_j² + Π_ij) ∇W + g;
- internal energy, Eq. 4.13 with the velocity divergence of Eq. B.4 and viscous heating:
  dU_i/dt = Σ_j m_j (P_i/ρ_i² + Π_ij/2) v_ij·∇W, which conserves Σ m (v²/2 + U) exactly
  together with the momentum equation;
- heat conduction, Eq. 4.76 (Cleary–Monaghan form, sign such that heat flows from hot to
  cold): dU_i/dt += Σ_j m_j 4K_iK_j/(K_i+K_j) (T_i − T_j) r·∇W / (ρ_iρ_j (r² + 0.01h²));
- XSPH, Eq. 4.57: δv_i = ε Σ_j (m_j/ρ̄_ij) (v_j − v_i) W_ij (virtual neighbours count
  with v = 0 when wall friction is on);
- Lennard-Jones repulsion from virtual particles, Eq. 4.58, per unit mass:
  D ((r₀/r)¹² − (r₀/r)⁶) r / r² for r < r₀.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .eos import eos_point
from .kernels import kernel_dwdr, kernel_dwdr_over_r, kernel_w
from .neighbours import cell_runs, min_image, pair_separation


@nb.njit(cache=True, parallel=True)
def summation_density(pos, mass, kind, offsets, idx, length, periodic, kcode, h, dim, rho):
    """Eq. 4.5 into ``rho`` for fluid and fixed particles (virtual ones keep theirs)."""
    w0 = kernel_w(kcode, 0.0, h, dim)
    for i in nb.prange(pos.shape[0]):
        if kind[i] == 2:
            continue
        s = mass[i] * w0
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            if kind[j] == 2:
                continue
            dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
            dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
            dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
            s += mass[j] * kernel_w(kcode, np.sqrt(dx * dx + dy * dy + dz * dz), h, dim)
        rho[i] = s


@nb.njit(cache=True, inline="always")
def monaghan_viscosity(vdotr, r2, h, eta2, cbar, inv_rhobar, alpha, beta):
    """Monaghan's artificial viscosity Π_ij of Eq. 4.51 for an approaching pair
    (v_ij·r_ij < 0), with φ_ij = h v·r/(r² + η²), η² = 0.01h² (docs/thesis-notes.md §4.3).

    ``vdotr`` [m²/s], ``r2`` [m²], ``h`` [m], ``cbar`` mean sound speed [m/s],
    ``inv_rhobar`` 1/ρ̄_ij [m³/kg]. Returns (Π_ij [m⁵/(kg s²)], −φ_ij [m/s]); −φ_ij enters
    the time-step limit."""
    phi = h * vdotr / (r2 + eta2)
    return (-alpha * cbar * phi + beta * phi * phi) * inv_rhobar, -phi


@nb.njit(cache=True, inline="always")
def pair_terms(kcode, h, dim, eta2, alpha, beta, xsph_eps, r, r2, d, v, dvc, i_state, j_state):
    """The physics of one pair of non-virtual particles i, j (r_ij = x_i − x_j ≠ 0 inside
    the support), shared by the CPU pair loop :func:`rates` and the CUDA kernel
    (:mod:`mesosteel.gpu.sph_cuda`), each of which adds the terms up in its own order.

    ``d = (dx, dy, dz)`` = r_ij [m], ``v`` = v_ij [m/s], ``dvc`` = the difference of the
    continuity velocities [m/s]; ``i_state``, ``j_state`` = (P/ρ² [m⁵/(kg s²)], ρ [kg/m³],
    c [m/s], T [K], K [W/(m K)]) of each particle. Returns

    ``(gx, gy, gz, term, visc, mphi, vdotg, dvcg, irb, heat, wf)``: ∇_i W_ij [1/m⁴ in 3D], the
    momentum factor P_i/ρ_i² + P_j/ρ_j² + Π_ij (Eq. 4.11 with Eq. 4.51), Π_ij, −φ_ij (for
    the time step), v_ij·∇W, Δv_cont·∇W and 1/ρ̄_ij = 2/(ρ_i + ρ_j) (continuity, Eq. 4.21), the heat
    conduction term K̄_ij (T_i − T_j) r·∇W/(ρ_iρ_j(r² + 0.01h²)) (Eq. 4.76, K̄ the harmonic
    mean ×2), and the XSPH weight ε W_ij/ρ̄_ij (Eq. 4.57, 0 without XSPH)."""
    dx, dy, dz = d
    vx, vy, vz = v
    pi_r2, rhoi, ci, Ti, ki = i_state
    pt_r2, rhot, ct, Tt, kj = j_state
    f = kernel_dwdr_over_r(kcode, r, h, dim)
    gx = f * dx
    gy = f * dy
    gz = f * dz
    vdotr = vx * dx + vy * dy + vz * dz
    irb = 2.0 / (rhoi + rhot)  # 1/ρ̄_ij
    visc = 0.0
    mphi = 0.0
    if vdotr < 0.0:
        visc, mphi = monaghan_viscosity(vdotr, r2, h, eta2, 0.5 * (ci + ct), irb, alpha, beta)
    term = pi_r2 + pt_r2 + visc
    vdotg = vx * gx + vy * gy + vz * gz
    dvcg = dvc[0] * gx + dvc[1] * gy + dvc[2] * gz
    heat = 0.0
    if ki > 0.0 and kj > 0.0:
        kij = 4.0 * ki * kj / (ki + kj)
        heat = kij * (Ti - Tt) * (dx * gx + dy * gy + dz * gz) / (rhoi * rhot * (r2 + eta2))
    wf = xsph_eps * irb * kernel_w(kcode, r, h, dim) if xsph_eps > 0.0 else 0.0
    return gx, gy, gz, term, visc, mphi, vdotg, dvcg, irb, heat, wf


@nb.njit(cache=True, inline="always")
def lennard_jones_over_r(r2, d_m2_s2, r0_m):
    """The virtual-wall repulsion of Eq. 4.58 divided by r: D((r₀/r)¹² − (r₀/r)⁶)/r² [1/s²];
    times the separation vector it is the acceleration [m/s²]. Applied for r < r₀ only."""
    q2 = (r0_m * r0_m) / r2
    q6 = q2 * q2 * q2
    return d_m2_s2 * (q6 * q6 - q6) / r2


@nb.njit(cache=True, inline="always")
def _chunk(k, nchunk, n):
    """Slots ``[lo, hi)`` of chunk ``k`` of ``nchunk`` over ``n`` slots."""
    return k * n // nchunk, (k + 1) * n // nchunk


@nb.njit(cache=True, inline="always")
def _nchunks(n):
    """Chunks of the parallel slot loops (split evenly among the threads), one cell-range
    buffer each."""
    return min(n, 256)


@nb.njit(cache=True, parallel=True)
def gather(order, vel, rho, u, mass, ftype, kind, code, gamma, rho0, b, chi, cv, pmin, pressure_forces,
           p, c, T, svel, srho, sp_r2, sc, sT, smass, sftype, skind):
    """The equation of state (:func:`~mesosteel.sph.eos.eos_point`, no entropy) into
    ``p, c, T`` for every particle but the virtual ones, and the particle arrays copied
    into slot order (slot ``s`` ← particle ``order[s]``) for the cell pair loops;
    ``sp_r2`` = P/ρ² [m^2/s^2] (0 without ``pressure_forces``: the multiphase form takes
    the pressure in its stress pass)."""
    for s in nb.prange(order.shape[0]):
        i = order[s]
        ri = rho[i]
        if kind[i] != 2:
            pi, ci, Ti, _ = eos_point(ri, u[i], ftype[i], code, gamma, rho0, b, chi, cv, pmin, False)
            p[i] = pi
            c[i] = ci
            T[i] = Ti
        else:
            pi = p[i]
            ci = c[i]
            Ti = T[i]
        svel[s, 0] = vel[i, 0]
        svel[s, 1] = vel[i, 1]
        svel[s, 2] = vel[i, 2]
        srho[s] = ri
        sp_r2[s] = pi / (ri * ri) if pressure_forces else 0.0
        sc[s] = ci
        sT[s] = Ti
        smass[s] = mass[i]
        sftype[s] = ftype[i]
        skind[s] = kind[i]


@nb.njit(cache=True, parallel=True)
def summation_density_cells(order, start, scell, ncell, spos, mass, kind, length, periodic, radius, kcode, h, dim,
                            rho):
    """:func:`summation_density` (Eq. 4.5) over the cells of a
    :class:`~mesosteel.sph.neighbours.CellList` (``spos`` in slot order, ``mass``,
    ``kind`` and ``rho`` in particle order), summed in the same order."""
    n = spos.shape[0]
    w0 = kernel_w(kcode, 0.0, h, dim)
    r2max = radius * radius
    nchunk = _nchunks(n)
    for k in nb.prange(nchunk):
        runs = np.empty((27, 2), np.uint64)  # unsigned slots: no negative-index wraparound in the loads
        prev = -1
        nr = 0
        lo, hi = _chunk(k, nchunk, n)
        for s in range(lo, hi):
            us = np.uint64(s)
            i = order[s]
            if kind[i] == 2:
                continue
            if scell[s] != prev:
                prev = scell[s]
                nr = cell_runs(prev, ncell, periodic, start, runs)
            acc = mass[i] * w0
            for q in range(nr):
                for t in range(runs[q, 0], runs[q, 1]):
                    j = order[t]
                    if t == us or kind[j] == 2:
                        continue
                    dx = min_image(spos[s, 0] - spos[t, 0], length[0], periodic[0])
                    dy = min_image(spos[s, 1] - spos[t, 1], length[1], periodic[1])
                    dz = min_image(spos[s, 2] - spos[t, 2], length[2], periodic[2])
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 < r2max:
                        acc += mass[j] * kernel_w(kcode, np.sqrt(r2), h, dim)
            rho[i] = acc


@nb.njit(cache=True, inline="always")
def _xsph_term(kind_j, wall_friction, xsph_eps, wij, mi, rhoi, mj, rhoj, vi0, vi1, vi2, vj0, vj1, vj2):
    """The term of particle j in the XSPH sum of Eq. 4.57 (zero-velocity virtual
    neighbours with friction): returns ε (m_j/ρ̄_ij) W_ij (v_j − v_i) (3 components)."""
    if kind_j == 2:
        if not wall_friction:
            return 0.0, 0.0, 0.0
        fac = xsph_eps * mi / rhoi * wij
        return -fac * vi0, -fac * vi1, -fac * vi2
    fac = xsph_eps * mj / (0.5 * (rhoi + rhoj)) * wij
    return fac * (vj0 - vi0), fac * (vj1 - vi1), fac * (vj2 - vi2)


@nb.njit(cache=True, parallel=True)
def xsph_velocity_cells(start, scell, ncell, spos, svel, smass, srho, skind, length, periodic, radius, kcode, h, dim,
                        xsph_eps, wall_friction, svcont):
    """:func:`xsph_velocity` (Eq. 4.57) over the cells of a
    :class:`~mesosteel.sph.neighbours.CellList`, every array in slot order."""
    n = spos.shape[0]
    r2max = radius * radius
    nchunk = _nchunks(n)
    for k in nb.prange(nchunk):
        runs = np.empty((27, 2), np.uint64)  # unsigned slots: no negative-index wraparound in the loads
        prev = -1
        nr = 0
        lo, hi = _chunk(k, nchunk, n)
        for s in range(lo, hi):
            us = np.uint64(s)
            ox = svel[s, 0]
            oy = svel[s, 1]
            oz = svel[s, 2]
            if skind[s] == 0:
                if scell[s] != prev:
                    prev = scell[s]
                    nr = cell_runs(prev, ncell, periodic, start, runs)
                for q in range(nr):
                    for t in range(runs[q, 0], runs[q, 1]):
                        if t == us:
                            continue
                        dx = min_image(spos[s, 0] - spos[t, 0], length[0], periodic[0])
                        dy = min_image(spos[s, 1] - spos[t, 1], length[1], periodic[1])
                        dz = min_image(spos[s, 2] - spos[t, 2], length[2], periodic[2])
                        r2 = dx * dx + dy * dy + dz * dz
                        if r2 >= r2max or (skind[t] == 2 and not wall_friction):
                            continue
                        wij = kernel_w(kcode, np.sqrt(r2), h, dim)
                        tx, ty, tz = _xsph_term(skind[t], wall_friction, xsph_eps, wij, smass[s], srho[s], smass[t],
                                                srho[t], svel[s, 0], svel[s, 1], svel[s, 2], svel[t, 0], svel[t, 1],
                                                svel[t, 2])
                        ox += tx
                        oy += ty
                        oz += tz
            svcont[s, 0] = ox
            svcont[s, 1] = oy
            svcont[s, 2] = oz


# Columns of the pair buffer of :func:`rates`: acceleration (3), dU/dt, the continuity sum
# (dρ/dt / ρ), XSPH correction (3), max |φ|.
NBUF = 9
# most chunks of the pair pass (fewer when the buffers would outgrow the particle arrays)
MAX_PAIR_CHUNKS = 256


@nb.njit(cache=True)
def pair_plan(scell, start, ncell):
    """Chunks of the pair-once pass of :func:`rates` over a
    :class:`~mesosteel.sph.neighbours.CellList`: returns ``(bounds, ext, boff, kmin,
    dmax)``.

    A pair of slots whose cells are at most ``dmax`` apart in linear cell index ("near":
    every pair of a closed box; pairs across a periodic boundary may be "far") is
    evaluated once, by its lower slot, which adds the terms of the higher slot ``t`` to
    the buffer rows of its own chunk. Chunk ``k`` holds slots ``bounds[k]:bounds[k+1]``;
    its buffer covers slots ``bounds[k]:ext[k]`` (every slot a near pair can reach) at
    rows ``boff[k]:boff[k+1]``; the buffers that cover slot ``t`` of chunk ``j`` are
    those of chunks ``kmin[j]..j`` with ``ext[k] > t``. Far pairs are evaluated from both
    sides, each side adding its own terms (the per-particle scheme).

    The chunks depend on the cells only, not on the thread count, and the buffers are
    summed in chunk order: the rates are the same bits for any number of threads. Up to
    :data:`MAX_PAIR_CHUNKS` chunks, halved while the buffers would hold more than 1.5 N
    rows."""
    return pair_plan_of_counts(start, ncell, scell.shape[0])


@nb.njit(cache=True)
def pair_plan_of_counts(start, ncell, n):
    """:func:`pair_plan` from the cell starts alone (the cell of slot ``s`` is the last
    ``c`` with ``start[c] <= s``): a distributed run plans the chunks of the whole particle
    set from the global cell counts, so that every rank cuts the serial chunks."""
    ntot = start.shape[0] - 1
    n1 = ncell[1]
    n2 = ncell[2]
    # linear-index offset of the (+1, +1, +1) neighbour cell (axes with one cell: 0)
    dmax = (1 if ncell[0] > 1 else 0) * n1 * n2 + (1 if n1 > 1 else 0) * n2 + (1 if n2 > 1 else 0)
    nchunk = min(n, MAX_PAIR_CHUNKS)
    while True:
        bounds = np.empty(nchunk + 1, np.int64)
        ext = np.empty(nchunk, np.int64)
        extra = 0
        for k in range(nchunk):
            lo, hi = _chunk(k, nchunk, n)
            bounds[k] = lo
            cell_last = np.searchsorted(start, hi - 1, side="right") - 1
            ext[k] = start[min(cell_last + dmax + 1, ntot)]
            extra += ext[k] - hi
        bounds[nchunk] = n
        if nchunk <= 1 or 2 * extra <= n:
            break
        nchunk //= 2
    boff = np.zeros(nchunk + 1, np.int64)
    kmin = np.empty(nchunk, np.int64)
    k0 = 0
    for k in range(nchunk):
        boff[k + 1] = boff[k] + ext[k] - bounds[k]
        while ext[k0] <= bounds[k]:  # ext is non-decreasing and ext[k] > bounds[k]
            k0 += 1
        kmin[k] = k0
    return bounds, ext, boff, kmin, dmax


# arcp, contract: reciprocals of loop invariants and fused multiply-adds (round-off only;
# inf and NaN keep their meaning), ~10 % faster
@nb.njit(cache=True, parallel=True, fastmath={"arcp", "contract"})
def rates(bounds, ext, boff, kmin, dmax, order, start, scell, ncell, pos, vel, vcont, mass, rho, p_r2, c, T, ftype,
          kind, has_virtual, length, periodic, radius, kcode, h, dim, alpha, beta, gravity, conductivity, lj_d, lj_r0,
          xsph_eps, wall_friction, buf, acc, dudt, drhodt, dvx, phimax):
    """Right-hand sides of the momentum, energy and continuity equations, the XSPH velocity
    correction and max |φ_ij| per particle (for the time step, Eq. 4.56), in one pass over
    the cells of a :class:`~mesosteel.sph.neighbours.CellList` (every pair closer than
    ``radius`` [m], the kernel support). ``vcont`` is the velocity used in the continuity
    equation (the XSPH velocity when XSPH is on, as §4.7 asks; else ``vel``).

    Each pair is evaluated once for both particles (chunks and buffers of
    :func:`pair_plan`: ``bounds, ext, boff, kmin, dmax``; ``buf`` has at least
    ``boff[-1]`` rows of :data:`NBUF`), then the buffers are summed in a fixed order.
    Which particle gets which term:

    - fluid (0): every term, gravity, XSPH, Lennard-Jones from virtual neighbours;
    - fixed (1): energy and continuity terms, no acceleration or XSPH;
    - rigid (3): as fixed, plus the acceleration from its fluid neighbours only (no
      gravity, no XSPH, none from other fixed or rigid particles);
    - virtual (2): nothing (its fluid neighbours get the repulsion, Eq. 4.58, and with
      ``wall_friction`` its zero velocity in their XSPH sum).

    Inputs in slot order (``pos`` = ``CellList.spos``, the others from :func:`gather`;
    ``p_r2`` = P/ρ²; ``has_virtual``: any kind-2 particle); outputs
    ``acc, dudt, drhodt, dvx, phimax`` in particle order."""
    eta2 = 0.01 * h * h
    r2max = radius * radius
    # scalars, not array reads, inside the pair loop
    lx, ly, lz = length[0], length[1], length[2]
    px, py, pz = periodic[0], periodic[1], periodic[2]
    wrap = px or py or pz
    xsph = xsph_eps > 0.0
    friction = wall_friction and xsph
    nchunk = ext.shape[0]
    for k in nb.prange(nchunk):
        lo = bounds[k]
        b0 = boff[k] - lo  # buffer row of slot t: b0 + t
        for row in range(boff[k], boff[k + 1]):
            for col in range(NBUF):
                if xsph or col < 5 or col == 8:  # the XSPH columns only with XSPH
                    buf[row, col] = 0.0
        runs = np.empty((27, 2), np.uint64)  # unsigned slots: no negative-index wraparound in the loads
        prev = -1
        nr = 0
        for s in range(lo, bounds[k + 1]):
            ks = kind[s]
            if ks == 2:
                continue
            us = np.uint64(s)
            cs = scell[s]
            if cs != prev:
                prev = cs
                nr = cell_runs(cs, ncell, periodic, start, runs)
            xi = pos[s, 0]
            yi = pos[s, 1]
            zi = pos[s, 2]
            vxi = vel[s, 0]
            vyi = vel[s, 1]
            vzi = vel[s, 2]
            pi_r2 = p_r2[s]
            rhoi = rho[s]
            ci = c[s]
            Ti = T[s]
            mi = mass[s]
            ki = conductivity[ftype[s]]
            # a non-fluid particle at rest (velocity and continuity velocity 0): its pairs
            # with other such particles add exactly zero but for heat conduction
            still = ks != 0 and vxi == 0.0 and vyi == 0.0 and vzi == 0.0 and vcont[s, 0] == 0.0 \
                and vcont[s, 1] == 0.0 and vcont[s, 2] == 0.0
            ax = 0.0
            ay = 0.0
            az = 0.0
            du = 0.0
            dr = 0.0
            xx = 0.0
            xy = 0.0
            xz = 0.0
            pm = 0.0
            for q in range(nr):
                r0 = runs[q, 0]
                r1 = runs[q, 1]
                allnear = scell[r1 - 1] - cs <= dmax and cs - scell[r0] <= dmax
                # below s only virtual and far neighbours are left (the near ones did this pair)
                tlo = r0 if (has_virtual or not allnear) else max(r0, us + np.uint64(1))
                for t in range(tlo, r1):
                    kt = kind[t]
                    both = t > us
                    if not allnear and both:
                        both = abs(scell[t] - cs) <= dmax
                    if t <= us:
                        if t == us or (kt != 2 and (allnear or abs(scell[t] - cs) <= dmax)):
                            continue
                    dx = xi - pos[t, 0]
                    dy = yi - pos[t, 1]
                    dz = zi - pos[t, 2]
                    if wrap:  # one predictable test per pair in a closed box
                        dx = min_image(dx, lx, px)
                        dy = min_image(dy, ly, py)
                        dz = min_image(dz, lz, pz)
                    r2 = dx * dx + dy * dy + dz * dz
                    if r2 >= r2max:
                        continue
                    r = np.sqrt(r2)
                    if r == 0.0:
                        continue
                    if still and kt != 0 and (ki == 0.0 or conductivity[ftype[t]] == 0.0) \
                            and vel[t, 0] == 0.0 and vel[t, 1] == 0.0 and vel[t, 2] == 0.0 \
                            and vcont[t, 0] == 0.0 and vcont[t, 1] == 0.0 and vcont[t, 2] == 0.0:
                        continue  # two resting walls (any kind but fluid; virtual ones add nothing)
                    if kt == 2:  # virtual neighbour: its terms go to s only
                        if ks == 0:
                            if r < lj_r0:
                                f = lennard_jones_over_r(r2, lj_d, lj_r0)
                                ax += f * dx
                                ay += f * dy
                                az += f * dz
                            if friction:
                                wij = kernel_w(kcode, r, h, dim)
                                tx, ty, tz = _xsph_term(2, True, xsph_eps, wij, mi, rhoi, 0.0, 0.0, vxi, vyi, vzi,
                                                        0.0, 0.0, 0.0)
                                xx += tx
                                xy += ty
                                xz += tz
                        continue
                    vx = vxi - vel[t, 0]
                    vy = vyi - vel[t, 1]
                    vz = vzi - vel[t, 2]
                    pt_r2 = p_r2[t]
                    gx, gy, gz, term, visc, mphi, vdotg, dvcg, irb, heat, wf = pair_terms(
                        kcode, h, dim, eta2, alpha, beta, xsph_eps, r, r2, (dx, dy, dz), (vx, vy, vz),
                        (vcont[s, 0] - vcont[t, 0], vcont[s, 1] - vcont[t, 1], vcont[s, 2] - vcont[t, 2]),
                        (pi_r2, rhoi, ci, Ti, ki), (pt_r2, rho[t], c[t], T[t], conductivity[ftype[t]]))
                    if mphi > pm:
                        pm = mphi
                    mt = mass[t]
                    if ks == 0 or (ks == 3 and kt == 0):
                        ax -= mt * term * gx
                        ay -= mt * term * gy
                        az -= mt * term * gz
                    du += mt * ((pi_r2 + 0.5 * visc) * vdotg + heat)
                    dr += mt * irb * dvcg
                    if ks == 0 and xsph:
                        xx -= mt * wf * vx
                        xy -= mt * wf * vy
                        xz -= mt * wf * vz
                    if both:  # the terms of t: ∇_t W = −∇_s W, v_ts = −v_st
                        rt = b0 + np.int64(t)
                        if kt == 0 or (kt == 3 and ks == 0):
                            buf[rt, 0] += mi * term * gx
                            buf[rt, 1] += mi * term * gy
                            buf[rt, 2] += mi * term * gz
                        buf[rt, 3] += mi * ((pt_r2 + 0.5 * visc) * vdotg - heat)
                        buf[rt, 4] += mi * irb * dvcg
                        if kt == 0 and xsph:
                            buf[rt, 5] += mi * wf * vx
                            buf[rt, 6] += mi * wf * vy
                            buf[rt, 7] += mi * wf * vz
                        if mphi > buf[rt, 8]:
                            buf[rt, 8] = mphi
            rs = b0 + s
            buf[rs, 0] += ax
            buf[rs, 1] += ay
            buf[rs, 2] += az
            buf[rs, 3] += du
            buf[rs, 4] += dr
            if xsph:
                buf[rs, 5] += xx
                buf[rs, 6] += xy
                buf[rs, 7] += xz
            if pm > buf[rs, 8]:
                buf[rs, 8] = pm
    # sum the buffers that cover each slot, in chunk order
    for j in nb.prange(nchunk):
        for t in range(bounds[j], bounds[j + 1]):
            ax = 0.0
            ay = 0.0
            az = 0.0
            du = 0.0
            dr = 0.0
            xx = 0.0
            xy = 0.0
            xz = 0.0
            pm = 0.0
            for k in range(kmin[j], j + 1):
                if t < ext[k]:
                    row = boff[k] + t - bounds[k]
                    ax += buf[row, 0]
                    ay += buf[row, 1]
                    az += buf[row, 2]
                    du += buf[row, 3]
                    dr += buf[row, 4]
                    if xsph:
                        xx += buf[row, 5]
                        xy += buf[row, 6]
                        xz += buf[row, 7]
                    pm = max(pm, buf[row, 8])
            kt = kind[t]
            if kt == 0:
                ax += gravity[0]
                ay += gravity[1]
                az += gravity[2]
            elif kt != 3:  # fixed and virtual
                ax = 0.0
                ay = 0.0
                az = 0.0
            if kt != 0:
                xx = 0.0
                xy = 0.0
                xz = 0.0
            i = order[t]
            acc[i, 0] = ax
            acc[i, 1] = ay
            acc[i, 2] = az
            dudt[i] = du
            drhodt[i] = dr * rho[t] if kt != 2 else 0.0
            dvx[i, 0] = xx
            dvx[i, 1] = xy
            dvx[i, 2] = xz
            phimax[i] = pm


@nb.njit(cache=True, parallel=True)
def xsph_velocity(pos, vel, mass, rho, kind, offsets, idx, length, periodic, kcode, h, dim, xsph_eps,
                  wall_friction, out):
    """XSPH velocity ṽ_i = v_i + ε Σ_j (m_j/ρ̄_ij)(v_j − v_i) W_ij (Eq. 4.57) into ``out``;
    fixed and virtual particles keep v."""
    for i in nb.prange(pos.shape[0]):
        ox = vel[i, 0]
        oy = vel[i, 1]
        oz = vel[i, 2]
        if kind[i] == 0:
            for k in range(offsets[i], offsets[i + 1]):
                j = idx[k]
                if kind[j] == 2 and not wall_friction:
                    continue
                dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
                dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
                dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
                wij = kernel_w(kcode, np.sqrt(dx * dx + dy * dy + dz * dz), h, dim)
                tx, ty, tz = _xsph_term(kind[j], wall_friction, xsph_eps, wij, mass[i], rho[i], mass[j], rho[j],
                                        vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1], vel[j, 2])
                ox += tx
                oy += ty
                oz += tz
        out[i, 0] = ox
        out[i, 1] = oy
        out[i, 2] = oz


@nb.njit(cache=True)
def time_step_limits(h, c, phimax, acc, rho, ftype, kind, cv, conductivity, alpha, beta):
    """The three limits of Eqs 4.55–4.56 (before the safety factors): sound/viscosity
    ``h/(c + 0.6(αc + β max φ))`` and force ``sqrt(h/|f|)`` over moving fluid particles,
    and heat conduction ``ρ c_v h² / K`` over all conducting particles [s]. ``inf`` when
    a limit does not apply."""
    # h/den and sqrt(h/|f|) decrease with den and |f|², and correctly rounded division and
    # square roots keep that order: the minima are those of the largest den and |f|²
    # (the same bits as taking the minimum particle by particle, without a square root
    # or division per particle)
    den_max = 0.0
    a2_max = 0.0
    dt3 = np.inf
    for i in range(c.shape[0]):
        if kind[i] == 2:
            continue
        f = ftype[i]
        k = conductivity[f]
        if k > 0.0:
            dt3 = min(dt3, rho[i] * cv[f] * h * h / k)
        if kind[i] != 0:
            continue
        den = c[i] + 0.6 * (alpha * c[i] + beta * phimax[i])
        if den > den_max:  # (a NaN is skipped, as before)
            den_max = den
        a2 = acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2
        if a2 > a2_max:
            a2_max = a2
    dt1 = h / den_max if den_max > 0.0 else np.inf
    dt2 = np.sqrt(h / np.sqrt(a2_max)) if a2_max > 0.0 else np.inf
    return dt1, dt2, dt3


# --------------------------------------------------------------------------------------
# physical viscosity: the full viscous stress tensor (Eqs 4.11, 4.14, 4.15, 4.17, B.8)


@nb.njit(cache=True, parallel=True)
def velocity_gradient(pos, vel, mass, rho, kind, offsets, idx, length, periodic, kcode, h, dim, grad):
    """Velocity gradient tensor ``grad[i, a, b]`` = ∂v^b/∂x^a at fluid and fixed particles
    [1/s], the tensor form of Eq. 4.20 normalised by ρ_i:
    (∇v)_i = (1/ρ_i) Σ_j m_j ∇_i W_ij ⊗ (v_j − v_i). Virtual neighbours are skipped.

    ρ_i in place of the printed ρ_ij makes the viscous heating (1/ρ_i) σ_i:(∇v)_i the exact
    counterpart of the symmetric momentum term of :func:`viscous_rates`, so that
    Σ m (v²/2 + U) is conserved pair by pair."""
    for i in nb.prange(pos.shape[0]):
        for a in range(3):
            for b in range(3):
                grad[i, a, b] = 0.0
        if kind[i] == 2:
            continue
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            if kind[j] == 2:
                continue
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = mass[j] * kernel_dwdr(kcode, r, h, dim) / r
            g0 = f * dx
            g1 = f * dy
            g2 = f * dz
            for b in range(3):
                dv = vel[j, b] - vel[i, b]
                grad[i, 0, b] += g0 * dv
                grad[i, 1, b] += g1 * dv
                grad[i, 2, b] += g2 * dv
        inv = 1.0 / rho[i]
        for a in range(3):
            for b in range(3):
                grad[i, a, b] *= inv


@nb.njit(cache=True, parallel=True)
def viscous_stress(grad, ftype, kind, viscosity, bulk_viscosity, dim, sigma, phi):
    """Viscous stress σ_i = η[(∇v) + (∇v)ᵀ] + (ζ − 2η/d)(∇·v) I (Eq. 4.15) [Pa] and the
    dissipation φ_i = σ_i:(∇v)_i = 2η (∇v)‾:(∇v)‾ + ζ(∇·v)² (Eqs 4.17, 4.18) [W/m^3], which
    is a sum of squares (never negative) for η, ζ ≥ 0. ``viscosity`` and ``bulk_viscosity``
    are η and ζ per fluid type [Pa s]."""
    for i in nb.prange(grad.shape[0]):
        for a in range(3):
            for b in range(3):
                sigma[i, a, b] = 0.0
        phi[i] = 0.0
        if kind[i] == 2:
            continue
        eta = viscosity[ftype[i]]
        zeta = bulk_viscosity[ftype[i]]
        div = grad[i, 0, 0] + grad[i, 1, 1] + grad[i, 2, 2]
        lam = (zeta - 2.0 * eta / dim) * div
        s = 0.0
        for a in range(3):
            for b in range(3):
                sab = eta * (grad[i, a, b] + grad[i, b, a])
                if a == b:
                    sab += lam
                sigma[i, a, b] = sab
                s += sab * grad[i, a, b]
        phi[i] = s


@nb.njit(cache=True, parallel=True)
def viscous_rates(pos, mass, rho, kind, sigma, phi, offsets, idx, length, periodic, kcode, h, dim, acc, dudt):
    """Add the viscous parts of the momentum and energy equations in place, for fluid
    particles (kind 0):

    - momentum, Eqs 4.11, 4.14 in the symmetric form of Eq. B.8 applied to the stress:
      dv_i/dt += Σ_j m_j (σ_i/ρ_i² + σ_j/ρ_j²)·∇_i W_ij (antisymmetric in i, j: momentum is
      conserved to round-off);
    - internal energy, Eq. 4.13 with the viscous heating of Eq. 4.17: dU_i/dt += φ_i/ρ_i.
    Fixed particles (kind 1) take part with their (zero) velocity: a no-slip wall; rigid-body
    particles (kind 3) with the body's velocity, and their acceleration is summed from the
    fluid neighbours only (the force of the liquid on the body)."""
    for i in nb.prange(pos.shape[0]):
        ki = kind[i]
        if ki != 0 and ki != 3:
            continue
        ri2 = 1.0 / (rho[i] * rho[i])
        ax = 0.0
        ay = 0.0
        az = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            if kind[j] == 2 or (ki == 3 and kind[j] != 0):
                continue
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = mass[j] * kernel_dwdr(kcode, r, h, dim) / r
            gx = f * dx
            gy = f * dy
            gz = f * dz
            rj2 = 1.0 / (rho[j] * rho[j])
            s00 = sigma[i, 0, 0] * ri2 + sigma[j, 0, 0] * rj2
            s01 = sigma[i, 0, 1] * ri2 + sigma[j, 0, 1] * rj2
            s02 = sigma[i, 0, 2] * ri2 + sigma[j, 0, 2] * rj2
            s11 = sigma[i, 1, 1] * ri2 + sigma[j, 1, 1] * rj2
            s12 = sigma[i, 1, 2] * ri2 + sigma[j, 1, 2] * rj2
            s22 = sigma[i, 2, 2] * ri2 + sigma[j, 2, 2] * rj2
            ax += s00 * gx + s01 * gy + s02 * gz
            ay += s01 * gx + s11 * gy + s12 * gz
            az += s02 * gx + s12 * gy + s22 * gz
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az
        if ki == 0:
            dudt[i] += phi[i] / rho[i]


@nb.njit(cache=True, parallel=True)
def entropy_rate(pos, mass, rho, T, phi, ftype, kind, offsets, idx, length, periodic, kcode, h, dim,
                 conductivity, dsdt):
    """Entropy equation, Eq. 4.12: T_i ρ_i dS_i/dt = φ_i + (heat conduction), into ``dsdt``
    [J/(kg K s)], with the conduction term in the same pair form as the energy equation
    (Eq. 4.76). Summed with the masses, the conduction part is
    Σ_pairs m_i m_j K_ij (T_i − T_j)² / (T_i T_j) (−r·∇W)/(ρ_iρ_j(r² + 0.01h²)) ≥ 0 and the
    viscous part Σ m φ/(ρT) ≥ 0: total entropy never decreases. Particles with T ≤ 0 get 0."""
    eta2 = 0.01 * h * h
    for i in nb.prange(pos.shape[0]):
        dsdt[i] = 0.0
        if kind[i] == 2 or T[i] <= 0.0:
            continue
        q = phi[i] / rho[i]
        ki = conductivity[ftype[i]]
        if ki > 0.0:
            for k in range(offsets[i], offsets[i + 1]):
                j = idx[k]
                if kind[j] == 2:
                    continue
                kj = conductivity[ftype[j]]
                if kj <= 0.0:
                    continue
                dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
                dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
                dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
                r2 = dx * dx + dy * dy + dz * dz
                r = np.sqrt(r2)
                if r == 0.0:
                    continue
                f = kernel_dwdr(kcode, r, h, dim) * r   # r·∇W
                kij = 4.0 * ki * kj / (ki + kj)
                q += mass[j] * kij * (T[i] - T[j]) * f / (rho[i] * rho[j] * (r2 + eta2))
        dsdt[i] = q / T[i]


@nb.njit(cache=True, parallel=True)
def cap_speed(vel, kind, vmax):
    """§4.3 step 7: scale the velocity of every fluid particle faster than ``vmax`` [m/s]
    down to ``vmax`` (direction kept). Returns the number of particles capped."""
    n = vel.shape[0]
    hit = np.zeros(n, np.int64)
    v2max = vmax * vmax
    for i in nb.prange(n):
        if kind[i] != 0:
            continue
        v2 = vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2
        if v2 > v2max:
            f = vmax / np.sqrt(v2)
            vel[i, 0] *= f
            vel[i, 1] *= f
            vel[i, 2] *= f
            hit[i] = 1
    return hit.sum()


# --------------------------------------------------------------------------------------
# multiphase: number density, volume-weighted stress divergence, surface tension


@nb.njit(cache=True, parallel=True)
def number_density(pos, mass, kind, offsets, idx, length, periodic, kcode, h, dim, rho):
    """Multiphase density ρ_i = m_i Σ_j W_ij (self term included; Hu & Adams 2006, J. Comput.
    Phys. 213, 844, Eq. 6): the number density does not jump at an interface between
    fluids of different density, so neither does the particle volume V_i = m_i/ρ_i.
    Virtual particles keep theirs."""
    w0 = kernel_w(kcode, 0.0, h, dim)
    for i in nb.prange(pos.shape[0]):
        if kind[i] == 2:
            continue
        s = w0
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            if kind[j] == 2:
                continue
            dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
            dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
            dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
            s += kernel_w(kcode, np.sqrt(dx * dx + dy * dy + dz * dz), h, dim)
        rho[i] = mass[i] * s


@nb.njit(cache=True, parallel=True)
def velocity_gradient_volume(pos, vel, mass, rho, kind, offsets, idx, length, periodic, kcode, h, dim, grad):
    """Velocity gradient for the multiphase (volume) form [1/s]:
    (∇v)_i = V_i Σ_j ∇_i W_ij ⊗ (v_j − v_i), V_i = m_i/ρ_i, the counterpart of
    :func:`volume_stress_rates` that keeps Σ m (v²/2 + U) conserved pair by pair (for equal
    masses it is :func:`velocity_gradient`)."""
    for i in nb.prange(pos.shape[0]):
        for a in range(3):
            for b in range(3):
                grad[i, a, b] = 0.0
        if kind[i] == 2:
            continue
        vi = mass[i] / rho[i]
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            if kind[j] == 2:
                continue
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = vi * kernel_dwdr(kcode, r, h, dim) / r
            for b in range(3):
                dv = vel[j, b] - vel[i, b]
                grad[i, 0, b] += f * dx * dv
                grad[i, 1, b] += f * dy * dv
                grad[i, 2, b] += f * dz * dv


@nb.njit(cache=True, parallel=True)
def colour_gradient(pos, mass, rho, ftype, kind, colour_type, offsets, idx, length, periodic, kcode, h, dim,
                    gradc):
    """Gradient of the colour function c (1 on fluid type ``colour_type``, 0 on the other
    fluids) [1/m]: (∇c)_i = Σ_j V_j (c_j − c_i) ∇_i W_ij over fluid neighbours (fixed and
    virtual particles are skipped, so a wall is not an interface)."""
    for i in nb.prange(pos.shape[0]):
        gradc[i, 0] = 0.0
        gradc[i, 1] = 0.0
        gradc[i, 2] = 0.0
        if kind[i] != 0:
            continue
        ci = 1.0 if ftype[i] == colour_type else 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            if kind[j] != 0:
                continue
            cj = 1.0 if ftype[j] == colour_type else 0.0
            if cj == ci:
                continue
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = mass[j] / rho[j] * (cj - ci) * kernel_dwdr(kcode, r, h, dim) / r
            gradc[i, 0] += f * dx
            gradc[i, 1] += f * dy
            gradc[i, 2] += f * dz


@nb.njit(cache=True, parallel=True)
def add_surface_stress(gradc, kind, sigma_N_m, dim, sigma):
    """Add the capillary stress of Hu & Adams (2006, Eq. 16), Π_i = α |∇c| (I/d − n⊗n)
    with n = ∇c/|∇c| and α the surface tension [N/m], to the stress ``sigma`` [Pa]. Its
    divergence is the continuum surface force σκn δ_s (Brackbill, Kothe & Zemach 1992)
    without computing the curvature κ, and in the pair form it conserves momentum."""
    for i in nb.prange(gradc.shape[0]):
        if kind[i] != 0:
            continue
        g2 = gradc[i, 0] ** 2 + gradc[i, 1] ** 2 + gradc[i, 2] ** 2
        if g2 <= 0.0:
            continue
        g = np.sqrt(g2)
        for a in range(3):
            for b in range(3):
                t = -gradc[i, a] * gradc[i, b] / g
                if a == b and a < dim:
                    t += g / dim
                sigma[i, a, b] += sigma_N_m * t


@nb.njit(cache=True, parallel=True)
def volume_stress_rates(pos, mass, rho, p, kind, sigma, phi, grad, offsets, idx, length, periodic, kcode, h, dim,
                        acc, dudt):
    """Momentum and energy of the multiphase (volume) form, Hu & Adams (2006, Eq. 8) with
    the full stress S = −P I + σ (Eqs 4.14, 4.15, plus any capillary stress in ``sigma``),
    added in place for fluid particles:

    dv_i/dt += (1/m_i) Σ_j (V_i² S_i + V_j² S_j)·∇_i W_ij,
    dU_i/dt += (V_i²/m_i) Σ_j P_i v_ij·∇_i W_ij + φ_i/ρ_i = (−P_i tr(∇v)_i + φ_i)/ρ_i,

    V = m/ρ, ``grad`` from :func:`velocity_gradient_volume`, ``phi`` the viscous
    dissipation only (the work of a capillary stress in ``sigma`` goes into surface
    energy, which is not tracked). The pair force is antisymmetric (momentum to
    round-off) and the pressure and viscous work balance the kinetic energy exactly
    (for equal masses the momentum term is Eq. 4.25/B.8)."""
    for i in nb.prange(pos.shape[0]):
        if kind[i] != 0:
            continue
        vi2 = (mass[i] / rho[i]) ** 2
        ax = 0.0
        ay = 0.0
        az = 0.0
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            if kind[j] == 2:
                continue
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = kernel_dwdr(kcode, r, h, dim) / r
            gx = f * dx
            gy = f * dy
            gz = f * dz
            vj2 = (mass[j] / rho[j]) ** 2
            s00 = vi2 * (sigma[i, 0, 0] - p[i]) + vj2 * (sigma[j, 0, 0] - p[j])
            s11 = vi2 * (sigma[i, 1, 1] - p[i]) + vj2 * (sigma[j, 1, 1] - p[j])
            s22 = vi2 * (sigma[i, 2, 2] - p[i]) + vj2 * (sigma[j, 2, 2] - p[j])
            s01 = vi2 * sigma[i, 0, 1] + vj2 * sigma[j, 0, 1]
            s02 = vi2 * sigma[i, 0, 2] + vj2 * sigma[j, 0, 2]
            s12 = vi2 * sigma[i, 1, 2] + vj2 * sigma[j, 1, 2]
            ax += s00 * gx + s01 * gy + s02 * gz
            ay += s01 * gx + s11 * gy + s12 * gz
            az += s02 * gx + s12 * gy + s22 * gz
        acc[i, 0] += ax / mass[i]
        acc[i, 1] += ay / mass[i]
        acc[i, 2] += az / mass[i]
        dudt[i] += (phi[i] - p[i] * (grad[i, 0, 0] + grad[i, 1, 1] + grad[i, 2, 2])) / rho[i]
