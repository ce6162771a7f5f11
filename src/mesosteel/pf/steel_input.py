"""A real steel in the ``[material]`` section of the martensite and bainite cases.

Owns the case keys that replace binary Fe–C by a multicomponent steel from a TDB —
``composition`` (Fe the balance), ``composition_unit`` (``"wt%"`` or ``"mole"``) and ``tdb``
(default: the steel subset of MF Steel shipped with :mod:`mesosteel.thermo`) — and the
turning of them into a :class:`mesosteel.thermo.Steel`, with every thermodynamic error a
one-line :class:`~mesosteel.errors.CaseError` naming the key. The thermodynamics
themselves (para-equilibrium G, μ_C, K(T), Ms) are :mod:`mesosteel.thermo`'s.

Relative ``tdb`` paths are taken from the working directory.
"""
from __future__ import annotations

import math
from functools import lru_cache
from typing import Literal

from pydantic import Field

from ..config import StrictModel
from ..errors import CaseError, MesosteelError


class SteelInput(StrictModel):
    """Composition and database keys of a material section (all optional: absent, the model
    keeps its binary Fe–C thermodynamics)."""

    composition: dict[str, float] | None = Field(
        None, description="steel composition {element = amount}, Fe the balance, e.g. {C = 0.3, Ni = 30}: "
        "thermodynamics from the TDB at para-equilibrium instead of binary Fe-C")
    composition_unit: Literal["wt%", "mole"] = Field(
        "wt%", description="unit of `composition`: 'wt%' (mass percent) or 'mole' (mole fractions)")
    tdb: str | None = Field(None, description="TDB file of the steel (default: the shipped steel subset of "
                            "LibreCalphad's MF Steel); relative to the working directory")


@lru_cache(maxsize=8)
def _steel(items: tuple, unit: str, tdb: str | None):
    from ..thermo import Steel

    return Steel(dict(items), unit="mole" if unit == "mole" else "wt%", tdb=tdb)


def steel_of(mat: SteelInput):
    """The :class:`mesosteel.thermo.Steel` of a material section, or None without
    ``composition`` (built once per process and composition)."""
    if mat.composition is None:
        return None
    if not mat.composition:
        raise CaseError("material.composition: empty; give {element = amount, ...} (Fe the balance)")
    try:
        return _steel(tuple(sorted(mat.composition.items())), mat.composition_unit, mat.tdb)
    except MesosteelError as err:
        msg = str(err)
        key = "material.tdb" if msg.startswith("--tdb") else "material.composition"
        msg = msg.replace("--tdb ", "", 1) if msg.startswith("--tdb") else msg.replace("composition: ", "", 1)
        raise CaseError(f"{key}: {msg}") from None


def martensite_start(steel) -> float:
    """The steel's Ms [K] (:meth:`mesosteel.thermo.Steel.martensite_start`: the higher of
    lath and plate), or a one-line CaseError where it has none."""
    ms, _ = steel.martensite_start()
    if not math.isfinite(ms):
        raise CaseError("material.temperature_K = 'Ms': the steel has no Ms between 20 and 1300 K; "
                        "give a temperature in K")
    return float(ms)
