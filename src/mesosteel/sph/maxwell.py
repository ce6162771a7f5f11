"""Liquid–vapour coexistence of the van der Waals fluid: spinodals, critical point and the
Maxwell equal-area construction (thesis §4.10.4, Eq. 4.71; App. G Eq. 11).

Reduced units, as in the thesis: ā, b̄ and k̄ = k_B/m are per unit particle mass, densities
are mass per unit area (2D) or volume, and the equation of state is

    P(ρ, T) = ρ k̄ T / (1 − ρ b̄) − ā ρ²                                      (Eq. 4.71)

The critical point is T_c = 8ā/(27 b̄ k̄), ρ_c = 1/(3 b̄), P_c = ā/(27 b̄²). Below T_c the
coexisting vapour (ρ_v) and liquid (ρ_l) densities have equal pressure and equal chemical
potential (Gibbs energy per unit mass)

    μ(ρ, T) = k̄ T [ln(ρ / (1 − ρ b̄)) + 1/(1 − ρ b̄)] − 2 ā ρ   (+ a function of T only),

which is the same as Maxwell's equal areas under P(1/ρ) between the two roots. The
construction here solves μ_l = μ_v along the isobar by bracketing (scipy ``brentq``);
the tests check it against the equal-area integral and the analytic critical point.
These relations do not depend on the dimension (the d in U = (d/2)k̄T − āρ only enters
the caloric equation).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq


def pressure(rho, T, a: float, b: float, k: float = 1.0):
    """vdW pressure P(ρ, T), Eq. 4.71 [reduced units]."""
    rho = np.asarray(rho, dtype=float)
    return rho * k * T / (1.0 - rho * b) - a * rho * rho


def chemical_potential(rho, T, a: float, b: float, k: float = 1.0):
    """Chemical potential per unit mass μ(ρ, T) up to a function of T alone [reduced]."""
    rho = np.asarray(rho, dtype=float)
    return k * T * (np.log(rho / (1.0 - rho * b)) + 1.0 / (1.0 - rho * b)) - 2.0 * a * rho


def critical_point(a: float, b: float, k: float = 1.0) -> tuple[float, float, float]:
    """(T_c, ρ_c, P_c) = (8ā/(27b̄k̄), 1/(3b̄), ā/(27b̄²)) [reduced]."""
    return 8.0 * a / (27.0 * b * k), 1.0 / (3.0 * b), a / (27.0 * b * b)


def spinodals(T: float, a: float, b: float, k: float = 1.0) -> tuple[float, float]:
    """Densities where ∂P/∂ρ = k̄T/(1 − ρb̄)² − 2āρ = 0 (vapour and liquid spinodal);
    raises ValueError at or above T_c."""
    Tc, rc, _ = critical_point(a, b, k)
    if not T < Tc:
        raise ValueError(f"T = {T:g} is not below the critical temperature T_c = {Tc:g}: no coexistence")
    g = lambda r: k * T - 2.0 * a * r * (1.0 - r * b) ** 2  # noqa: E731  (same sign as dP/dρ)
    return brentq(g, 1e-300, rc), brentq(g, rc, (1.0 - 1e-15) / b)


@dataclass(frozen=True)
class Coexistence:
    """Result of :func:`maxwell`: vapour and liquid densities and the saturation pressure
    at temperature ``T`` [reduced units]."""

    T: float
    rho_vapour: float
    rho_liquid: float
    pressure: float


def _roots_at_pressure(P, T, a, b, k, s1, s2):
    """Vapour root in (0, s1) and liquid root in (s2, 1/b) of P(ρ) = P."""
    f = lambda r: float(pressure(r, T, a, b, k)) - P  # noqa: E731
    # the vapour root may be tiny: bracket it in log ρ (P ≈ ρk̄T there, so ρ ≥ P/(2k̄T))
    lo = np.log(min(0.5 * P / (k * T), 0.5 * s1))
    rv = float(np.exp(brentq(lambda x: f(np.exp(x)), lo, np.log(s1), xtol=1e-15, rtol=1e-15, maxiter=500)))
    rl = brentq(f, s2, (1.0 - 1e-15) / b, xtol=1e-15, rtol=1e-15, maxiter=500)
    return rv, rl


def maxwell(T: float, a: float, b: float, k: float = 1.0) -> Coexistence:
    """Maxwell equal-area construction of the vdW fluid at ``T`` (< T_c) [reduced units].

    The saturation pressure is bracketed between max(P(ρ_s,liquid), 0⁺) and P(ρ_s,vapour)
    (the spinodal pressures) and found where μ(ρ_l) − μ(ρ_v) changes sign.
    """
    s1, s2 = spinodals(T, a, b, k)
    p_hi = float(pressure(s1, T, a, b, k))
    p_lo = max(float(pressure(s2, T, a, b, k)), 0.0)
    span = p_hi - p_lo

    def dmu(P):
        rv, rl = _roots_at_pressure(P, T, a, b, k, s1, s2)
        return float(chemical_potential(rl, T, a, b, k) - chemical_potential(rv, T, a, b, k))

    # search in log P: at low T the saturation pressure is many decades below P_c
    lo = p_lo + 1e-12 * span if p_lo > 0 else 1e-250
    hi = p_hi - 1e-12 * span
    logP = brentq(lambda x: dmu(np.exp(x)), np.log(lo), np.log(hi), xtol=1e-15, rtol=1e-15)
    Psat = float(np.exp(logP))
    rv, rl = _roots_at_pressure(Psat, T, a, b, k, s1, s2)
    return Coexistence(T=float(T), rho_vapour=float(rv), rho_liquid=float(rl), pressure=float(Psat))
