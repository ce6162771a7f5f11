"""The Fe–C database object: Gibbs energies, chemical potentials, equilibria, driving forces.

Bases (docs/thesis-notes.md §1.1; decisions in ``docs/decisions.md``):

* Gibbs energies are J per mole of atoms (Fe + C) unless ``per="Fe"`` (J per mole of Fe).
  The thesis' Eq. 2.57 is per mole of formula units Fe_a(C,Va)_b; it is divided by
  a + b·y_C before phases are compared (Eq. 2.53).
* Chemical potentials are J per mole of the component.
* ``d2gibbs`` is d²G_m/dx² at constant T, G_m per mole of atoms, x the C mole fraction.
* Driving forces in J/m³ are ΔG per mole of Fe divided by a molar volume per mole of Fe.
* Equilibria are metastable α/γ (ferrite/austenite) unless a function says otherwise.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from . import kernels as K
from .database import load_parameters, pack_phase

from .constants import BAINITE_STORED_ENERGY, MOLAR_VOLUME_M3  # noqa: F401  (re-exported)

_ALIASES = {
    "BCC_A2": "BCC_A2", "BCC": "BCC_A2", "ALPHA": "BCC_A2", "FERRITE": "BCC_A2",
    "FCC_A1": "FCC_A1", "FCC": "FCC_A1", "GAMMA": "FCC_A1", "AUSTENITE": "FCC_A1",
    "LIQUID": "LIQUID", "L": "LIQUID",
    "CEMENTITE": "CEMENTITE", "FE3C": "CEMENTITE", "CEM": "CEMENTITE",
    "GRAPHITE": "GRAPHITE", "C": "GRAPHITE",
}

_XTOL = 1e-15  # brentq tolerance on ln x (relative precision of the compositions)


def _scalar_or_array(a: np.ndarray, shape: tuple[int, ...]):
    a = a.reshape(shape)
    return float(a) if a.ndim == 0 else a


class FeC:
    """Gustafson's (1985) Fe–C assessment with SGTE unary data, in closed form.

    Parameters
    ----------
    path
        Parameter file (TOML, layout of ``mesosteel/thermo/data/FeC_Gustafson1985.toml``).
        ``None`` uses the shipped file.

    Attributes
    ----------
    bcc, fcc, liquid, cementite, graphite : numpy.ndarray
        Packed parameter vectors for the Numba kernels of :mod:`mesosteel.thermo.kernels`.
    R : float
        Gas constant [J/(mol K)] of the parameter file (8.3145, as pycalphad).

    Examples
    --------
    >>> db = FeC()
    >>> round(db.gibbs("BCC_A2", 0.0111, 993.15, per="Fe"))
    -41783
    """

    phases = ("LIQUID", "BCC_A2", "FCC_A1", "CEMENTITE", "GRAPHITE")

    def __init__(self, path: str | Path | None = None):
        self.parameters = load_parameters(path)
        self.references = self.parameters["references"]
        self.R = self.parameters["R"]
        self.packed = {name: pack_phase(self.parameters, name) for name in self.parameters["phases"]}
        for name in self.phases:
            if name not in self.packed:
                raise ValueError(f"parameter file lacks phase {name}")
        self.bcc = self.packed["BCC_A2"]
        self.fcc = self.packed["FCC_A1"]
        self.liquid = self.packed["LIQUID"]
        self.cementite = self.packed["CEMENTITE"]
        self.graphite = self.packed["GRAPHITE"]

    # ------------------------------------------------------------------ helpers
    @staticmethod
    def phase_name(phase: str) -> str:
        """Canonical phase name (accepts BCC/alpha/ferrite, FCC/gamma/austenite, ...)."""
        key = str(phase).upper()
        if key not in _ALIASES:
            raise ValueError(f"unknown phase {phase!r}; use one of "
                             "LIQUID, BCC_A2, FCC_A1, CEMENTITE, GRAPHITE")
        return _ALIASES[key]

    def sites(self, phase: str) -> tuple[float, float]:
        """(a, b): sites per formula unit on the Fe and the interstitial sublattice."""
        P = self.packed[self.phase_name(phase)]
        return float(P[1]), float(P[2])

    def x_max(self, phase: str) -> float:
        """Largest C mole fraction of a phase: b/(a+b) (interstitial), 1 (liquid)."""
        name = self.phase_name(phase)
        a, b = self.sites(name)
        return 1.0 if name == "LIQUID" else b / (a + b)

    @staticmethod
    def u_fraction(x: ArrayLike) -> np.ndarray | float:
        """u-fraction u_C = x/(1−x) (moles of C per mole of Fe)."""
        x = np.asarray(x, float)
        return _scalar_or_array(x / (1.0 - x), x.shape)

    @staticmethod
    def x_from_u(u: ArrayLike) -> np.ndarray | float:
        """Mole fraction x = u/(1+u)."""
        u = np.asarray(u, float)
        return _scalar_or_array(u / (1.0 + u), u.shape)

    def site_fraction(self, phase: str, x: ArrayLike) -> np.ndarray | float:
        """Interstitial site fraction y_C = (a/b)·u_C (Eqs 2.59, 2.62); y = x for the liquid."""
        name = self.phase_name(phase)
        x = np.asarray(x, float)
        if name == "LIQUID":
            return _scalar_or_array(x.copy(), x.shape)
        a, b = self.sites(name)
        return _scalar_or_array(a * x / (b * (1.0 - x)), x.shape)

    def mole_fraction(self, phase: str, y: ArrayLike) -> np.ndarray | float:
        """C mole fraction from the site fraction: x = b·y/(a + b·y) (Eqs 2.53, 2.58, 2.61)."""
        name = self.phase_name(phase)
        y = np.asarray(y, float)
        if name == "LIQUID":
            return _scalar_or_array(y.copy(), y.shape)
        a, b = self.sites(name)
        return _scalar_or_array(b * y / (a + b * y), y.shape)

    def _prepare(self, phase: str, x: ArrayLike, T: ArrayLike):
        name = self.phase_name(phase)
        xa, Ta = np.broadcast_arrays(np.asarray(x, float), np.asarray(T, float))
        shape = xa.shape
        xf = np.ascontiguousarray(xa, dtype=np.float64).ravel()
        Tf = np.ascontiguousarray(Ta, dtype=np.float64).ravel()
        if not np.all(np.isfinite(Tf)) or np.any(Tf <= 0.0):
            raise ValueError("temperature T must be finite and > 0 K")
        if name in ("CEMENTITE", "GRAPHITE"):
            return name, xf, Tf, shape
        xmax = self.x_max(name)
        if not np.all((xf >= 0.0) & (xf < xmax)):
            raise ValueError(f"x must lie in [0, {xmax:g}) for {name}")
        return name, xf, Tf, shape

    def _eval(self, phase: str, x: ArrayLike, T: ArrayLike):
        name, xf, Tf, shape = self._prepare(phase, x, T)
        if name in ("CEMENTITE", "GRAPHITE"):
            raise ValueError(f"{name} is stoichiometric: it has a Gibbs energy only "
                             "(use gibbs(phase, None, T))")
        out = np.empty((4, xf.size))
        K._eval_arrays(self.packed[name], xf, Tf, out)
        return out, shape

    # ------------------------------------------------------------------ properties
    def gibbs(self, phase: str, x: ArrayLike | None, T: ArrayLike,
              per: Literal["atoms", "Fe"] = "atoms") -> np.ndarray | float:
        """Gibbs energy G − H_SER of a phase.

        Parameters
        ----------
        phase
            LIQUID, BCC_A2 (alpha), FCC_A1 (gamma), CEMENTITE or GRAPHITE.
        x
            C mole fraction (broadcast with T). For the stoichiometric phases pass ``None``
            or their composition (0.25, 1.0).
        T
            Temperature [K].
        per
            ``"atoms"``: J per mole of atoms (Fe + C); ``"Fe"``: J per mole of Fe
            (= G_atoms/(1−x); undefined for graphite).

        Returns
        -------
        float or ndarray
            Gibbs energy [J/mol].
        """
        name = self.phase_name(phase)
        if per not in ("atoms", "Fe"):
            raise ValueError("per must be 'atoms' or 'Fe'")
        if name in ("CEMENTITE", "GRAPHITE"):
            xs = 0.25 if name == "CEMENTITE" else 1.0
            if x is not None and not np.allclose(x, xs, rtol=0, atol=1e-12):
                raise ValueError(f"{name} is stoichiometric with x = {xs}")
            Ta = np.asarray(T, float)
            shape = Ta.shape if x is None else np.broadcast_shapes(Ta.shape, np.shape(x))
            _, _, Tf, _ = self._prepare(name, 0.0, T)
            out = np.empty(Tf.size)
            K._eval_stoich(self.packed[name], Tf, out)
            out = np.broadcast_to(out.reshape(Ta.shape), shape).copy()
            if per == "Fe":
                if name == "GRAPHITE":
                    raise ValueError("GRAPHITE has no Fe: per='Fe' is undefined")
                out = out / (1.0 - xs)
            return _scalar_or_array(out, shape)
        out, shape = self._eval(name, x, T)
        g = out[0]
        if per == "Fe":
            g = g / (1.0 - np.broadcast_to(np.asarray(x, float), shape).ravel())
        return _scalar_or_array(g, shape)

    def chemical_potentials(self, phase: str, x: ArrayLike, T: ArrayLike):
        """(μ_Fe, μ_C) [J/mol] of a solution phase at C mole fraction x and T [K].

        μ_C = G_m + (1−x)·dG_m/dx, μ_Fe = G_m − x·dG_m/dx; for the interstitial phases
        μ_C = (1/b)·∂G_f/∂y_C (vacancies have zero chemical potential).
        """
        out, shape = self._eval(phase, x, T)
        return _scalar_or_array(out[1], shape), _scalar_or_array(out[2], shape)

    def d2gibbs(self, phase: str, x: ArrayLike, T: ArrayLike) -> np.ndarray | float:
        """d²G_m/dx² [J/mol per (mole fraction)²], G_m per mole of atoms, constant T.

        Equals (dμ_C/dx)/(1−x); the thermodynamic factor of carbon diffusion
        (thesis Eq. 3.42).
        """
        out, shape = self._eval(phase, x, T)
        return _scalar_or_array(out[3], shape)

    def delta_g(self, x: ArrayLike, T: ArrayLike,
                per: Literal["atoms", "Fe"] = "atoms") -> np.ndarray | float:
        """G_α − G_γ (BCC − FCC) at the same x [J/mol of atoms, or of Fe with per='Fe']."""
        ga = self.gibbs("BCC_A2", x, T, per=per)
        gg = self.gibbs("FCC_A1", x, T, per=per)
        return ga - gg

    def driving_force(self, x: ArrayLike, T: ArrayLike,
                      molar_volume: float = MOLAR_VOLUME_M3) -> np.ndarray | float:
        """Chemical driving force K = (G_α − G_γ)/V_m [J/m³] (chemical part of Eq. 3.20).

        Parameters
        ----------
        x
            C mole fraction (the same in both phases: diffusionless change).
        T
            Temperature [K].
        molar_volume
            V_m [m³ per mole of Fe]. 7.1e-6 is physical; 1.0e-6 reproduces the thesis'
            printed "J/m³" (docs/thesis-notes.md §1.4: they are J per mole of Fe × 10⁶).
        """
        if not molar_volume > 0.0:
            raise ValueError("molar_volume must be > 0 [m³ per mole of Fe]")
        return self.delta_g(x, T, per="Fe") / molar_volume

    # ------------------------------------------------------------------ equilibria
    def pure_fe_transition(self, T_low: float = 1000.0, T_high: float = 1400.0) -> float:
        """Temperature [K] where pure Fe BCC and FCC have equal G (A3 of pure Fe ≈ 1184.8 K).
        With T_low=1500, T_high=1800 it returns the γ→δ temperature."""
        f = lambda T: K.gibbs_m(self.bcc, 0.0, T) - K.gibbs_m(self.fcc, 0.0, T)
        return brentq(f, T_low, T_high, xtol=1e-12, rtol=1e-15)

    def _tangent(self, P1: np.ndarray, P2: np.ndarray, T: float, x2_lo: float, x2_hi: float):
        """Common tangent of two solution phases; phase 2 is searched in [x2_lo, x2_hi]."""
        f = lambda z: K.two_phase_residual(P1, P2, math.exp(z), T)
        zl, zh = math.log(x2_lo), math.log(x2_hi)
        fl, fh = f(zl), f(zh)
        if not (np.isfinite(fl) and np.isfinite(fh)) or fl * fh > 0.0:
            return math.nan, math.nan
        z = brentq(f, zl, zh, xtol=_XTOL, rtol=1e-15, maxiter=200)
        x2 = math.exp(z)
        x1 = K.x_from_mu_c(P1, K.mu_c(P2, x2, T), T)
        return x1, x2

    def alpha_gamma_boundary(self, T: ArrayLike):
        """Metastable α/γ boundaries (cementite and graphite suspended) by common tangent.

        Solves μ_C^α(x_α) = μ_C^γ(x_γ) and μ_Fe^α(x_α) = μ_Fe^γ(x_γ) (thesis §2.2.4):
        for each trial x_γ the α composition with the same μ_C is found by safeguarded
        Newton, and Brent's method finds the x_γ that equalises μ_Fe.

        Returns
        -------
        (x_alpha, x_gamma)
            C mole fractions; NaN where there is no α+γ field (above the pure-Fe A3,
            1184.8 K, up to the γ→δ temperature 1667.5 K); above that the BCC phase is δ
            and the result is the δ/γ boundary.
        """
        Ta = np.asarray(T, float)
        xa = np.empty(Ta.size)
        xg = np.empty(Ta.size)
        for i, t in enumerate(Ta.ravel()):  # one small root-find per temperature
            if not t > 0:
                raise ValueError("temperature T must be > 0 K")
            xa[i], xg[i] = self._tangent(self.bcc, self.fcc, float(t), 1e-250, 0.45)
        return _scalar_or_array(xa, Ta.shape), _scalar_or_array(xg, Ta.shape)

    def _solution_stoich(self, P: np.ndarray, name: str, T: float, xs: float):
        """x of a solution phase whose tangent passes through the stoichiometric phase at xs."""
        gs = self.gibbs(name, None, T)

        def h(z):
            x = math.exp(z)
            g, mfe, mc, d2 = K.g_mu_d2(P, x, T)
            return (1.0 - xs) * mfe + xs * mc - gs

        # h rises monotonically on 0 < x < xs: dh/dx = (xs - x) G'' (xs = 0.25 is below
        # the x_max of every solution phase)
        zl, zh = math.log(1e-250), math.log(xs * (1 - 1e-12))
        fl, fh = h(zl), h(zh)
        if not (np.isfinite(fl) and np.isfinite(fh)) or fl * fh > 0.0:
            return math.nan
        return math.exp(brentq(h, zl, zh, xtol=_XTOL, rtol=1e-15, maxiter=200))

    def alpha_cementite_boundary(self, T: ArrayLike):
        """C solubility of ferrite in equilibrium with cementite, x_α [mole fraction]."""
        Ta = np.asarray(T, float)
        out = np.array([self._solution_stoich(self.bcc, "CEMENTITE", float(t), 0.25) for t in Ta.ravel()])
        return _scalar_or_array(out, Ta.shape)

    def gamma_cementite_boundary(self, T: ArrayLike):
        """C solubility of austenite in equilibrium with cementite (A_cm line), x_γ."""
        Ta = np.asarray(T, float)
        out = np.array([self._solution_stoich(self.fcc, "CEMENTITE", float(t), 0.25) for t in Ta.ravel()])
        return _scalar_or_array(out, Ta.shape)

    def eutectoid(self, T_low: float = 800.0, T_high: float = 1150.0):
        """Fe–Fe₃C eutectoid γ → α + Fe₃C.

        The temperature where the α/γ common tangent passes through G of cementite:
        ¾·μ_Fe + ¼·μ_C = G_cem (per mole of atoms), solved by Brent's method in T.

        Returns
        -------
        (T [K], x_alpha, x_gamma)
        """
        def h(T):
            xa, xg = self._tangent(self.bcc, self.fcc, T, 1e-250, 0.45)
            _, mfe, mc, _ = K.g_mu_d2(self.fcc, xg, T)
            return 0.75 * mfe + 0.25 * mc - self.gibbs("CEMENTITE", None, T)

        Te = brentq(h, T_low, T_high, xtol=1e-10, rtol=1e-15)
        xa, xg = self._tangent(self.bcc, self.fcc, Te, 1e-250, 0.45)
        return Te, xa, xg

    def t0(self, T: ArrayLike, stored_energy: float = 0.0):
        """T0 composition: x where G_BCC(x, T) + stored_energy = G_FCC(x, T).

        Parameters
        ----------
        T
            Temperature [K].
        stored_energy
            Energy stored in the ferrite [J per mole of atoms]; 400 gives T0′ (bainite).

        Returns
        -------
        float or ndarray
            C mole fraction; NaN where the curves do not cross for 0 < x < 0.45.
        """
        Ta = np.asarray(T, float)
        out = np.empty(Ta.size)
        for i, t in enumerate(Ta.ravel()):
            f = lambda z: K.delta_g(self.bcc, self.fcc, math.exp(z), t) + stored_energy
            zl, zh = math.log(1e-250), math.log(0.45)
            fl, fh = f(zl), f(zh)
            out[i] = math.exp(brentq(f, zl, zh, xtol=_XTOL, rtol=1e-15)) if fl * fh < 0 else math.nan
        return _scalar_or_array(out, Ta.shape)

    def t0_temperature(self, x: ArrayLike, stored_energy: float = 0.0,
                       T_low: float = 300.0, T_high: float | None = None):
        """T0 (or T0′) temperature [K] of composition x: G_BCC(x, T) + stored_energy = G_FCC(x, T).

        Searched in [T_low, T_high] (default up to the pure-Fe A3); NaN if no crossing.
        """
        if T_high is None:
            T_high = self.pure_fe_transition()
        xa = np.asarray(x, float)
        out = np.empty(xa.size)
        for i, xi in enumerate(xa.ravel()):
            f = lambda t: K.delta_g(self.bcc, self.fcc, xi, t) + stored_energy
            fl, fh = f(T_low), f(T_high)
            out[i] = brentq(f, T_low, T_high, xtol=1e-10, rtol=1e-15) if fl * fh < 0 else math.nan
        return _scalar_or_array(out, xa.shape)

    def nucleation_driving_force(self, x: ArrayLike, T: ArrayLike):
        """Parallel-tangent driving force for nucleating ferrite in austenite of composition x.

        The nucleus composition x_n has dG_α/dx(x_n) = dG_γ/dx(x); the driving force is the
        distance of G_α(x_n) below the tangent to G_γ at x, ΔG_m = μ_Fe^α(x_n) − μ_Fe^γ(x)
        (per mole of atoms; also equals G_α(x_n) − G_γ(x) − (x_n − x)·dG_γ/dx).
        Numba kernel: :func:`mesosteel.thermo.kernels.nucleation_driving_force_m`.

        Returns
        -------
        (dG_m [J/mol], x_n)
        """
        name, xf, Tf, shape = self._prepare("FCC_A1", x, T)
        dg = np.empty(xf.size)
        xn = np.empty(xf.size)
        K._nucleation_arrays(self.bcc, self.fcc, xf, Tf, dg, xn)
        return _scalar_or_array(dg, shape), _scalar_or_array(xn, shape)
