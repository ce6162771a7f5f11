"""Landau-type free energies of thesis §3.2 (Eqs 3.2–3.15): the polynomials that motivate a
phase-field model of martensite, with the characteristic temperatures of the 2–4–6 form.

These are the thesis' illustrations (Figs 3.1–3.4, drawn by ``docs/img/thesis_analytic.py``);
the martensite model itself uses the double well of Eq. 3.18 (:mod:`mesosteel.pf.martensite`).
All quantities are dimensionless, as in the thesis' figures: η the order parameter, T a
temperature in the same arbitrary unit as T₁.
"""
from __future__ import annotations

import numpy as np


def landau(eta, T, a2: float, a4: float, T1: float, f0: float = 0.0):
    """Eq. 3.2, second-order transition: f = f₀ + a₂(T − T₁)η² + a₄η⁴ (a₂, a₄ > 0)."""
    eta = np.asarray(eta, float)
    return f0 + a2 * (T - T1) * eta**2 + a4 * eta**4


def devonshire(eta, T, a: float, B: float, C: float, T1: float, f0: float = 0.0, sigma: float = 0.0):
    """Eq. 3.7, first-order (2–4–6) transition: f = f₀ + a(T − T₁)η² − Bη⁴ + Cη⁶; with an
    external field σ̃ (Eq. 3.11) the term −σ̃η is added."""
    eta = np.asarray(eta, float)
    return f0 + a * (T - T1) * eta**2 - B * eta**4 + C * eta**6 - sigma * eta


def devonshire_extrema(T, a: float, B: float, C: float, T1: float) -> np.ndarray:
    """The real stationary points of Eq. 3.7 without a field (Eq. 3.8): η = 0 and
    η = ±sqrt((2B ± sqrt(4B² − 12aC(T − T₁)))/(6C)), sorted."""
    disc = 4 * B * B - 12 * a * C * (T - T1)
    roots = [0.0]
    if disc >= 0:
        for s in (1.0, -1.0):
            e2 = (2 * B + s * np.sqrt(disc)) / (6 * C)
            if e2 > 0:
                roots += [np.sqrt(e2), -np.sqrt(e2)]
    return np.unique(np.array(roots))


def devonshire_temperatures(a: float, B: float, C: float, T1: float) -> tuple[float, float]:
    """(T₂, T₃) of Eqs 3.9–3.10: above T₂ = B²/(3aC) + T₁ only η = 0 is stationary; at
    T₃ = B²/(4aC) + T₁ the three wells are equally deep."""
    return B * B / (3 * a * C) + T1, B * B / (4 * a * C) + T1


def landau_234(eta, T, a1: float, a2: float, a3: float, T1: float, f0: float = 0.0):
    """Eq. 3.15, a transition not symmetric under η → −η: f = f₀ + a₁(T − T₁)η² − a₂η³ + a₃η⁴."""
    eta = np.asarray(eta, float)
    return f0 + a1 * (T - T1) * eta**2 - a2 * eta**3 + a3 * eta**4
