"""Transformation-start temperatures from thermodynamics: Bs (bainite) and Ms (martensite).

Works with any database object that offers ``delta_g(x, T)`` (G_α − G_γ at the same
composition, J/mol of atoms) and ``nucleation_driving_force(x, T)`` → (ΔG_m, x_n): the
binary :class:`mesosteel.thermo.FeC` and the multicomponent :class:`mesosteel.thermo.Steel`.

* **Bs** (thesis §3.4): bainite forms below the temperature where both the nucleation
  criterion ΔG_m < G_N(T) and the growth criterion ΔG^{γ→α} < −E hold, with Bhadeshia's
  universal nucleation function G_N = 3.6375·(T/K − 273.15) − 2540 J/mol and E = 400 J/mol,
  the stored energy of bainitic ferrite (so the growth limit is the T0′ temperature).
* **Ms** (Ghosh & Olson, Acta Metall. Mater. 42 (1994) 3361): martensite starts where the
  chemical driving force of the diffusionless change reaches the critical value,
  ΔG^{γ→α}(Ms) = −W_crit(composition, type); W_crit is :class:`mesosteel.thermo.ms.MsModel`.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from .constants import BAINITE_STORED_ENERGY


def universal_nucleation_function(T):
    """G_N [J/mol] = 3.6375·W_s − 2540, W_s the temperature in °C (T in K)."""
    return 3.6375 * (np.asarray(T, float) - 273.15) - 2540.0


def _highest_root(f, T_low: float, T_high: float, n: int = 80) -> float:
    """Highest T in [T_low, T_high] where f changes sign from ≥ 0 above to < 0 below; T_high
    if f < 0 already there; NaN if f ≥ 0 everywhere on the scan."""
    Ts = np.linspace(T_high, T_low, n)
    prev = None
    for T in Ts:
        v = f(T)
        if not math.isfinite(v):
            prev = None
            continue
        if v < 0:
            if prev is None:
                return float(T) if T == Ts[0] else math.nan
            return brentq(f, T, prev[0], xtol=1e-8)
        prev = (T, v)
    return math.nan


def bainite_start(db, x: float, stored_energy: float = BAINITE_STORED_ENERGY,
                  T_low: float = 300.0, T_high: float = 1200.0) -> float:
    """Bs [K] of austenite with carbon mole fraction x: the highest T at which ferrite can
    both nucleate (ΔG_m < G_N) and grow without diffusion (ΔG^{γ→α} + E < 0)."""
    def nucleation(T):
        return float(db.nucleation_driving_force(x, T)[0]) - float(universal_nucleation_function(T))

    def growth(T):
        return float(db.delta_g(x, T)) + stored_energy

    tn = _highest_root(nucleation, T_low, T_high)
    tg = _highest_root(growth, T_low, T_high)
    return min(tn, tg) if math.isfinite(tn) and math.isfinite(tg) else math.nan


def martensite_start(db, W: float, x: float | None = None, T_low: float = 10.0,
                     T_high: float = 1300.0) -> float:
    """Ms [K]: the highest T with ΔG^{γ→α}(x, T) = −W [J/mol of atoms]; NaN if none."""
    x = db.x_c if x is None else x
    return _highest_root(lambda T: float(db.delta_g(x, T)) + W, T_low, T_high, n=60)
