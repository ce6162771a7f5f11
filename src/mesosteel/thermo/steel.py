"""A multicomponent steel from a TDB: para-equilibrium α/γ thermodynamics (``Steel``).

Owns compositions (wt% or mole fractions, balance Fe), the para-equilibrium kernels of
ferrite (BCC_A2), austenite (FCC_A1) and cementite for that composition
(:mod:`mesosteel.thermo.paraeq`), and what a steel user asks first: T0, T0′, the
para-equilibrium α/γ boundaries, the parallel-tangent nucleation driving force, Bs and Ms
(the criteria themselves live in :mod:`mesosteel.thermo.transform`).

Bases as for binary Fe–C (:mod:`mesosteel.thermo.fec`): G per mole of atoms, μ_C per mole of
carbon, μ_M per mole of substitutional atoms, x the carbon mole fraction, T in K. Only carbon
moves (para-equilibrium): the ratios of the substitutional elements are those of the steel.

>>> s = Steel("C=0.79,Si=1.59,Mn=1.94,Cr=1.33,Mo=0.30,V=0.02", unit="wt%")   # doctest: +SKIP
>>> s.t0_temperature(s.x_c, stored_energy=400.0)                             # doctest: +SKIP
"""
from __future__ import annotations

import math
from importlib import resources
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from . import paraeq as pe
from .constants import BAINITE_STORED_ENERGY, MOLAR_VOLUME_M3
from .tdb import STEEL_ELEMENTS, TDBError, steel_tdb, summary

#: The default database: the steel subset of LibreCalphad's MF Steel shipped with the package.
DEFAULT_TDB = "mf-steel-steel.tdb"
ALPHA, GAMMA = "BCC_A2", "FCC_A1"
CEMENTITE_NAMES = ("CEMENTITE_D011", "CEMENTITE")


def default_tdb() -> Path:
    return Path(str(resources.files("mesosteel.thermo") / "data" / DEFAULT_TDB))


def parse_composition(text: str | dict) -> dict[str, float]:
    """``"C=0.79,Si=1.59"`` or a dict → {ELEMENT: value} (upper-case symbols)."""
    if isinstance(text, dict):
        items = text.items()
    else:
        items = []
        for part in str(text).replace(";", ",").split(","):
            if not part.strip():
                continue
            if "=" not in part:
                raise TDBError(f"composition: {part.strip()!r} is not ELEMENT=VALUE")
            k, v = part.split("=", 1)
            items.append((k, v))
    out: dict[str, float] = {}
    for k, v in items:
        el = str(k).strip().upper()
        try:
            val = float(v)
        except (TypeError, ValueError):
            raise TDBError(f"composition: {el}={v!r} is not a number") from None
        if not math.isfinite(val) or val < 0:
            raise TDBError(f"composition: {el}={v} must be a finite number >= 0")
        out[el] = out.get(el, 0.0) + val
    return out


class Steel:
    """A steel of fixed substitutional composition, carbon free to move (para-equilibrium).

    Parameters
    ----------
    composition
        ``"C=0.79,Si=1.59,Mn=1.94"`` or ``{"C": 0.79, ...}``; Fe is the balance.
    unit
        ``"wt%"`` (mass percent) or ``"mole"`` (mole fractions).
    tdb
        TDB file; ``None``: the shipped steel subset of MF Steel. A large database is reduced
        to its steel subset once (:func:`mesosteel.thermo.tdb.steel_tdb`).

    Attributes
    ----------
    x : dict
        Mole fractions of every element (Fe included).
    x_c : float
        Carbon mole fraction of the steel.
    alpha, gamma : numpy.ndarray
        Packed kernel vectors of ferrite and austenite (:func:`mesosteel.thermo.paraeq.g_mu_d2`).
    cementite : numpy.ndarray or None
        The same for cementite where the database has it (``cementite_error`` says why not);
        built on first use.
    """

    def __init__(self, composition, unit: str = "wt%", tdb: str | Path | None = None):
        try:
            self.tdb_path = default_tdb() if tdb is None else steel_tdb(tdb, STEEL_ELEMENTS)
        except TDBError as err:
            msg = str(err)
            raise TDBError(msg if msg.startswith("--tdb") else f"--tdb {tdb}: {msg}") from None
        try:
            self.db_summary = summary(self.tdb_path)
        except TDBError as err:  # name the user's file, not its cached subset
            raise TDBError(str(err).replace(str(self.tdb_path), str(tdb))) from None
        comp = parse_composition(composition)
        known = set(self.db_summary["elements"])
        unknown = sorted(set(comp) - known)
        if unknown:
            raise TDBError(f"composition: element {', '.join(unknown)} is not in the TDB "
                           f"{Path(self.tdb_path).name} (it has {', '.join(sorted(known))})")
        unit = unit.lower().replace(" ", "")
        if unit in ("wt%", "wt", "mass%"):
            total = sum(v for k, v in comp.items() if k != "FE")
            if total >= 100.0:
                raise TDBError(f"composition: alloying elements sum to {total:g} wt% (must be < 100)")
            comp.setdefault("FE", 0.0)
            comp["FE"] = 100.0 - total
            m = self.db_summary["masses"]
            moles = {k: v / m[k] for k, v in comp.items()}
            s = sum(moles.values())
            self.x = {k: v / s for k, v in moles.items()}
        elif unit in ("mole", "mol", "x", "molefraction"):
            total = sum(v for k, v in comp.items() if k != "FE")
            if total >= 1.0:
                raise TDBError(f"composition: mole fractions sum to {total:g} (must be < 1)")
            comp["FE"] = 1.0 - total
            self.x = comp
        else:
            raise TDBError(f"--unit {unit!r}: use wt% or mole")
        self.x = {k: float(v) for k, v in self.x.items() if v > 0 or k == "C"}
        self.x.setdefault("C", 0.0)
        self.x_c = self.x["C"]
        for ph in (ALPHA, GAMMA):
            if ph not in self.db_summary["phases"]:
                raise TDBError(f"--tdb {Path(self.tdb_path).name}: phase {ph} is missing")
        self.packed = {}
        for ph in (ALPHA, GAMMA):
            self.packed[ph] = self._pack(ph)
        self.alpha, self.gamma = self.packed[ALPHA], self.packed[GAMMA]
        self._cementite = None

    def _cementite_pack(self):
        """(vector or None, error or None) of cementite, built on first use."""
        if self._cementite is None:
            cem = next((c for c in CEMENTITE_NAMES if c in self.db_summary["phases"]), None)
            if cem is None:
                self._cementite = (None, "the TDB has no cementite phase")
            else:
                try:
                    self._cementite = (self._pack(cem), None)
                    self.packed["CEMENTITE"] = self._cementite[0]
                except TDBError as err:
                    self._cementite = (None, str(err))
        return self._cementite

    @property
    def cementite(self):
        """Packed kernel vector of cementite, or None (then :attr:`cementite_error` says why)."""
        return self._cementite_pack()[0]

    @property
    def cementite_error(self):
        return self._cementite_pack()[1]

    def _pack(self, phase: str) -> np.ndarray:
        # one template per phase and database, of all its substitutional elements: absent
        # ones have site fraction 0 and drop out exactly, so every steel reuses the cache
        els = [e for e in self.db_summary["phases"][phase][0] if e in STEEL_ELEMENTS]
        try:
            tpl = pe.template(self.tdb_path, phase, els)
        except TDBError:  # a defect in another element's part: this steel's elements only
            tpl = pe.template(self.tdb_path, phase, [e for e in self.x if e != "C"])
        return pe.pack(tpl, {e: v for e, v in self.x.items() if e != "C"})

    # ------------------------------------------------------------------ properties
    def phase(self, phase: str) -> np.ndarray:
        key = phase.upper()
        key = {"ALPHA": ALPHA, "FERRITE": ALPHA, "BCC": ALPHA, "GAMMA": GAMMA, "AUSTENITE": GAMMA,
               "FCC": GAMMA, "CEM": "CEMENTITE"}.get(key, key)
        if key == "CEMENTITE" and self.cementite is None:
            raise TDBError(f"cementite: {self.cementite_error}")
        if key not in self.packed:
            raise TDBError(f"unknown phase {phase!r}: use BCC_A2, FCC_A1 or CEMENTITE")
        return self.packed[key]

    def properties(self, phase: str, x, T):
        """(G_m, μ_M, μ_C, d²G_m/dx²) arrays of a phase at carbon mole fraction x and T [K]."""
        P = self.phase(phase)
        xa, Ta = np.broadcast_arrays(np.asarray(x, float), np.asarray(T, float))
        xf = np.ascontiguousarray(xa, dtype=float).ravel()
        Tf = np.ascontiguousarray(Ta, dtype=float).ravel()
        if np.any(Tf <= 0) or not np.all(np.isfinite(Tf)):
            raise ValueError("temperature T must be finite and > 0 K")
        xmax = P[pe.H_B] / (P[pe.H_A] + P[pe.H_B])
        if np.any(xf < 0) or np.any(xf >= xmax):
            raise ValueError(f"x must lie in [0, {xmax:g}) for {phase}")
        out = np.empty((4, xf.size))
        pe.eval_arrays(P, xf, Tf, out)
        res = out.reshape((4,) + xa.shape)
        return tuple(float(r) if r.ndim == 0 else r for r in res)

    def gibbs(self, phase, x, T):
        """G_m [J per mole of atoms]."""
        return self.properties(phase, x, T)[0]

    def mu_c(self, phase, x, T):
        """Carbon chemical potential μ_C [J/mol]."""
        return self.properties(phase, x, T)[2]

    def d2gibbs(self, phase, x, T):
        """d²G_m/dx_C² [J/mol of atoms] at fixed substitutional ratios."""
        return self.properties(phase, x, T)[3]

    def delta_g(self, x, T):
        """G_α − G_γ at the same composition [J per mole of atoms] (a diffusionless change)."""
        return self.gibbs(ALPHA, x, T) - self.gibbs(GAMMA, x, T)

    def driving_force(self, x, T, molar_volume: float = MOLAR_VOLUME_M3):
        """Chemical driving force K = (G_α − G_γ)/V_m [J/m³] of the diffusionless change, ΔG
        per mole of substitutional atoms (the analogue of per mole of Fe) over V_m [m³ per
        mole of substitutional atoms]; what a martensite case takes as K(T)."""
        if not molar_volume > 0.0:
            raise ValueError("molar_volume must be > 0 [m³ per mole of substitutional atoms]")
        return self.delta_g(x, T) / ((1.0 - np.asarray(x, float)) * molar_volume)

    # ------------------------------------------------------------------ scalar helpers
    def _dg(self, x: float, T: float) -> float:
        ga = pe.g_mu_d2(self.alpha, x, T)[0]
        gg = pe.g_mu_d2(self.gamma, x, T)[0]
        return ga - gg

    def _x_at_mu(self, P, muc: float, T: float) -> float:
        """x of a phase with μ_C = muc (μ_C rises monotonically with x)."""
        return pe.x_at(P, muc, T, 0)

    # ------------------------------------------------------------------ T0, T0', PE, ΔG_m
    def t0(self, T, stored_energy: float = 0.0):
        """Carbon mole fraction x_T0 with G_α(x) + E = G_γ(x) at T [K] (E: J/mol; 400 → T0′)."""
        Ta = np.atleast_1d(np.asarray(T, float))
        out = np.full(Ta.size, math.nan)
        xmax = math.log(0.2)
        for i, t in enumerate(Ta.ravel()):
            f = lambda z: self._dg(math.exp(z), t) + stored_energy
            zl = math.log(1e-8)
            if f(zl) * f(xmax) < 0:
                out[i] = math.exp(brentq(f, zl, xmax, xtol=1e-14, rtol=1e-14))
        out = out.reshape(np.shape(T))
        return float(out) if out.ndim == 0 else out

    def t0_temperature(self, x=None, stored_energy: float = 0.0, T_low: float = 200.0,
                       T_high: float = 1300.0):
        """T0 (or T0′ with stored_energy = 400 J/mol) [K] at carbon mole fraction x
        (default the steel's); NaN if ΔG + E does not change sign in [T_low, T_high]."""
        xs = np.atleast_1d(np.asarray(self.x_c if x is None else x, float))
        out = np.full(xs.size, math.nan)
        for i, xi in enumerate(xs.ravel()):
            f = lambda t: self._dg(xi, t) + stored_energy
            if f(T_low) * f(T_high) < 0:
                out[i] = brentq(f, T_low, T_high, xtol=1e-10, rtol=1e-14)
        out = out.reshape(np.shape(self.x_c if x is None else x))
        return float(out) if out.ndim == 0 else out

    def pe_boundaries(self, T):
        """Para-equilibrium α/γ boundaries (x_α, x_γ) at T [K]: common tangent in carbon at
        fixed substitutional ratios (equal μ_C and equal μ_M); NaN outside the α+γ field."""
        Ta = np.atleast_1d(np.asarray(T, float))
        xa = np.full(Ta.size, math.nan)
        xg = np.full(Ta.size, math.nan)
        for i, t in enumerate(Ta.ravel()):
            def h(z):
                x2 = math.exp(z)
                g2, m2, c2, _ = pe.g_mu_d2(self.gamma, x2, t)
                x1 = self._x_at_mu(self.alpha, c2, t)
                return pe.g_mu_d2(self.alpha, x1, t)[1] - m2

            zl, zh = math.log(1e-9), math.log(0.3)
            try:
                hl, hh = h(zl), h(zh)
            except ValueError:
                continue
            if np.isfinite(hl) and np.isfinite(hh) and hl * hh < 0:
                z = brentq(h, zl, zh, xtol=1e-14, rtol=1e-14, maxiter=200)
                xg[i] = math.exp(z)
                xa[i] = self._x_at_mu(self.alpha, pe.g_mu_d2(self.gamma, xg[i], t)[2], t)
        shape = np.shape(T)
        xa, xg = xa.reshape(shape), xg.reshape(shape)
        return (float(xa), float(xg)) if xa.ndim == 0 else (xa, xg)

    def nucleation_driving_force(self, x=None, T=700.0):
        """Parallel-tangent driving force (ΔG_m [J/mol of atoms], x_n) for ferrite nucleating in
        austenite of carbon x (default the steel's): dG_α/dx(x_n) = dG_γ/dx(x), ΔG_m =
        μ_M^α(x_n) − μ_M^γ(x) (para-equilibrium: the substitutional ratio is kept)."""
        xs, Ts = np.broadcast_arrays(np.asarray(self.x_c if x is None else x, float), np.asarray(T, float))
        dg = np.full(xs.size, math.nan)
        xn = np.full(xs.size, math.nan)
        for i, (xi, t) in enumerate(zip(xs.ravel(), Ts.ravel())):
            dg[i], xn[i] = pe.nucleation_driving_force(self.alpha, self.gamma, float(xi), float(t))
        dg, xn = dg.reshape(xs.shape), xn.reshape(xs.shape)
        return (float(dg), float(xn)) if dg.ndim == 0 else (dg, xn)

    def bainite_start(self, stored_energy: float = BAINITE_STORED_ENERGY):
        """Bs [K] by the thesis' criteria (:func:`mesosteel.thermo.transform.bainite_start`)."""
        from .transform import bainite_start

        return bainite_start(self, self.x_c, stored_energy=stored_energy)

    def martensite_start(self, mtype: str | None = None, model: dict | None = None):
        """(Ms [K], type): ΔG^{γ→α}(Ms) = −W_crit (:mod:`mesosteel.thermo.ms`); ``mtype``
        ``"lath"``/``"plate"``, or None for the higher of the two."""
        from .ms import ms_of

        return ms_of(self, model=model, mtype=mtype)

    def __repr__(self) -> str:
        comp = ", ".join(f"{k}={v:.4g}" for k, v in sorted(self.x.items()))
        return f"Steel(mole fractions: {comp}; {Path(self.tdb_path).name})"


# ---------------------------------------------------------------------- fixed-T Fe–C layout
def fec_vector(P: np.ndarray, T: float) -> np.ndarray:
    """A phase of a steel (packed vector ``P`` of :mod:`mesosteel.thermo.paraeq`) rewritten
    at one temperature T [K] in the layout of the binary Fe–C kernels
    (:mod:`mesosteel.thermo.database`), so that :func:`mesosteel.thermo.kernels.fixed_T_coeffs`
    and the ``*_fixed_T`` kernels evaluate the steel unchanged.

    At fixed T and fixed substitutional ratios the formula-unit energy is G_f(y) = Σ_k c_k y^k
    + RT·a·Σ y_i ln y_i + bRT·[y ln y + (1−y) ln(1−y)] + G_mag(y). A polynomial of degree
    ≤ 4 is exactly (1−y)G0 + yG1 + y(1−y)[L0 + L1(2y−1) + L2(2y−1)²] (G0 = c_0,
    G1 = Σ c_k, L from the quotient by y(1−y)); the constant substitutional entropy goes into
    both end members; T_C and β linear in y are the Fe–C form (1−y)·v_Va + y·v_C. The vector
    has one temperature range with constant coefficients: it is valid at T only.
    Raises :class:`TDBError` where the phase does not fit (degree > 4, T_C or β not linear in
    y, temperature-dependent T_C or β).
    """
    from . import database as D

    T = float(T)
    Q = pe.at_temperature(P, T)
    H = Q[:pe.HEADER]
    c = []
    for f in range(3):
        K = int(H[pe.H_K + f])
        o = int(H[pe.H_OFF + f])
        c.append(Q[o:o + K * pe.ROW].reshape(K, pe.ROW)[:, 1].copy())
    g = np.zeros(5)
    if c[0].size > 5:
        raise TDBError(f"the energy of this phase is of degree {c[0].size - 1} in the carbon site "
                       "fraction; the fixed-temperature kernels take at most 4")
    g[:c[0].size] = c[0]
    mag = []
    for f in (1, 2):
        v = np.zeros(4)
        v[:c[f].size] = c[f][:4]
        if c[f].size > 4 or np.any(v[2:] != 0.0):
            raise TDBError("the Curie temperature or magnetic moment of this phase is not linear in the "
                           "carbon site fraction; the fixed-temperature kernels need it linear")
        mag.append((v[0], v[0] + v[1]))
    if not H[pe.H_MAG]:
        mag = [(0.0, 0.0), (0.0, 0.0)]
    # quotient q(y) of P(y) − (1−y)c0 − y P(1) by y(1−y): −Σ_{k≥2} c_k (1 + y + … + y^(k−2))
    q = np.zeros(3)
    for k in range(2, 5):
        q[:k - 1] -= g[k]
    const = H[pe.H_R] * T * H[pe.H_SSUB]          # RT·a·Σ y_i ln y_i
    P_out = np.zeros(D.PACKED_SIZE)
    P_out[D.I_MODEL] = D.MODEL_INTERSTITIAL
    P_out[D.I_A], P_out[D.I_B], P_out[D.I_R] = H[pe.H_A], H[pe.H_B], H[pe.H_R]
    P_out[D.I_P] = _structure_factor(H) if H[pe.H_MAG] else 1.0
    P_out[D.I_AFM] = H[pe.H_AFM]
    (P_out[D.I_TCVA], P_out[D.I_TCC]), (P_out[D.I_BVA], P_out[D.I_BC]) = mag
    P_out[D.I_INVA], P_out[D.I_INVB] = 1.0 / H[pe.H_A], 1.0 / H[pe.H_B]
    if H[pe.H_MAG]:
        P_out[D.I_MINVA], P_out[D.I_MC1], P_out[D.I_MC2] = H[pe.H_IA], H[pe.H_C1], H[pe.H_C2]
    b0 = P_out[D.I_BVA] if P_out[D.I_BVA] > 0 else P_out[D.I_BVA] / P_out[D.I_AFM]
    P_out[D.I_LB0] = math.log1p(b0)
    P_out[D.I_NL] = 3
    P_out[D.I_NR] = 1
    P_out[D.I_BP] = 1e300
    coeffs = (g[0] + const, g.sum() + const,                     # G0, G1
              q[0] + q[1] / 2 + q[2] / 4, q[1] / 2 + q[2] / 2, q[2] / 4)  # L0, L1, L2 (s = 2y − 1)
    for k, v in enumerate(coeffs):
        P_out[D.I_COEF + k * D.BLOCK] = v
    return P_out


def _structure_factor(H) -> float:
    """Hillert–Jarl p back from the packed 79/(140 p)."""
    return 79.0 / (140.0 * H[pe.H_C1])


class SteelAtTemperature:
    """A :class:`Steel` seen through the interface of :class:`mesosteel.thermo.FeC` at one
    temperature: ``bcc``/``fcc`` are Fe–C-layout vectors (:func:`fec_vector`) valid at ``T``
    only, for :func:`mesosteel.thermo.kernels.fixed_T_coeffs` and the fixed-T kernels; every
    other method is the steel's own (exact at any T). ``chemical_potentials`` returns
    (μ_M, μ_C) as FeC's returns (μ_Fe, μ_C)."""

    def __init__(self, steel: Steel, T: float):
        self.steel = steel
        self.T = float(T)
        self.R = pe.R_GAS
        self.bcc = fec_vector(steel.alpha, self.T)
        self.fcc = fec_vector(steel.gamma, self.T)

    def chemical_potentials(self, phase, x, T):
        """(μ_M [J/mol substitutional atoms], μ_C [J/mol C]) of a phase at x, T [K]."""
        _, mm, mc, _ = self.steel.properties(phase, x, T)
        return mm, mc

    def __getattr__(self, name):
        return getattr(self.steel, name)
