"""Numba kernels of the Fe–C Gibbs energies (scalar, callable from other ``@njit`` code).

Every kernel takes a packed phase vector ``P`` (see :mod:`mesosteel.thermo.database`; get
it from :attr:`mesosteel.thermo.FeC.bcc` / ``.fcc`` / ``.liquid``), the carbon mole fraction
``x`` and the temperature ``T`` [K]. Bases (thesis §2.2, docs/thesis-notes.md §1.1):

* ``gibbs_m``, ``d2gibbs_m``: J per mole of atoms (Fe + C), as a function of x.
* ``mu_c``, ``mu_fe``: J/mol of the component (vacancies have μ = 0).
* ``gibbs_fe``: J per mole of Fe (= formula-unit energy / a).
* ``driving_force_density``: J/m³, ΔG per mole of Fe divided by a molar volume per mole of Fe.

The interstitial model Fe_a(C,Va)_b (Eq. 2.57) is evaluated per formula unit in the site
fraction y = y_C of the interstitial sublattice and converted with Eqs 2.53/2.58–2.63:
x = b·y/(a + b·y), y = (a/b)·u, u = x/(1−x). With G_f(y) per formula unit:
G_m = G_f/(a + b·y), μ_C = G_f′/b, μ_Fe = (G_f − y·G_f′)/a, d²G_m/dx² = a·G_f″/(b²(1−x)³).

Valid for 0 < x < b/(a+b) (interstitial) or 0 < x < 1 (liquid); at x = 0, μ_C = −inf.
Nothing is clipped: callers keep x inside the phase's range.

``fixed_T_coeffs(P, T)`` evaluates the temperature-dependent parts once; the ``*_fixed_T``
kernels then need only x. They are exact (no interpolation): the magnetic term is folded
into the end members when T_C and β do not depend on composition (true for this
assessment) and evaluated in full otherwise.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .database import (BLOCK, I_A, I_AFM, I_B, I_BC, I_BP, I_BVA, I_COEF, I_LB0,
                       I_MC1, I_MC2, I_MINVA, I_MODEL, I_NL, I_NR, I_R, I_TCC, I_TCVA,
                       NTERM)

_JIT = dict(cache=True, nogil=True, error_model="numpy")


# ------------------------------------------------------------------ temperature part
@njit(**_JIT)
def _range_index(P, T):
    nr = int(P[I_NR])
    for r in range(nr - 1):
        if T < P[I_BP + r]:
            return r
    return nr - 1


@njit(**_JIT)
def _basis(T):
    """The SGTE basis at T: (T, T lnT, T², T³, T⁷, 1/T, 1/T², 1/T³, 1/T⁹); 1 is implicit."""
    lnT = math.log(T)
    iT = 1.0 / T
    T2 = T * T
    T3 = T2 * T
    iT2 = iT * iT
    iT3 = iT2 * iT
    return T, T * lnT, T2, T3, T3 * T3 * T, iT, iT2, iT3, iT3 * iT3 * iT3


@njit(**_JIT)
def _dot(P, block, r, B):
    """SGTE polynomial of coefficient block `block`, range r, basis B [J/mol formula unit]."""
    o = I_COEF + block * BLOCK + r * NTERM
    return (P[o] + P[o + 1] * B[0] + P[o + 2] * B[1] + P[o + 3] * B[2] + P[o + 4] * B[3]
            + P[o + 5] * B[4] + P[o + 6] * B[5] + P[o + 7] * B[6] + P[o + 8] * B[7]
            + P[o + 9] * B[8])


@njit(**_JIT)
def _tvals_b(P, T, B):
    """End-member energies and Redlich–Kister coefficients at T, basis B = _basis(T)."""
    r = _range_index(P, T)
    g0 = _dot(P, 0, r, B)
    g1 = _dot(P, 1, r, B)
    nl = int(P[I_NL])
    l0 = _dot(P, 2, r, B) if nl > 0 else 0.0
    l1 = _dot(P, 3, r, B) if nl > 1 else 0.0
    l2 = _dot(P, 4, r, B) if nl > 2 else 0.0
    return g0, g1, l0, l1, l2


@njit(**_JIT)
def _tvals(P, T):
    """End-member energies and Redlich–Kister coefficients at T."""
    return _tvals_b(P, T, _basis(T))


# ------------------------------------------------------------------ magnetic term
@njit(**_JIT)
def _hj_g_c(tau, iA, c1, c2):
    """Hillert–Jarl/Inden g(τ) and its first two derivatives; iA = 1/A, c1 = 79/(140p),
    c2 = (474/497)(1/p − 1) (Hillert & Jarl 1978)."""
    if tau < 1.0:
        t3 = tau * tau * tau
        t9 = t3 * t3 * t3
        t15 = t9 * t3 * t3
        it = 1.0 / tau
        g = 1.0 - (c1 * it + c2 * (t3 / 6.0 + t9 / 135.0 + t15 / 600.0)) * iA
        dg = -(-c1 * it * it + c2 * (t3 / 2.0 + t9 / 15.0 + t15 / 40.0) * it) * iA
        d2g = -(2.0 * c1 * it * it * it
                + c2 * (t3 + 8.0 * t9 / 15.0 + 14.0 * t15 / 40.0) * it * it) * iA
    else:
        it = 1.0 / tau
        i2 = it * it
        i5 = i2 * i2 * it
        i15 = i5 * i5 * i5
        i25 = i15 * i5 * i5
        g = -(i5 / 10.0 + i15 / 315.0 + i25 / 1500.0) * iA
        dg = (i5 / 2.0 + i15 / 21.0 + i25 / 60.0) * iA * it
        d2g = -(3.0 * i5 + 16.0 * i15 / 21.0 + 26.0 * i25 / 60.0) * iA * i2
    return g, dg, d2g


@njit(**_JIT)
def _hj_g(tau, p):
    """Hillert–Jarl/Inden g(τ) with its first two derivatives, structure factor p."""
    A = 518.0 / 1125.0 + (11692.0 / 15975.0) * (1.0 / p - 1.0)
    return _hj_g_c(tau, 1.0 / A, 79.0 / (140.0 * p), (474.0 / 497.0) * (1.0 / p - 1.0))


@njit(**_JIT)
def _magnetic(P, y, T):
    """G_mag per formula unit and its y-derivatives (Hillert–Jarl, T_C and β linear in y)."""
    afm = P[I_AFM]
    tcr = (1.0 - y) * P[I_TCVA] + y * P[I_TCC]
    dtcr = P[I_TCC] - P[I_TCVA]
    br = (1.0 - y) * P[I_BVA] + y * P[I_BC]
    dbr = P[I_BC] - P[I_BVA]
    if tcr == 0.0:
        return 0.0, 0.0, 0.0
    if tcr < 0.0:
        tcr /= afm
        dtcr /= afm
    if br <= 0.0:
        br /= afm
        dbr /= afm
    RT = P[I_R] * T
    tau = T / tcr
    if dtcr == 0.0 and dbr == 0.0:  # composition-independent T_C and beta
        return RT * P[I_LB0] * _hj_g_c(tau, P[I_MINVA], P[I_MC1], P[I_MC2])[0], 0.0, 0.0
    lb = math.log1p(br)
    dtau = -tau * dtcr / tcr
    d2tau = 2.0 * tau * dtcr * dtcr / (tcr * tcr)
    dlb = dbr / (1.0 + br)
    d2lb = -dlb * dlb
    g, dg, d2g = _hj_g_c(tau, P[I_MINVA], P[I_MC1], P[I_MC2])
    m = RT * lb * g
    dm = RT * (dlb * g + lb * dg * dtau)
    d2m = RT * (d2lb * g + 2.0 * dlb * dg * dtau + lb * (d2g * dtau * dtau + dg * d2tau))
    return m, dm, d2m


# ------------------------------------------------------------------ formula-unit energy
@njit(**_JIT)
def _xlogx(y):
    """(y ln y, ln y, 1/y), with the limits (0, −inf, inf) at y = 0 written out so that the
    same code runs under NUMBA_DISABLE_JIT=1 (plain Python raises on log(0) and 1/0)."""
    if y > 0.0:
        ly = math.log(y)
        return y * ly, ly, 1.0 / y
    return 0.0, -math.inf, math.inf


@njit(**_JIT)
def _gf(bRT, g0, g1, l0, l1, l2, y):
    """G_f(y) = (1−y)G0 + yG1 + bRT[y ln y + (1−y)ln(1−y)] + y(1−y)ΣL_k(2y−1)^k, derivatives."""
    yv = 1.0 - y
    s = y - yv
    q = y * yv
    S = l0 + s * (l1 + s * l2)
    dS = l1 + 2.0 * s * l2
    d2S = 2.0 * l2
    e1, ly, iy = _xlogx(y)
    e2, lyv, iyv = _xlogx(yv)
    ent = e1 + e2
    gf = yv * g0 + y * g1 + bRT * ent + q * S
    dgf = g1 - g0 + bRT * (ly - lyv) - s * S + 2.0 * q * dS
    d2gf = bRT * (iy + iyv) - 2.0 * S - 4.0 * s * dS + 4.0 * q * d2S
    return gf, dgf, d2gf


@njit(**_JIT)
def _convert(model, a, b, x, gf, dgf, d2gf):
    """Formula-unit energy in y → (G_m, μ_Fe, μ_C, d²G_m/dx²) per mole of atoms."""
    # at x = 0, y·G_f′ → 0 (y ln y → 0): μ_Fe is the pure-Fe value, not 0·(−inf)
    if model == 1:  # substitutional, y = x
        xdg = x * dgf if x > 0.0 else 0.0
        return gf, gf - xdg, gf + (1.0 - x) * dgf, d2gf
    y = a * x / (b * (1.0 - x))
    ydg = y * dgf if y > 0.0 else 0.0
    om = 1.0 - x
    return gf / (a + b * y), (gf - ydg) / a, dgf / b, a * d2gf / (b * b * om * om * om)


@njit(**_JIT)
def _site_fraction(model, a, b, x):
    if model == 1:
        return x
    return a * x / (b * (1.0 - x))


@njit(**_JIT)
def _x_of_y(model, a, b, y):
    if model == 1:
        return y
    return b * y / (a + b * y)


@njit(**_JIT)
def _g_mu_d2_b(P, x, T, B):
    model = int(P[I_MODEL])
    a = P[I_A]
    b = P[I_B]
    g0, g1, l0, l1, l2 = _tvals_b(P, T, B)
    y = _site_fraction(model, a, b, x)
    gf, dgf, d2gf = _gf(b * P[I_R] * T, g0, g1, l0, l1, l2, y)
    if model == 0:
        m, dm, d2m = _magnetic(P, y, T)
        gf += m
        dgf += dm
        d2gf += d2m
    return _convert(model, a, b, x, gf, dgf, d2gf)


@njit(**_JIT)
def g_mu_d2(P, x, T):
    """(G_m [J/mol atoms], μ_Fe, μ_C [J/mol], d²G_m/dx² [J/mol atoms]) of a solution phase."""
    return _g_mu_d2_b(P, x, T, _basis(T))


@njit(**_JIT)
def g_mu_d2_pair(Pa, Pg, x, T):
    """:func:`g_mu_d2` of two phases at the same (x, T), sharing the temperature basis.

    Returns (G_α, μ_Fe^α, μ_C^α, G″_α, G_γ, μ_Fe^γ, μ_C^γ, G″_γ).
    """
    B = _basis(T)
    ga, mfa, mca, d2a = _g_mu_d2_b(Pa, x, T, B)
    gg, mfg, mcg, d2g = _g_mu_d2_b(Pg, x, T, B)
    return ga, mfa, mca, d2a, gg, mfg, mcg, d2g


@njit(**_JIT)
def gibbs_m(P, x, T):
    """Gibbs energy per mole of atoms [J/mol] of a solution phase (Eqs 2.57, 2.58–2.63)."""
    return g_mu_d2(P, x, T)[0]


@njit(**_JIT)
def gibbs_fe(P, x, T):
    """Gibbs energy per mole of Fe [J/mol Fe]: G_m/(1−x)."""
    return g_mu_d2(P, x, T)[0] / (1.0 - x)


@njit(**_JIT)
def mu_fe(P, x, T):
    """Chemical potential of Fe [J/mol]."""
    return g_mu_d2(P, x, T)[1]


@njit(**_JIT)
def mu_c(P, x, T):
    """Chemical potential of C [J/mol] (= ∂G_m/∂x + μ_Fe)."""
    return g_mu_d2(P, x, T)[2]


@njit(**_JIT)
def d2gibbs_m(P, x, T):
    """Second derivative d²G_m/dx² [J/mol atoms] at constant T."""
    return g_mu_d2(P, x, T)[3]


@njit(**_JIT)
def delta_g(Pa, Pg, x, T):
    """G_α − G_γ per mole of atoms [J/mol] at the same x (negative where α is favoured)."""
    return g_mu_d2(Pa, x, T)[0] - g_mu_d2(Pg, x, T)[0]


@njit(**_JIT)
def driving_force_density(Pa, Pg, x, T, molar_volume):
    """Chemical driving force K = (G_α − G_γ)/V_m [J/m³], Eq. 3.20.

    ΔG is taken per mole of Fe and ``molar_volume`` is in m³ per mole of Fe
    (1.0e-6 reproduces the thesis' numbers, 7.1e-6 is physical; docs/thesis-notes.md §1.4).
    """
    return delta_g(Pa, Pg, x, T) / ((1.0 - x) * molar_volume)


@njit(**_JIT)
def g_stoichiometric(P, T):
    """Gibbs energy per mole of atoms [J/mol] of a stoichiometric phase Fe_a C_b."""
    r = _range_index(P, T)
    return _dot(P, 0, r, _basis(T)) / (P[I_A] + P[I_B])


# ------------------------------------------------------------------ fixed temperature
FIXED_SIZE = 16


@njit(**_JIT)
def fixed_T_coeffs(P, T):
    """Evaluate the temperature-dependent parts of a solution phase once, at T [K].

    Returns a vector Q for the ``*_fixed_T`` kernels (exactly the same numbers as the
    full kernels, to rounding).
    """
    Q = np.zeros(FIXED_SIZE)
    g0, g1, l0, l1, l2 = _tvals(P, T)
    model = int(P[I_MODEL])
    fold = 0.0
    if model == 0 and P[I_TCVA] == P[I_TCC] and P[I_BVA] == P[I_BC]:
        m = _magnetic(P, 0.0, T)[0]  # composition independent: a constant per formula unit
        g0 += m
        g1 += m
        fold = 1.0
    Q[0] = model
    Q[1] = P[I_A]
    Q[2] = P[I_B]
    Q[3] = P[I_B] * P[I_R] * T
    Q[4] = g0
    Q[5] = g1
    Q[6] = l0
    Q[7] = l1
    Q[8] = l2
    Q[9] = fold
    Q[10] = T
    return Q


@njit(**_JIT)
def g_mu_d2_fixed_T(Q, P, x):
    """As :func:`g_mu_d2` with the temperature part from ``Q = fixed_T_coeffs(P, T)``."""
    model = int(Q[0])
    a = Q[1]
    b = Q[2]
    y = _site_fraction(model, a, b, x)
    gf, dgf, d2gf = _gf(Q[3], Q[4], Q[5], Q[6], Q[7], Q[8], y)
    if model == 0 and Q[9] == 0.0:
        m, dm, d2m = _magnetic(P, y, Q[10])
        gf += m
        dgf += dm
        d2gf += d2m
    return _convert(model, a, b, x, gf, dgf, d2gf)


@njit(**_JIT)
def mu_c_fixed_T(Q, P, x):
    """μ_C [J/mol] at the temperature of Q."""
    return g_mu_d2_fixed_T(Q, P, x)[2]


@njit(**_JIT)
def d2gibbs_m_fixed_T(Q, P, x):
    """d²G_m/dx² [J/mol atoms] at the temperature of Q."""
    return g_mu_d2_fixed_T(Q, P, x)[3]


@njit(**_JIT)
def driving_force_density_fixed_T(Qa, Pa, Qg, Pg, x, molar_volume):
    """K [J/m³] (per mole of Fe / molar volume per mole of Fe) at the temperature of Qa, Qg."""
    ga = g_mu_d2_fixed_T(Qa, Pa, x)[0]
    gg = g_mu_d2_fixed_T(Qg, Pg, x)[0]
    return (ga - gg) / ((1.0 - x) * molar_volume)


# ------------------------------------------------------------------ array kernels
@njit(parallel=True, **_JIT)
def _eval_arrays(P, x, T, out):
    """out[k, i] = (G_m, μ_Fe, μ_C, d²G_m/dx²)[k] at (x[i], T[i]); 1-D contiguous inputs."""
    for i in prange(x.shape[0]):
        g, mfe, mc, d2 = g_mu_d2(P, x[i], T[i])
        out[0, i] = g
        out[1, i] = mfe
        out[2, i] = mc
        out[3, i] = d2


@njit(parallel=True, **_JIT)
def _eval_stoich(P, T, out):
    for i in prange(T.shape[0]):
        out[i] = g_stoichiometric(P, T[i])


@njit(parallel=True, **_JIT)
def _nucleation_arrays(Pa, Pg, x, T, dg, xn):
    for i in prange(x.shape[0]):
        d, n = nucleation_driving_force_m(Pa, Pg, x[i], T[i])
        dg[i] = d
        xn[i] = n


# ------------------------------------------------------------------ solvers
@njit(**_JIT)
def _solve_x(P, target, T, mode):
    """x in a convex solution phase with μ_C = target (mode 0) or dG_m/dx = μ_C − μ_Fe =
    target (mode 1). Newton in z = ln y, safeguarded by bisection on [−600, 0)."""
    model = int(P[I_MODEL])
    a = P[I_A]
    b = P[I_B]
    lo = -600.0          # y >= e^-600 ~ 1e-261: far below any physical content, and RT/y stays finite
    hi = -1e-15
    g0, g1, l0, l1, l2 = _tvals(P, T)
    RT = P[I_R] * T
    # ideal-dilute first guess: μ_C ≈ (g1 − g0)/b + RT ln y (interstitial), g1 + RT ln x (liquid)
    guess = (target - (g1 - g0) / b) / RT if model == 0 else (target - g1) / RT
    z = guess if lo < guess < hi else 0.5 * (lo + hi)
    for _ in range(200):
        y = math.exp(z)
        x = _x_of_y(model, a, b, y)
        g, mfe, mc, d2 = g_mu_d2(P, x, T)
        r = (mc - target) if mode == 0 else (mc - mfe - target)
        if r > 0.0:
            hi = z
        else:
            lo = z
        dxdy = 1.0 if model == 1 else a * b / ((a + b * y) ** 2)
        # dμ_C/dx = (1−x) G″, d(dG/dx)/dx = G″; times dx/dz = dx/dy · y
        drdz = ((1.0 - x) * d2 if mode == 0 else d2) * dxdy * y
        if drdz > 0.0:
            znew = z - r / drdz
        else:
            znew = 0.5 * (lo + hi)
        if not (lo < znew < hi):
            znew = 0.5 * (lo + hi)
        if abs(znew - z) < 1e-15 * max(1.0, abs(z)) or hi - lo < 1e-15:
            z = znew
            break
        z = znew
    return _x_of_y(model, a, b, math.exp(z))


@njit(**_JIT)
def x_from_mu_c(P, muc, T):
    """Mole fraction x with μ_C(x, T) = muc [J/mol] in a convex solution phase."""
    return _solve_x(P, muc, T, 0)


@njit(**_JIT)
def nucleation_driving_force_m(Pa, Pg, x, T):
    """Parallel-tangent nucleation driving force of α in γ of composition x.

    Returns (ΔG_m [J per mole of atoms], x_n): x_n has dG_α/dx = dG_γ/dx(x) and
    ΔG_m = μ_Fe^α(x_n) − μ_Fe^γ(x).
    """
    g, mfe, mc, d2 = g_mu_d2(Pg, x, T)
    xn = _solve_x(Pa, mc - mfe, T, 1)
    return g_mu_d2(Pa, xn, T)[1] - mfe, xn


@njit(**_JIT)
def two_phase_residual(P1, P2, x2, T):
    """μ_Fe¹ − μ_Fe² with phase 1 at the μ_C of phase 2 at x2 (zero on a common tangent)."""
    g2, mfe2, mc2, d22 = g_mu_d2(P2, x2, T)
    x1 = x_from_mu_c(P1, mc2, T)
    return g_mu_d2(P1, x1, T)[1] - mfe2
