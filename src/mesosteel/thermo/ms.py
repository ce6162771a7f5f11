"""Martensite start: the Ghosh–Olson critical driving force W_crit(composition) and its fit.

Ms is where the diffusionless driving force reaches a critical value (Ghosh & Olson, Acta
Metall. Mater. 42 (1994) 3361 and 3371): ΔG^{γ→α}(x, Ms) = −W_crit. W_crit is the
frictional work of interface motion; Ghosh and Olson write it as an athermal part plus
solid-solution terms in √x_i. Here, per martensite type t (lath, plate):

    W_crit = W_t + Σ_i k_{t,i} √x_i      [J per mole of atoms]

with ΔG from the steel's TDB (:meth:`mesosteel.thermo.Steel.delta_g`). The constants are
fitted by :func:`fit` on measured Ms (LibreCalphad's compilation, the training file named in
``data/ms_model.toml``) and nowhere else; the file records what was fitted on what.

For a steel of unknown type, Ms is the higher of the lath and plate values (the morphology
that can form first).
"""
from __future__ import annotations

import csv
import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

from .tdb import TDBError

TYPES = ("lath", "plate")
#: Temperature grid on which ΔG(T) is tabulated for Ms [K] (roots are refined linearly).
T_GRID = np.arange(20.0, 1300.0, 2.0)


def load_model(path: str | Path | None = None) -> dict:
    """The fitted W_crit constants (``data/ms_model.toml`` by default)."""
    if path is None:
        path = Path(str(resources.files("mesosteel.thermo") / "data" / "ms_model.toml"))
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def features(x: dict, elements) -> np.ndarray:
    """[1, √x_i for i in elements] of a composition (mole fractions)."""
    return np.array([1.0] + [math.sqrt(max(x.get(e, 0.0), 0.0)) for e in elements])


def w_crit(model: dict, x: dict, mtype: str) -> float:
    """W_crit [J/mol] of a composition for martensite type ``lath`` or ``plate``."""
    p = model[mtype]
    return float(features(x, model["elements"]) @ np.array([p["W0"]] + [p["k"][e] for e in model["elements"]]))


def delta_g_curve(steel, T=T_GRID) -> np.ndarray:
    """G_α − G_γ [J/mol of atoms] of the steel's composition on the temperature grid."""
    return np.asarray(steel.delta_g(np.full(T.size, steel.x_c), T))


def highest_crossing(T: np.ndarray, f: np.ndarray) -> float:
    """Highest T where f goes from ≥ 0 (above) to < 0 (below), linear between grid points."""
    neg = f < 0
    idx = np.nonzero(neg[:-1] & ~neg[1:])[0]
    if idx.size == 0:
        return math.nan
    i = idx[-1]
    return float(T[i] + (T[i + 1] - T[i]) * (0.0 - f[i]) / (f[i + 1] - f[i]))


def ms_of(steel, model: dict | None = None, mtype: str | None = None, dg: np.ndarray | None = None):
    """Ms [K] of a steel; ``mtype`` None: the higher of lath and plate. Returns (Ms, type)."""
    model = load_model() if model is None else model
    dg = delta_g_curve(steel) if dg is None else dg
    out = {}
    for t in (TYPES if mtype is None else (mtype,)):
        out[t] = highest_crossing(T_GRID, dg + w_crit(model, steel.x, t))
    best = max(out, key=lambda t: -math.inf if math.isnan(out[t]) else out[t])
    return out[best], best


# ------------------------------------------------------------------ data and fit
def read_rows(path: str | Path) -> list[dict]:
    """Rows of a CSV as dicts (strings)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def row_composition(row: dict, ignore=()) -> tuple[dict, list[str]]:
    """Mole fractions from the ``X_<EL>`` columns of a row (values > 0), and the elements
    dropped because they are in ``ignore``."""
    comp, dropped = {}, []
    for k, v in row.items():
        if k is None or not k.upper().startswith("X_"):
            continue
        el = k[2:].upper()
        try:
            val = float(v) if v not in (None, "") else 0.0
        except ValueError:
            raise TDBError(f"column {k}: {v!r} is not a number") from None
        if val <= 0:
            continue
        if el in ignore:
            dropped.append(el)
            continue
        comp[el] = val
    return comp, dropped


def fit(table: list[dict], elements, l1_iterations: int = 30, min_rows: int = 10) -> dict:
    """Fit W_t and k_{t,i} per type on ``table`` rows: dicts with ``type``, ``x`` (mole
    fractions), ``Ms`` [K] and ``dg`` (ΔG on :data:`T_GRID`).

    Each row gives the W_crit it needs, W_i = −ΔG(Ms_i), and the slope s_i = dΔG/dT there;
    the constants minimise Σ |W(x_i) − W_i| / s_i — the mean absolute error in Ms to first
    order — by iteratively reweighted least squares. An element gets a constant of a type only
    if at least ``min_rows`` rows of that type contain it (else k = 0: too few to fit).
    """
    model = {"elements": list(elements)}
    for t in TYPES:
        rows = [r for r in table if r["type"] == t]
        F = np.array([features(r["x"], elements) for r in rows])
        W = np.array([-np.interp(r["Ms"], T_GRID, r["dg"]) for r in rows])
        s = np.array([np.interp(r["Ms"], T_GRID, np.gradient(r["dg"], T_GRID)) for r in rows])
        s = np.maximum(s, 1e-3)
        used = np.sum(F[:, 1:] > 0, axis=0) >= min_rows
        cols = np.r_[True, used]
        w = 1.0 / s
        theta = np.zeros(F.shape[1])
        for _ in range(l1_iterations):
            A = F[:, cols] * w[:, None]
            sol, *_ = np.linalg.lstsq(A, W * w, rcond=None)
            theta[:] = 0.0
            theta[cols] = sol
            r = np.abs(F @ theta - W) / s  # K
            w = 1.0 / (s * np.sqrt(np.maximum(r, 0.5)))
        model[t] = {"W0": float(theta[0]), "k": {e: float(theta[1 + i]) for i, e in enumerate(elements)},
                    "rows": len(rows), "fitted": [e for e, u in zip(elements, used) if u]}
    return model


#: Elements the steel database leaves out (interstitials and impurities): a training row may
#: hold them in traces only (:data:`MAX_IGNORED` in total), they are then dropped.
IGNORED = ("B", "CE", "H", "N", "O", "P", "S", "TA", "ZR")
MAX_IGNORED = 0.005
#: Elements with a W_crit constant.
ELEMENTS = ("C", "MN", "SI", "CR", "NI", "MO", "V", "CU", "AL", "CO", "W", "NB", "TI")
