"""Equations of state, per fluid type.

``ideal_gas`` (Eq. 4.60)
    P = (γ − 1) ρ U, sound speed c = sqrt(γ (γ − 1) U).
``tait`` (Eq. 4.59, with the background pressure χ)
    P = b ((ρ/ρ₀)^γ − 1) + χ, c = sqrt(γ b / ρ₀ (ρ/ρ₀)^(γ−1)); b = c₀² ρ₀ / γ (Eq. 4.54)
    when the reference sound speed c₀ is given instead of b.

Temperature is T = U / c_v for both (for a Tait fluid U includes the reversible
compression work, so T is a bookkeeping temperature). Entropy per unit mass is
s = c_v ln(P/ρ^γ) for the ideal gas (P/ρ^γ is constant along adiabats) and
c_v ln(T / 1 K) for the Tait fluid.

Parameters travel to the kernels as arrays indexed by ``fluid_type``: ``code``
(0 ideal gas, 1 Tait), ``gamma``, ``rho0`` [kg/m^3], ``b`` [Pa], ``chi`` [Pa],
``cv`` [J/(kg K)], ``conductivity`` [W/(m K)], ``pmin`` [Pa] (Tait pressure floor, −inf
for none).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

IDEAL_GAS, TAIT = 0, 1


@dataclass
class FluidTable:
    """Per-fluid parameters, one entry per fluid type (index = ``fluid_type``)."""

    names: list[str]
    code: np.ndarray
    gamma: np.ndarray
    rho0: np.ndarray
    b: np.ndarray
    chi: np.ndarray
    cv: np.ndarray
    conductivity: np.ndarray
    pmin: np.ndarray


@nb.njit(cache=True, inline="always")
def _power(x, e):
    """x**e, by repeated squaring when ``e`` is a whole number from 0 to 16 (Tait's γ = 7:
    three products instead of a call to pow; round-off only)."""
    if e >= 0.0 and e <= 16.0 and e == math.floor(e):
        n = int(e)
        r = 1.0
        while n > 0:
            if n & 1:
                r *= x
            x *= x
            n >>= 1
        return r
    return x**e


@nb.njit(cache=True, inline="always")
def eos_values(rho, u, code, g, rho0, b, chi, cv, pmin, entropy):
    """``(p, c, T, s)`` at density ``rho`` [kg/m^3] and internal energy ``u`` [J/kg] for one
    fluid's scalar parameters (``code`` 0 ideal gas, 1 Tait; ``s`` only with ``entropy``,
    else 0). One power per Tait particle: (ρ/ρ₀)^γ = (ρ/ρ₀)^(γ−1) · ρ/ρ₀. Scalars and
    ``math`` only: the CUDA kernels call this same function (:mod:`mesosteel.gpu.sph_cuda`)."""
    T = u / cv
    s = 0.0
    if code == 0:
        ui = max(u, 0.0)
        p = (g - 1.0) * rho * ui
        c = math.sqrt(g * (g - 1.0) * ui)
        if entropy:
            s = cv * math.log(p / rho**g) if p > 0.0 else -math.inf
    else:
        x = rho / rho0
        xg1 = _power(x, g - 1.0)
        p = max(b * (xg1 * x - 1.0) + chi, pmin)
        c = math.sqrt(g * b / rho0 * xg1)
        if entropy:
            s = cv * math.log(T) if T > 0.0 else 0.0
    return p, c, T, s


@nb.njit(cache=True, inline="always")
def eos_point(rho, u, f, code, gamma, rho0, b, chi, cv, pmin, entropy):
    """:func:`eos_values` of fluid type ``f`` from the per-fluid parameter arrays."""
    return eos_values(rho, u, code[f], gamma[f], rho0[f], b[f], chi[f], cv[f], pmin[f], entropy)


@nb.njit(cache=True, parallel=True)
def eos_kernel(rho, u, ftype, kind, code, gamma, rho0, b, chi, cv, pmin, p, c, T, s):
    """Fill pressure ``p`` [Pa], sound speed ``c`` [m/s], temperature ``T`` [K] and entropy
    ``s`` [J/(kg K)] from density and internal energy (virtual particles, kind 2, skipped).
    Tait pressures are clipped from below at ``pmin``."""
    for i in nb.prange(rho.shape[0]):
        if kind[i] == 2:
            continue
        p[i], c[i], T[i], s[i] = eos_point(rho[i], u[i], ftype[i], code, gamma, rho0, b, chi, cv, pmin, True)


def tait_density(pressure_Pa: np.ndarray, rho0: float, b: float, chi: float, gamma: float) -> np.ndarray:
    """Inverse of Eq. 4.59: density [kg/m^3] at pressure ``pressure_Pa``."""
    return rho0 * ((np.asarray(pressure_Pa) - chi) / b + 1.0) ** (1.0 / gamma)
