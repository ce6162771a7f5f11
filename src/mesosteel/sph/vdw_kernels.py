"""Numba pair loops of the van der Waals SPH fluid (thesis §4.10.4, §4.11, App. G).

Reduced units throughout (the thesis' ā, b̄, k̄ = k_B/m; lattice spacing of order 1): no
quantity here carries an SI unit. One neighbour list of the long (cohesive) support
serves both ranges: short-range terms use W(r, h) (zero beyond its support), the
cohesive terms W(r, H). Every loop is over particles i (``prange``) and their
neighbours j; ∇W = ∇_i W(r_ij), r_ij = r_i − r_j, v_ij = v_i − v_j. Kernel codes and
functions come from :mod:`.kernels`, the periodic minimum image from :mod:`.neighbours`.

Equations (per pair type t_i, t_j: ā_ij = a_pair[t_i, t_j], b̄_ij = b_pair[t_i, t_j]):

- summation density, App. G Eq. 14: ρ_i = Σ_j m_j W_ij(h) (self term included);
- cohesive density ρ^a_i = Σ_j ā_ij m_j W_ij(H) (self term included), the long-range
  counterpart of ā ρ in U = (d/2)k̄T − āρ (Eqs 4.72, G 12 with the cohesion over H);
- mixed co-volume b̄_i = Σ_j b̄_ij m_j W_ij(h) / ρ_i (= b̄ for one fluid);
- repulsive pressure P_i = ρ_i k̄_i T_i / (1 − ρ_i b̄_i) (Eq. 4.71 without −āρ², which acts
  over H through Eqs 4.73/G 26);
- velocity gradient (tensor form of Eq. G 18, normalised by ρ_i, see vdw-decisions),
  viscous stress Eq. G 7 and dissipation φ_i = σ_i:(∇v)_i = 2η (∇v‾):(∇v‾) + ζ(∇·v)²
  (Eqs G 8, G 9) ≥ 0, or the pair form of Eq. G 25 (:func:`pairwise_dissipation`);
- momentum, Eqs G 23 and G 26:
  dv_i/dt = Σ_j m_j [−(P_i/ρ_i² + P_j/ρ_j² + Π_ij) I + σ_i/ρ_i² + σ_j/ρ_j²]·∇W(h)
            + 2 Σ_j ā_ij m_j ∇W(H);
- internal energy, Eqs G 24, G 27, G 29:
  dU_i/dt = (P_i/ρ_i²) Σ_j m_j ṽ_ij·∇W(h) + φ_i/ρ_i + ½ Σ_j m_j Π_ij v_ij·∇W(h)
            + Σ_j ā_ij m_j (ṽ_j − ṽ_i)·∇W(H) − (∇·q)_i/ρ_i,
  −(∇·q)_i/ρ_i = 2K Σ_j m_j (T_j − T_i)(−r_ij·∇W(h)) / (ρ_iρ_j(r² + 0.01h²))  (Eq. G 29,
  with the sign that makes heat flow from hot to cold; ṽ = v + XSPH correction, Eq. G 30,
  the velocity the particles move with);
- entropy, Eq. G 4 per particle: T_i dS_i/dt = m_i (φ_i/ρ_i + ½ Σ_j m_j Π_ij v_ij·∇W
  − (∇·q)_i/ρ_i), and the same total written as a sum of non-negative pair terms
  (production): m_i(φ_i/ρ_i + AV heating)/T_i + Σ_j K m_i m_j (T_j − T_i)²/(T_iT_j)
  (−r·∇W)/(ρ_iρ_j(r² + 0.01h²)) — every term ≥ 0, so the total never decreases, even in
  floating point.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .kernels import kernel_dwdr, kernel_w
from .neighbours import min_image, pair_separation


@nb.njit(cache=True, parallel=True)
def partition_short(pos, offsets, idx, length, periodic, r_short, nshort):
    """Reorder each particle's neighbours so that those closer than ``r_short`` come
    first, and store how many there are in ``nshort``: the short-range loops then visit
    ``idx[offsets[i]:offsets[i] + nshort[i]]`` only. Done when the list is built, with
    ``r_short`` = short support + skin, so it stays valid as long as the list does."""
    r2s = r_short * r_short
    for i in nb.prange(pos.shape[0]):
        a = offsets[i]
        b = offsets[i + 1] - 1
        while a <= b:
            j = idx[a]
            dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
            dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
            dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
            if dx * dx + dy * dy + dz * dz < r2s:
                a += 1
            else:
                idx[a] = idx[b]
                idx[b] = j
                b -= 1
        nshort[i] = a - offsets[i]


@nb.njit(cache=True, parallel=True)
def densities(pos, mass, ftype, offsets, nshort, idx, length, periodic, kcode, h, H, dim, a_pair, b_pair,
              rho, rho_a, bbar, rho_ah):
    """Summation density ρ (kernel h), cohesive density ρ^a (kernel H, weighted by ā_ij),
    mixed co-volume b̄ and the cohesive density over the short kernel
    ρ^a_h = Σ_j ā_ij m_j W_ij(h) (= āρ for one fluid; used when the cohesion is also kept
    in the short-range pressure) of every particle, in place."""
    w0h = kernel_w(kcode, 0.0, h, dim)
    w0H = kernel_w(kcode, 0.0, H, dim)
    for i in nb.prange(pos.shape[0]):
        ti = ftype[i]
        r_s = mass[i] * w0h
        b_s = b_pair[ti, ti] * mass[i] * w0h
        ah_s = a_pair[ti, ti] * mass[i] * w0h
        a_s = a_pair[ti, ti] * mass[i] * w0H
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            tj = ftype[j]
            a_s += a_pair[ti, tj] * mass[j] * kernel_w(kcode, r, H, dim)
            if k < offsets[i] + nshort[i]:
                w = mass[j] * kernel_w(kcode, r, h, dim)
                r_s += w
                b_s += b_pair[ti, tj] * w
                ah_s += a_pair[ti, tj] * w
        rho[i] = r_s
        rho_a[i] = a_s
        bbar[i] = b_s / r_s
        rho_ah[i] = ah_s


@nb.njit(cache=True, parallel=True)
def equation_of_state(rho, rho_a, bbar, u, ftype, k_fluid, dim, T, P, c):
    """Temperature from the internal energy, T = 2(U + ρ^a)/(d k̄) (Eq. 4.72 with the
    cohesion over H), repulsive pressure P = ρk̄T/(1 − ρb̄) and the sound speed of the
    repulsive part c = sqrt(γ k̄ T)/(1 − ρb̄), γ = 1 + 2/d, in place. Returns the first
    particle with ρb̄ ≥ 1 (or −1) and the first with T ≤ 0 (or −1); their P and c are
    left as NaN."""
    n = rho.shape[0]
    gam = 1.0 + 2.0 / dim
    bad_b = np.full(n, n, np.int64)
    bad_t = np.full(n, n, np.int64)
    for i in nb.prange(n):
        k = k_fluid[ftype[i]]
        t = 2.0 * (u[i] + rho_a[i]) / (dim * k)
        T[i] = t
        free = 1.0 - rho[i] * bbar[i]
        if free <= 0.0:
            bad_b[i] = i
        if not t > 0.0:
            bad_t[i] = i
        if free <= 0.0 or not t > 0.0:
            P[i] = np.nan
            c[i] = np.nan
            continue
        P[i] = rho[i] * k * t / free
        c[i] = np.sqrt(gam * k * t) / free
    ib = bad_b.min()
    it = bad_t.min()
    return (ib if ib < n else -1), (it if it < n else -1)


@nb.njit(cache=True, parallel=True)
def velocity_gradient_stress(pos, vel, mass, rho, offsets, nshort, idx, length, periodic, kcode, h, dim, eta, zeta,
                             sigma, phi):
    """Viscous stress σ_i = η[(∇v) + (∇v)ᵀ] + (ζ − 2η/d)(∇·v) I (Eq. G 7) and dissipation
    φ_i = σ_i:(∇v)_i (Eqs G 8, G 9) from (∇v)_i = (1/ρ_i) Σ_j m_j ∇W ⊗ (v_j − v_i), in
    place (``sigma`` is (N, 3, 3), entry [a, b] = σ_ab)."""
    for i in nb.prange(pos.shape[0]):
        g = np.zeros((3, 3))
        for k in range(offsets[i], offsets[i] + nshort[i]):
            j = idx[k]
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = mass[j] * kernel_dwdr(kcode, r, h, dim) / r
            if f == 0.0:
                continue
            for b in range(3):
                dv = vel[j, b] - vel[i, b]
                g[0, b] += f * dx * dv
                g[1, b] += f * dy * dv
                g[2, b] += f * dz * dv
        inv = 1.0 / rho[i]
        div = (g[0, 0] + g[1, 1] + g[2, 2]) * inv
        lam = (zeta - 2.0 * eta / dim) * div
        s = 0.0
        for a in range(3):
            for b in range(3):
                sab = eta * (g[a, b] + g[b, a]) * inv
                if a == b:
                    sab += lam
                sigma[i, a, b] = sab
                s += sab * g[a, b] * inv
        phi[i] = s


@nb.njit(cache=True, parallel=True)
def pairwise_dissipation(pos, vel, mass, rho, offsets, nshort, idx, length, periodic, kcode, h, dim, eta, zeta, phi):
    """The viscous heating per unit volume in the pair form of App. G Eq. 25 (``vdw.dissipation
    = "pairwise"``), in place of σ:∇v:

        φ_i = Σ_j (m_j/ρ_j) (r_ij·∇W/r²) [(ζ/2 − 5η/6) v_ij² − (5/2)(ζ + η/3)(r̂_ij·v_ij)²]

    (Eq. G 25 divided by the particle volume m_i/ρ_i; the printed second sum lacks the 1/r²
    that makes its dimension that of the first, docs/thesis-notes.md). r_ij·∇W/r² =
    (dW/dr)/r ≤ 0, so φ_i ≥ 0 while ζ ≤ 5η/3; for a kernel with dW/dr ≠ 0 at r = 0 (the
    hyperbolic spline) the pair term grows as 1/r when two particles approach."""
    c1 = 0.5 * zeta - 5.0 * eta / 6.0
    c2 = -2.5 * (zeta + eta / 3.0)
    for i in nb.prange(pos.shape[0]):
        s = 0.0
        for k in range(offsets[i], offsets[i] + nshort[i]):
            j = idx[k]
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = kernel_dwdr(kcode, r, h, dim) / r
            if f == 0.0:
                continue
            vx = vel[i, 0] - vel[j, 0]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            vr = (vx * dx + vy * dy + vz * dz) / r
            s += mass[j] / rho[j] * f * (c1 * (vx * vx + vy * vy + vz * vz) + c2 * vr * vr)
        phi[i] = s


@nb.njit(cache=True, parallel=True)
def xsph_correction(pos, vel, mass, rho, offsets, nshort, idx, length, periodic, kcode, h, dim, eps, dvx):
    """XSPH correction δv_i = ε Σ_j (m_j/ρ̄_ij)(v_j − v_i) W_ij(h), ρ̄_ij = (ρ_i + ρ_j)/2
    (Eq. G 30), in place; dr_i/dt = v_i + δv_i."""
    for i in nb.prange(pos.shape[0]):
        ox = 0.0
        oy = 0.0
        oz = 0.0
        if eps > 0.0:
            for k in range(offsets[i], offsets[i] + nshort[i]):
                j = idx[k]
                dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
                dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
                dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
                w = kernel_w(kcode, np.sqrt(dx * dx + dy * dy + dz * dz), h, dim)
                if w == 0.0:
                    continue
                fac = eps * mass[j] / (0.5 * (rho[i] + rho[j])) * w
                ox += fac * (vel[j, 0] - vel[i, 0])
                oy += fac * (vel[j, 1] - vel[i, 1])
                oz += fac * (vel[j, 2] - vel[i, 2])
        dvx[i, 0] = ox
        dvx[i, 1] = oy
        dvx[i, 2] = oz


@nb.njit(cache=True, parallel=True)
def heat_flux(pos, mass, rho, T, offsets, nshort, idx, length, periodic, kcode, h, dim, conductivity, q):
    """Heat flux q_i = −K (∇T)_i with (∇T)_i = Σ_j (m_j/ρ̄_ij)(T_j − T_i) ∇W_ij(h),
    ρ̄_ij = (ρ_i + ρ_j)/2 (App. G Eqs 10, 19), in place: the first step of the two-step
    conduction of Eq. 4.75 (the divergence is taken in ``rates``)."""
    for i in nb.prange(pos.shape[0]):
        gx = 0.0
        gy = 0.0
        gz = 0.0
        for k in range(offsets[i], offsets[i] + nshort[i]):
            j = idx[k]
            dx, dy, dz, r = pair_separation(pos, i, j, length, periodic)
            if r == 0.0:
                continue
            f = mass[j] / (0.5 * (rho[i] + rho[j])) * (T[j] - T[i]) * kernel_dwdr(kcode, r, h, dim) / r
            gx += f * dx
            gy += f * dy
            gz += f * dz
        q[i, 0] = -conductivity * gx
        q[i, 1] = -conductivity * gy
        q[i, 2] = -conductivity * gz


@nb.njit(cache=True, parallel=True)
def rates(pos, vel, vmove, mass, rho, P, Pw, c, T, sigma, phi, ftype, offsets, nshort, idx, length, periodic, kcode, h, H,
          dim, a_pair, alpha, beta, conductivity, softening, two_step, q, force, acc, dudt, dsdt, dsprod, phimax):
    """Momentum, energy and entropy rates (module docstring) in place. ``vmove`` is the
    velocity the particles move with (v + XSPH correction), used in the reversible work
    terms; ``force`` an external acceleration per particle (the shear ramp), added to
    ``acc``. ``phimax`` gets max |φ_ij| of the artificial viscosity (for the time step).
    ``P`` is the pressure of the short-range momentum terms and ``Pw`` that of the work
    term (P_i/ρ_i²) Σ_j m_j ṽ_ij·∇W(h): the repulsive one, or the full vdW pressure where
    the cohesion is counted there too (``cohesion.double_count``). With ``two_step`` the conduction is
    Eq. 4.75: −(∇·q)_i/ρ_i = −Σ_j m_j (q_i/ρ_i² + q_j/ρ_j²)·∇W(h) from the flux ``q`` of
    :func:`heat_flux` (energy-conserving pairwise, but with no non-negative pair form: its
    entropy production is m_i(−∇·q/ρ)_i/T_i and may be negative at a particle); else Eq. G 29
    with r² + ``softening``·h² in its denominator (0.01 in Eq. G 29)."""
    eta2 = 0.01 * h * h
    soft2 = softening * h * h
    for i in nb.prange(pos.shape[0]):
        ti = ftype[i]
        ax = 0.0
        ay = 0.0
        az = 0.0
        work = 0.0      # Σ m_j ṽ_ij·∇W(h)
        coh = 0.0       # Σ ā_ij m_j (ṽ_j − ṽ_i)·∇W(H)
        heat_av = 0.0   # ½ Σ m_j Π_ij v_ij·∇W(h)
        heat_q = 0.0    # −(∇·q)_i/ρ_i
        prod_q = 0.0    # non-negative pair form of the conduction entropy
        pm = 0.0
        pri = P[i] / (rho[i] * rho[i])
        pwi = Pw[i] / (rho[i] * rho[i])
        ri2 = 1.0 / (rho[i] * rho[i])
        for k in range(offsets[i], offsets[i + 1]):
            j = idx[k]
            dx = min_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
            dy = min_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
            dz = min_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
            r2 = dx * dx + dy * dy + dz * dz
            r = np.sqrt(r2)
            if r == 0.0:
                continue
            mj = mass[j]
            # long range: cohesion over H (Eqs G 26, G 27)
            aij = a_pair[ti, ftype[j]]
            if aij != 0.0:
                fH = kernel_dwdr(kcode, r, H, dim) / r
                if fH != 0.0:
                    ax += 2.0 * aij * mj * fH * dx
                    ay += 2.0 * aij * mj * fH * dy
                    az += 2.0 * aij * mj * fH * dz
                    coh -= aij * mj * fH * ((vmove[i, 0] - vmove[j, 0]) * dx + (vmove[i, 1] - vmove[j, 1]) * dy
                                            + (vmove[i, 2] - vmove[j, 2]) * dz)
            # short range (kernel h)
            if k >= offsets[i] + nshort[i]:
                continue
            f = kernel_dwdr(kcode, r, h, dim) / r
            if f == 0.0:
                continue
            gx = f * dx
            gy = f * dy
            gz = f * dz
            vx = vel[i, 0] - vel[j, 0]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            vdotr = vx * dx + vy * dy + vz * dz
            visc = 0.0
            if vdotr < 0.0 and (alpha > 0.0 or beta > 0.0):
                ph = h * vdotr / (r2 + eta2)
                visc = (-alpha * 0.5 * (c[i] + c[j]) * ph + beta * ph * ph) / (0.5 * (rho[i] + rho[j]))
                if -ph > pm:
                    pm = -ph
            rj2 = 1.0 / (rho[j] * rho[j])
            iso = pri + P[j] * rj2 + visc
            s00 = sigma[i, 0, 0] * ri2 + sigma[j, 0, 0] * rj2 - iso
            s11 = sigma[i, 1, 1] * ri2 + sigma[j, 1, 1] * rj2 - iso
            s22 = sigma[i, 2, 2] * ri2 + sigma[j, 2, 2] * rj2 - iso
            s01 = sigma[i, 0, 1] * ri2 + sigma[j, 0, 1] * rj2
            s02 = sigma[i, 0, 2] * ri2 + sigma[j, 0, 2] * rj2
            s12 = sigma[i, 1, 2] * ri2 + sigma[j, 1, 2] * rj2
            ax += mj * (s00 * gx + s01 * gy + s02 * gz)
            ay += mj * (s01 * gx + s11 * gy + s12 * gz)
            az += mj * (s02 * gx + s12 * gy + s22 * gz)
            work += mj * ((vmove[i, 0] - vmove[j, 0]) * gx + (vmove[i, 1] - vmove[j, 1]) * gy
                          + (vmove[i, 2] - vmove[j, 2]) * gz)
            heat_av += 0.5 * mj * visc * (vx * gx + vy * gy + vz * gz)
            if conductivity > 0.0 and two_step:
                heat_q -= mj * ((q[i, 0] * ri2 + q[j, 0] * rj2) * gx + (q[i, 1] * ri2 + q[j, 1] * rj2) * gy
                                + (q[i, 2] * ri2 + q[j, 2] * rj2) * gz)
            elif conductivity > 0.0:
                gq = -(dx * gx + dy * gy + dz * gz) / (rho[i] * rho[j] * (r2 + soft2))  # ≥ 0
                dT = T[j] - T[i]
                heat_q += 2.0 * conductivity * mj * dT * gq
                prod_q += conductivity * mass[i] * mj * dT * dT / (T[i] * T[j]) * gq
        acc[i, 0] = ax + force[i, 0]
        acc[i, 1] = ay + force[i, 1]
        acc[i, 2] = az + force[i, 2]
        irr = phi[i] / rho[i] + heat_av
        dudt[i] = pwi * work + coh + irr + heat_q
        dsdt[i] = mass[i] * (irr + heat_q) / T[i]
        if two_step:
            prod_q = mass[i] * heat_q / T[i]
        dsprod[i] = mass[i] * irr / T[i] + prod_q
        phimax[i] = pm


@nb.njit(cache=True, parallel=True)
def interpolate_grid(points, pos, mass, rho, T, P, length, periodic, kcode, h, dim, out):
    """Kernel interpolation (Eq. G 13, unnormalised, as the thesis plots it) of density,
    temperature and pressure at ``points`` (M, 3): out[:, 0] = Σ m_j W, out[:, 1] =
    Σ (m_j/ρ_j) T_j W, out[:, 2] = Σ (m_j/ρ_j) P_j W, out[:, 3] = Σ (m_j/ρ_j) W (the
    Shepard sum, 1 inside the fluid). Brute force over particles (for end-of-run tables)."""
    for p in nb.prange(points.shape[0]):
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        s3 = 0.0
        for j in range(pos.shape[0]):
            dx = min_image(points[p, 0] - pos[j, 0], length[0], periodic[0])
            dy = min_image(points[p, 1] - pos[j, 1], length[1], periodic[1])
            dz = min_image(points[p, 2] - pos[j, 2], length[2], periodic[2])
            w = kernel_w(kcode, np.sqrt(dx * dx + dy * dy + dz * dz), h, dim)
            if w == 0.0:
                continue
            v = mass[j] / rho[j] * w
            s0 += mass[j] * w
            s1 += v * T[j]
            s2 += v * P[j]
            s3 += v
        out[p, 0] = s0
        out[p, 1] = s1
        out[p, 2] = s2
        out[p, 3] = s3
