"""Numba kernels of the solidification model (:mod:`mesosteel.pf.solidification`).

Thermal Karma–Rappel model of PFHub benchmark 3 (grid units: lengths and times are those
of the case; φ = +1 solid, −1 liquid; U the dimensionless temperature (T − T_m)/(L/c_p)):

    τ(n) ∂φ/∂t = [φ − λU(1 − φ²)](1 − φ²) + ∇·J,       J = ∂/∂(∇φ) [½ W(n)² |∇φ|²]
    ∂U/∂t      = D ∇²U + ½ ∂φ/∂t

with W(n) = W0 a(n), τ(n) = τ0 a(n)². ``J`` is the gradient-energy flux; in 2D it is
W²∇φ + |∇φ|² W ∂W/∂(∇φ), i.e. ∇·J = ∇·(W²∇φ) + ∂x(|∇φ|² W ∂W/∂(∂xφ)) + ∂y(|∇φ|² W ∂W/∂(∂yφ)),
the anisotropic terms of Kobayashi (1993) written in conservative form (thesis Eq. 2.36).

Anisotropy: the cubic form a(n) = 1 − 3ε₄ + 4ε₄ (n_x⁴ + n_y⁴ + n_z⁴) (Karma & Rappel,
Phys. Rev. E 57 (1998) 4323, their 3D runs). In 2D (n_z = 0) it is *exactly*
1 + ε₄ cos 4θ, since n_x⁴ + n_y⁴ = ¾ + ¼ cos 4θ, so one kernel serves both. The crystal
axes are turned by θ0 about z: the gradient is rotated into the crystal frame, J is
evaluated there and rotated back.

Closed form of J (with s = |g|², q = Σ g_i⁴ / s², a = 1 − 3ε₄ + 4ε₄ q, g = ∇φ in the
crystal frame): ∂a/∂g_i = 16 ε₄ g_i (g_i²/s − q)/s, hence

    J_i = W0² a g_i [a + 16 ε₄ (g_i²/s − q)].

Discretisation: J is evaluated on the cell faces (normal derivative by the two-point
difference, tangential ones by averaging the central differences of the two cells), and
∇·J by the difference of face fluxes, so ε₄ = 0 gives the 5/7-point Laplacian exactly and
the φ update is in flux form. τ(n) uses the central gradient at the cell centre. The U
update uses the 5/7-point Laplacian; with the same φ increment in both equations
Σ (U − φ/2) is conserved to round-off with no-flux or periodic boundaries.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from numba import prange

#: |∇φ|² below which the direction n is undefined and a(n) is taken as 1 (bulk phases,
#: where ∇·J and the driving force vanish anyway) [1/length²]
GRAD2_TINY = 1e-24


@nb.njit(inline="always")
def _aniso_a(gx, gy, gz, eps4):
    """a(n) for the gradient (gx, gy, gz) already in the crystal frame."""
    s = gx * gx + gy * gy + gz * gz
    if s < GRAD2_TINY:
        return 1.0
    q = (gx * gx * gx * gx + gy * gy * gy * gy + gz * gz * gz * gz) / (s * s)
    return 1.0 - 3.0 * eps4 + 4.0 * eps4 * q


@nb.njit(inline="always")
def _flux(gx, gy, gz, W02, eps4, c0, s0):
    """J = ∂[½ W0² a(n)² |g|²]/∂g for the lab-frame gradient g; (c0, s0) = (cos θ0, sin θ0)."""
    # into the crystal frame (rotate by −θ0 about z)
    hx = c0 * gx + s0 * gy
    hy = -s0 * gx + c0 * gy
    hz = gz
    s = hx * hx + hy * hy + hz * hz
    if s < GRAD2_TINY:
        return W02 * gx, W02 * gy, W02 * gz
    inv_s = 1.0 / s
    nx2 = hx * hx * inv_s
    ny2 = hy * hy * inv_s
    nz2 = hz * hz * inv_s
    q = nx2 * nx2 + ny2 * ny2 + nz2 * nz2
    a = 1.0 - 3.0 * eps4 + 4.0 * eps4 * q
    e16 = 16.0 * eps4
    jx = W02 * a * hx * (a + e16 * (nx2 - q))
    jy = W02 * a * hy * (a + e16 * (ny2 - q))
    jz = W02 * a * hz * (a + e16 * (nz2 - q))
    # back to the lab frame (rotate by +θ0)
    return c0 * jx - s0 * jy, s0 * jx + c0 * jy, jz


@nb.njit(cache=True)
def flux_point(gx, gy, gz, W02, eps4, c0, s0):
    """J at one gradient (for tests and the stability estimate)."""
    return _flux(gx, gy, gz, W02, eps4, c0, s0)


@nb.njit(cache=True)
def aniso_point(gx, gy, gz, eps4, c0, s0):
    """a(n) at one lab-frame gradient (for tests)."""
    return _aniso_a(c0 * gx + s0 * gy, -s0 * gx + c0 * gy, gz, eps4)


@nb.njit(inline="always")
def _div_flux(p, i, j, k, inv_dx, W02, eps4, c0, s0, is3d):
    """∇·J at cell (i, j, k) of padded ``p`` by differences of the six face fluxes."""
    q4 = 0.25 * inv_dx
    c = p[i, j, k]
    # x faces: normal difference, tangential central differences averaged over the 2 cells
    div = 0.0
    for sgn in (1, -1):
        ii = i + sgn
        gx = sgn * (p[ii, j, k] - c) * inv_dx
        gy = ((p[i, j + 1, k] + p[ii, j + 1, k]) - (p[i, j - 1, k] + p[ii, j - 1, k])) * q4
        gz = 0.0
        if is3d:
            gz = ((p[i, j, k + 1] + p[ii, j, k + 1]) - (p[i, j, k - 1] + p[ii, j, k - 1])) * q4
        jx, jy, jz = _flux(gx, gy, gz, W02, eps4, c0, s0)
        div += sgn * jx
    for sgn in (1, -1):
        jj = j + sgn
        gy = sgn * (p[i, jj, k] - c) * inv_dx
        gx = ((p[i + 1, j, k] + p[i + 1, jj, k]) - (p[i - 1, j, k] + p[i - 1, jj, k])) * q4
        gz = 0.0
        if is3d:
            gz = ((p[i, j, k + 1] + p[i, jj, k + 1]) - (p[i, j, k - 1] + p[i, jj, k - 1])) * q4
        jx, jy, jz = _flux(gx, gy, gz, W02, eps4, c0, s0)
        div += sgn * jy
    if is3d:
        for sgn in (1, -1):
            kk = k + sgn
            gz = sgn * (p[i, j, kk] - c) * inv_dx
            gx = ((p[i + 1, j, k] + p[i + 1, j, kk]) - (p[i - 1, j, k] + p[i - 1, j, kk])) * q4
            gy = ((p[i, j + 1, k] + p[i, j + 1, kk]) - (p[i, j - 1, k] + p[i, j - 1, kk])) * q4
            jx, jy, jz = _flux(gx, gy, gz, W02, eps4, c0, s0)
            div += sgn * jz
    return div * inv_dx


@nb.njit(parallel=True, cache=True)
def div_flux_field(p, out, inv_dx, W02, eps4, c0, s0, is3d):
    """out[interior] = ∇·J(∇p) (the kernel's gradient term alone; for tests)."""
    nx = p.shape[0] - 2
    ny = p.shape[1] - 2
    nz = p.shape[2] - 2
    for i in prange(1, nx + 1):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                out[i, j, k] = _div_flux(p, i, j, k, inv_dx, W02, eps4, c0, s0, is3d)


@nb.njit(inline="always")
def _central_a(phi, i, j, k, h, eps4, c0, s0, is3d):
    """The central gradient (gx, gy, gz) of φ at cell (i, j, k) (h = 1/(2Δx)) and a(n) for it
    in the crystal frame."""
    gx = (phi[i + 1, j, k] - phi[i - 1, j, k]) * h
    gy = (phi[i, j + 1, k] - phi[i, j - 1, k]) * h
    gz = 0.0
    if is3d:
        gz = (phi[i, j, k + 1] - phi[i, j, k - 1]) * h
    return gx, gy, gz, _aniso_a(c0 * gx + s0 * gy, -s0 * gx + c0 * gy, gz, eps4)


@nb.njit(inline="always")
def _phi_rhs(phi, i, j, k, u, h, inv_dx, W02, eps4, c0, s0, lam, is3d):
    """([φ − λU(1 − φ²)](1 − φ²) + ∇·J, a(n)²) at cell (i, j, k); a(n) from the central
    gradient in the crystal frame (τ(n) = τ0 a²)."""
    p = phi[i, j, k]
    _gx, _gy, _gz, a = _central_a(phi, i, j, k, h, eps4, c0, s0, is3d)
    one_m = 1.0 - p * p
    rhs = (p - lam * u * one_m) * one_m + _div_flux(phi, i, j, k, inv_dx, W02, eps4, c0, s0, is3d)
    return rhs, a * a


@nb.njit(parallel=True, cache=True)
def solidification_step(phi, U, phi_out, U_out, inv_dx, tau0, W02, eps4, c0, s0, lam, D, dt, is3d,
                        i_lo, i_hi):
    """One explicit Euler step of both equations on x-planes ``i_lo <= i < i_hi`` (padded
    indices; all planes: 1, nx+1). Ghosts of ``phi`` and ``U`` must be filled.

    φ' = φ + dt/τ(n) {[φ − λU(1 − φ²)](1 − φ²) + ∇·J};  U' = U + dt D ∇²U + (φ' − φ)/2.
    """
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    h = 0.5 * inv_dx
    inv_dx2 = inv_dx * inv_dx
    for i in prange(i_lo, i_hi):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                p = phi[i, j, k]
                u = U[i, j, k]
                rhs, a2 = _phi_rhs(phi, i, j, k, u, h, inv_dx, W02, eps4, c0, s0, lam, is3d)
                dphi = dt * rhs / (tau0 * a2)
                lap = (U[i + 1, j, k] + U[i - 1, j, k]) + (U[i, j + 1, k] + U[i, j - 1, k]) - 4.0 * u
                if is3d:
                    lap += (U[i, j, k + 1] + U[i, j, k - 1]) - 2.0 * u
                phi_out[i, j, k] = p + dphi
                U_out[i, j, k] = u + dt * D * lap * inv_dx2 + 0.5 * dphi


@nb.njit(parallel=True, cache=True)
def diagnostics_planes(phi, U, inv_dx, W02, eps4, c0, s0, lam, is3d):
    """Per x-plane sums (multiply by the cell volume): solid ∫(φ+1)/2, enthalpy ∫(U − φ/2),
    and the free energy ∫[½ W(n)²|∇φ|² + f(φ, U)], f = −φ²/2 + φ⁴/4 + λUφ(1 − 2φ²/3 + φ⁴/5),
    with the central gradient at cell centres. Returns an array (nx, 3)."""
    nx = phi.shape[0] - 2
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    h = 0.5 * inv_dx
    out = np.zeros((nx, 3))
    for i in prange(1, nx + 1):
        s_sol = 0.0
        s_h = 0.0
        s_f = 0.0
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                p = phi[i, j, k]
                u = U[i, j, k]
                gx, gy, gz, a = _central_a(phi, i, j, k, h, eps4, c0, s0, is3d)
                g2 = gx * gx + gy * gy + gz * gz
                p2 = p * p
                f = -0.5 * p2 + 0.25 * p2 * p2 + lam * u * p * (1.0 - 2.0 * p2 / 3.0 + p2 * p2 / 5.0)
                s_f += 0.5 * W02 * a * a * g2 + f
                s_sol += 0.5 * (p + 1.0)
                s_h += u - 0.5 * p
        out[i - 1, 0] = s_sol
        out[i - 1, 1] = s_h
        out[i - 1, 2] = s_f
    return out


@nb.njit(parallel=True, cache=True)
def advect_liquid(phi, U, vel, U_out, inv_dx, dt, is3d, i_lo, i_hi):
    """Add the advection of U by the liquid, −dt (1 − φ)/2 v·∇U, to ``U_out`` on x-planes
    ``i_lo <= i < i_hi`` (first-order upwind differences of the old ``U``; ghosts filled).

    ``vel`` is the padded velocity field (3, nx+2, ny+2, nz+2) [grid length/time]; the
    factor (1 − φ)/2, clipped to [0, 1], is the liquid fraction: the solid does not move.
    """
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    for i in prange(i_lo, i_hi):
        for j in range(1, ny + 1):
            for k in range(1, nz + 1):
                lf = min(max(0.5 * (1.0 - phi[i, j, k]), 0.0), 1.0)
                if lf == 0.0:
                    continue
                u = U[i, j, k]
                vx = vel[0, i, j, k]
                vy = vel[1, i, j, k]
                adv = vx * (u - U[i - 1, j, k] if vx > 0.0 else U[i + 1, j, k] - u)
                adv += vy * (u - U[i, j - 1, k] if vy > 0.0 else U[i, j + 1, k] - u)
                if is3d:
                    vz = vel[2, i, j, k]
                    adv += vz * (u - U[i, j, k - 1] if vz > 0.0 else U[i, j, k + 1] - u)
                U_out[i, j, k] -= dt * lf * adv * inv_dx


# --------------------------------------------------------------------------------------
# dilute binary alloy, isothermal (Karma, PRL 87 (2001) 115701; Echebarria, Folch, Karma &
# Plapp, PRE 70 (2004) 061604), grid units, φ = +1 solid, k the partition coefficient:
#
#   τ(n) [1 + (1 − k)U] ∂φ/∂t = [φ − λU(1 − φ²)](1 − φ²) + ∇·J
#   B(φ) ∂U/∂t = ∇·(D q(φ) ∇U − j_at) + ½ [1 + (1 − k)U] ∂φ/∂t
#
# with B(φ) = (1 + k − (1 − k)φ)/2, q(φ) = (1 − φ)/2 (no diffusion in the solid) and the
# anti-trapping current j_at = −(W0/(2√2)) [1 + (1 − k)U] ∂φ/∂t ∇φ/|∇φ|. U is the solute
# supersaturation variable: c/c_l⁰ = B(φ) [1 + (1 − k)U] (c_l⁰ the liquidus composition),
# U = 0 at a flat interface in equilibrium, U = −Ω far in a melt of supersaturation Ω.

A_TRAP = 1.0 / (2.0 * np.sqrt(2.0))


@nb.njit(parallel=True, cache=True)
def alloy_phi_step(phi, U, phi_out, inv_dx, tau0, W02, eps4, c0, s0, lam, k, dt, is3d, i_lo, i_hi):
    """φ' = φ + dt {[φ − λU(1 − φ²)](1 − φ²) + ∇·J} / (τ(n)[1 + (1 − k)U]) on x-planes
    ``i_lo <= i < i_hi`` (ghosts of φ, U filled)."""
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    h = 0.5 * inv_dx
    for i in prange(i_lo, i_hi):
        for j in range(1, ny + 1):
            for kk in range(1, nz + 1):
                u = U[i, j, kk]
                rhs, a2 = _phi_rhs(phi, i, j, kk, u, h, inv_dx, W02, eps4, c0, s0, lam, is3d)
                phi_out[i, j, kk] = phi[i, j, kk] + dt * rhs / (tau0 * a2 * (1.0 + (1.0 - k) * u))


@nb.njit(inline="always")
def _alloy_face(phi, dphi, U, i, j, kk, di, dj, dk, inv_dx, D, W0, k, inv_dt, is3d):
    """(D q ∇U − j_at)·n on the face between (i, j, kk) and its neighbour (di, dj, dk)
    (one of the three is ±1), n the outward normal."""
    i2, j2, k2 = i + di, j + dj, kk + dk
    q4 = 0.25 * inv_dx
    pf = 0.5 * (phi[i, j, kk] + phi[i2, j2, k2])
    q = min(max(0.5 * (1.0 - pf), 0.0), 1.0)
    # derivatives along the outward normal n (towards the neighbour); ∇φ on the face: the
    # normal component by the two-point difference, the tangential ones averaged
    dUn = (U[i2, j2, k2] - U[i, j, kk]) * inv_dx
    gn = (phi[i2, j2, k2] - phi[i, j, kk]) * inv_dx
    if di != 0:
        gt1 = ((phi[i, j + 1, kk] + phi[i2, j + 1, kk]) - (phi[i, j - 1, kk] + phi[i2, j - 1, kk])) * q4
        gt2 = ((phi[i, j, kk + 1] + phi[i2, j, kk + 1]) - (phi[i, j, kk - 1] + phi[i2, j, kk - 1])) * q4 if is3d else 0.0
    elif dj != 0:
        gt1 = ((phi[i + 1, j, kk] + phi[i + 1, j2, kk]) - (phi[i - 1, j, kk] + phi[i - 1, j2, kk])) * q4
        gt2 = ((phi[i, j, kk + 1] + phi[i, j2, kk + 1]) - (phi[i, j, kk - 1] + phi[i, j2, kk - 1])) * q4 if is3d else 0.0
    else:
        gt1 = ((phi[i + 1, j, kk] + phi[i + 1, j, k2]) - (phi[i - 1, j, kk] + phi[i - 1, j, k2])) * q4
        gt2 = ((phi[i, j + 1, kk] + phi[i, j + 1, k2]) - (phi[i, j - 1, kk] + phi[i, j - 1, k2])) * q4
    g2 = gn * gn + gt1 * gt1 + gt2 * gt2
    f = D * q * dUn
    if g2 > GRAD2_TINY:
        dtp = 0.5 * (dphi[i, j, kk] + dphi[i2, j2, k2]) * inv_dt
        cu = 1.0 + (1.0 - k) * 0.5 * (U[i, j, kk] + U[i2, j2, k2])
        f += A_TRAP * W0 * cu * dtp * gn / np.sqrt(g2)
    return f


@nb.njit(parallel=True, cache=True)
def alloy_U_step(phi, phi_new, U, U_out, inv_dx, D, W0, k, dt, is3d, i_lo, i_hi):
    """U' = U + dt {∇·(D q ∇U − j_at) + ½[1 + (1 − k)U] ∂φ/∂t} / B(φ) on x-planes
    ``i_lo <= i < i_hi``; ∂φ/∂t = (φ' − φ)/dt. Ghosts of φ, φ' and U filled."""
    nx = phi.shape[0] - 2
    ny = phi.shape[1] - 2
    nz = phi.shape[2] - 2
    inv_dt = 1.0 / dt
    dphi = phi_new - phi
    for i in prange(i_lo, i_hi):
        for j in range(1, ny + 1):
            for kk in range(1, nz + 1):
                div = (_alloy_face(phi, dphi, U, i, j, kk, 1, 0, 0, inv_dx, D, W0, k, inv_dt, is3d)
                       + _alloy_face(phi, dphi, U, i, j, kk, -1, 0, 0, inv_dx, D, W0, k, inv_dt, is3d)
                       + _alloy_face(phi, dphi, U, i, j, kk, 0, 1, 0, inv_dx, D, W0, k, inv_dt, is3d)
                       + _alloy_face(phi, dphi, U, i, j, kk, 0, -1, 0, inv_dx, D, W0, k, inv_dt, is3d))
                if is3d:
                    div += (_alloy_face(phi, dphi, U, i, j, kk, 0, 0, 1, inv_dx, D, W0, k, inv_dt, is3d)
                            + _alloy_face(phi, dphi, U, i, j, kk, 0, 0, -1, inv_dx, D, W0, k, inv_dt, is3d))
                p = phi[i, j, kk]
                u = U[i, j, kk]
                B = 0.5 * (1.0 + k - (1.0 - k) * p)
                src = 0.5 * (1.0 + (1.0 - k) * u) * dphi[i, j, kk] * inv_dt
                U_out[i, j, kk] = u + dt * (div * inv_dx + src) / B
    return nx
