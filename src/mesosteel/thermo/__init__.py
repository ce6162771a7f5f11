"""CALPHAD thermodynamics: binary Fe–C in closed form (thesis §2.2, Gustafson 1985) and
multicomponent steels from a TDB at para-equilibrium (:class:`Steel`).

Owns the parameter files (``data/``: the Fe–C assessment, the steel subset of MF Steel),
the Gibbs energies of LIQUID, BCC_A2, FCC_A1, CEMENTITE and GRAPHITE, chemical potentials, α/γ equilibria, T0/T0′, driving forces,
Numba kernels for the phase-field models (:mod:`mesosteel.thermo.kernels`), the Fe–C
diagram, the steel subset of a TDB and its para-equilibrium kernels
(:mod:`mesosteel.thermo.tdb`, :mod:`mesosteel.thermo.paraeq`), T0/T0′/Bs/Ms of a steel
(:mod:`mesosteel.thermo.steel`, :mod:`mesosteel.thermo.transform`) and the
``mesosteel thermo`` command.

>>> from mesosteel.thermo import FeC
>>> db = FeC()
>>> x_alpha, x_gamma = db.alpha_gamma_boundary(993.15)
"""
from __future__ import annotations

__all__ = ["FeC", "Steel"]


def __getattr__(name: str):
    # lazy: `import mesosteel.thermo.cli` (done by `mesosteel --help`) must not import Numba
    if name == "FeC":
        from .fec import FeC

        return FeC
    if name == "Steel":
        from .steel import Steel

        return Steel
    raise AttributeError(f"module 'mesosteel.thermo' has no attribute {name!r}")
