"""Fe–C CALPHAD thermodynamics (thesis §2.2): Gustafson's (1985) assessment in closed form.

Owns the parameter file (``data/``), the Gibbs energies of LIQUID, BCC_A2, FCC_A1,
CEMENTITE and GRAPHITE, chemical potentials, α/γ equilibria, T0/T0′, driving forces,
Numba kernels for the phase-field models (:mod:`mesosteel.thermo.kernels`), the Fe–C
diagram and the ``mesosteel thermo`` command.

>>> from mesosteel.thermo import FeC
>>> db = FeC()
>>> x_alpha, x_gamma = db.alpha_gamma_boundary(993.15)
"""
from __future__ import annotations

__all__ = ["FeC"]


def __getattr__(name: str):
    # lazy: `import mesosteel.thermo.cli` (done by `mesosteel --help`) must not import Numba
    if name == "FeC":
        from .fec import FeC

        return FeC
    raise AttributeError(f"module 'mesosteel.thermo' has no attribute {name!r}")
