"""Reading the Fe–C parameter file and packing it for the Numba kernels.

The parameter file (``data/FeC_Gustafson1985.toml``) lists Gibbs energies as piecewise
polynomials in T (the SGTE basis) that may include other functions. :func:`load_parameters`
resolves every include into one piecewise polynomial per phase parameter and
:func:`pack_phase` packs a phase into one contiguous float64 vector (layout below), which is
what the kernels in :mod:`mesosteel.thermo.kernels` take.

Packed layout of a phase vector ``P`` (indices are module constants):

==========  ===========================================================================
``P[0]``    model: 0 interstitial Fe_a(C,Va)_b, 1 substitutional (C,Fe)_1, 2 stoichiometric
``P[1:3]``  a, b: sites per formula unit (Fe sublattice, interstitial sublattice)
``P[3]``    R [J/(mol K)]
``P[4:6]``  Hillert–Jarl structure factor p, antiferromagnetic factor
``P[6:10]`` TC(Fe:Va), TC(Fe:C) [K], BMAGN(Fe:Va), BMAGN(Fe:C) [Bohr magnetons]
``P[10]``   number of Redlich–Kister terms
``P[11]``   number of temperature ranges (≤ NR_MAX); ``P[12:16]`` their upper limits [K]
``P[16:216]`` coefficient blocks, each NR_MAX×10: G_Fe:Va (or G_Fe, or G), G_Fe:C (or G_C),
            L0, L1, L2 — coefficients of the basis
            1, T, T lnT, T², T³, T⁷, 1/T, 1/T², 1/T³, 1/T⁹ (J/mol of formula units)
``P[216:]`` derived constants: 1/a, 1/b, Hillert–Jarl 1/A, 79/(140p), (474/497)(1/p − 1),
            ln(1 + β) of Fe:Va
==========  ===========================================================================
"""
from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

TERMS = ("c0", "T", "TlnT", "T2", "T3", "T7", "Tm1", "Tm2", "Tm3", "Tm9")
NTERM = len(TERMS)
NR_MAX = 4
NL_MAX = 3
MODEL_INTERSTITIAL, MODEL_SUBSTITUTIONAL, MODEL_STOICHIOMETRIC = 0, 1, 2

I_MODEL, I_A, I_B, I_R, I_P, I_AFM = 0, 1, 2, 3, 4, 5
I_TCVA, I_TCC, I_BVA, I_BC, I_NL, I_NR, I_BP = 6, 7, 8, 9, 10, 11, 12
I_COEF = I_BP + NR_MAX
BLOCK = NR_MAX * NTERM
NBLOCK = 2 + NL_MAX
I_INVA = I_COEF + NBLOCK * BLOCK   # derived constants (pack_phase computes them)
I_INVB, I_MINVA, I_MC1, I_MC2 = I_INVA + 1, I_INVA + 2, I_INVA + 3, I_INVA + 4
I_LB0 = I_INVA + 5  # ln(1 + beta) of the Fe:Va end member (after the afm division)
PACKED_SIZE = I_INVA + 6

DEFAULT_FILE = "FeC_Gustafson1985.toml"

Piecewise = tuple[np.ndarray, np.ndarray]  # (upper limits [nr], coefficients [nr, NTERM])


def _zero() -> Piecewise:
    return np.array([np.inf]), np.zeros((1, NTERM))


def _row_below(f: Piecewise, bp: float) -> np.ndarray:
    """Coefficients of f valid just below the temperature bp."""
    return f[1][min(int(np.searchsorted(f[0], bp, side="left")), len(f[0]) - 1)]


def _add(f: Piecewise, g: Piecewise, scale: float = 1.0) -> Piecewise:
    """f + scale*g on the union of both sets of breakpoints."""
    bps = np.union1d(f[0], g[0])
    out = np.zeros((len(bps), NTERM))
    for i, bp in enumerate(bps):
        out[i] = _row_below(f, bp) + scale * _row_below(g, bp)
    return bps, out


def _terms(entry: dict[str, Any], where: str) -> np.ndarray:
    c = np.zeros(NTERM)
    for key, val in entry.items():
        if key in ("include", "source", "T_high", "description"):
            continue
        if key not in TERMS:
            raise ValueError(f"{where}: unknown term {key!r}; allowed: {', '.join(TERMS)}")
        c[TERMS.index(key)] = float(val)
    return c


class _Resolver:
    def __init__(self, functions: dict[str, Any]):
        self.functions = functions
        self.cache: dict[str, Piecewise] = {}

    def function(self, name: str, stack: tuple[str, ...] = ()) -> Piecewise:
        if name in self.cache:
            return self.cache[name]
        if name in stack:
            raise ValueError(f"function {name} includes itself")
        if name not in self.functions:
            raise ValueError(f"unknown function {name!r}")
        ranges = self.functions[name]["ranges"]
        highs = [float(r["T_high"]) for r in ranges]
        highs[-1] = np.inf  # the last range is extrapolated beyond the assessed limit
        pieces = [self.expression(r, f"functions.{name}", stack + (name,)) for r in ranges]
        bps = np.union1d(np.array(highs), np.concatenate([p[0] for p in pieces]))
        rows = []
        for bp in bps:
            i = min(int(np.searchsorted(highs, bp, side="left")), len(highs) - 1)
            rows.append(_row_below(pieces[i], bp))
        result = (bps, np.array(rows))
        self.cache[name] = result
        return result

    def expression(self, entry: dict[str, Any], where: str, stack: tuple[str, ...] = ()) -> Piecewise:
        f = (np.array([np.inf]), _terms(entry, where)[None, :])
        for name, mult in entry.get("include", {}).items():
            f = _add(f, self.function(name, stack), float(mult))
        return f


def load_parameters(path: str | Path | None = None) -> dict[str, Any]:
    """Read a parameter file and resolve every Gibbs energy into a piecewise polynomial.

    Returns a dict with ``title``, ``R``, ``references`` and ``phases``; each phase is a
    dict with ``model``, ``sites`` and resolved piecewise parameters.
    """
    if path is None:
        text = resources.files("mesosteel.thermo.data").joinpath(DEFAULT_FILE).read_bytes()
        raw = tomllib.loads(text.decode("utf-8"))
    else:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    res = _Resolver(raw.get("functions", {}))
    phases = {}
    for name, ph in raw["phases"].items():
        model = ph["model"]
        out: dict[str, Any] = {"model": model, "source": ph.get("source", "")}
        if model == "interstitial":
            out["sites"] = tuple(float(s) for s in ph["sites"])
            out["G0"] = res.expression(ph["G_Fe_Va"], f"phases.{name}.G_Fe_Va")
            out["G1"] = res.expression(ph["G_Fe_C"], f"phases.{name}.G_Fe_C")
            mag = ph.get("magnetic")
            if mag is not None:
                out["magnetic"] = (float(mag["p"]), float(mag["afm"]))
                out["TC"] = (float(ph["TC"]["Fe_Va"]), float(ph["TC"]["Fe_C"]))
                out["BMAGN"] = (float(ph["BMAGN"]["Fe_Va"]), float(ph["BMAGN"]["Fe_C"]))
        elif model == "substitutional":
            out["sites"] = (1.0, 1.0)
            out["G0"] = res.expression(ph["G_Fe"], f"phases.{name}.G_Fe")
            out["G1"] = res.expression(ph["G_C"], f"phases.{name}.G_C")
        elif model == "stoichiometric":
            out["sites"] = tuple(float(s) for s in ph["sites"])
            out["G0"] = res.expression(ph["G"], f"phases.{name}.G")
            out["G1"] = _zero()
        else:
            raise ValueError(f"phases.{name}.model: unknown model {model!r}")
        out["L"] = [res.expression(l, f"phases.{name}.L[{k}]") for k, l in enumerate(ph.get("L", []))]
        if len(out["L"]) > NL_MAX:
            raise ValueError(f"phases.{name}.L: at most {NL_MAX} Redlich-Kister terms")
        phases[name] = out
    return {
        "title": raw.get("title", ""),
        "R": float(raw["gas_constant_J_per_mol_K"]),
        "references": dict(raw.get("references", {})),
        "phases": phases,
    }


def pack_phase(params: dict[str, Any], name: str) -> np.ndarray:
    """Pack one phase into the contiguous float64 vector the kernels take (layout above)."""
    ph = params["phases"][name]
    blocks = [ph["G0"], ph["G1"]] + ph["L"] + [_zero()] * (NL_MAX - len(ph["L"]))
    bps = np.array([np.inf])
    for blk in blocks:
        bps = np.union1d(bps, blk[0])
    if len(bps) > NR_MAX:
        raise ValueError(f"phase {name}: more than {NR_MAX} temperature ranges")
    P = np.zeros(PACKED_SIZE)
    P[I_MODEL] = {"interstitial": MODEL_INTERSTITIAL, "substitutional": MODEL_SUBSTITUTIONAL,
                  "stoichiometric": MODEL_STOICHIOMETRIC}[ph["model"]]
    P[I_A], P[I_B] = ph["sites"]
    P[I_R] = params["R"]
    if "magnetic" in ph:
        P[I_P], P[I_AFM] = ph["magnetic"]
        P[I_TCVA], P[I_TCC] = ph["TC"]
        P[I_BVA], P[I_BC] = ph["BMAGN"]
    else:
        P[I_P], P[I_AFM] = 1.0, 1.0
    P[I_INVA] = 1.0 / P[I_A] if P[I_A] != 0 else 0.0
    P[I_INVB] = 1.0 / P[I_B] if P[I_B] != 0 else 0.0
    p = P[I_P]
    P[I_MINVA] = 1.0 / (518.0 / 1125.0 + (11692.0 / 15975.0) * (1.0 / p - 1.0))
    P[I_MC1] = 79.0 / (140.0 * p)
    P[I_MC2] = (474.0 / 497.0) * (1.0 / p - 1.0)
    b0 = P[I_BVA] if P[I_BVA] > 0 else P[I_BVA] / P[I_AFM]
    P[I_LB0] = np.log1p(b0)
    P[I_NL] = len(ph["L"])
    P[I_NR] = len(bps)
    P[I_BP:I_BP + len(bps)] = bps
    P[I_BP + len(bps) - 1] = 1e300  # last range open-ended (finite for Numba comparisons)
    for k, blk in enumerate(blocks):
        for r, bp in enumerate(bps):
            off = I_COEF + k * BLOCK + r * NTERM
            P[off:off + NTERM] = _row_below(blk, bp)
    return P
