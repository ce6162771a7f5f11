"""The Fe–C phase diagram (thesis Figs 2.4, 2.5, 2.7): lines, CSV and matplotlib figures.

Lines are computed with the common-tangent solvers of :class:`mesosteel.thermo.FeC`;
the diagram is the Fe–Fe₃C one (graphite suspended), plus the metastable α/γ extension
below the eutectoid and the T0 / T0′ lines.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from . import kernels as K
from .fec import BAINITE_STORED_ENERGY, FeC


def _tangent(db: FeC, P1, P2, T, hi=0.45):
    return db._tangent(P1, P2, T, 1e-250, hi)


def invariants(db: FeC) -> dict[str, tuple[float, ...]]:
    """Invariant reactions of the Fe–Fe₃C system.

    Returns a dict: ``eutectoid`` (T, x_α, x_γ), ``eutectic`` (T, x_γ, x_L) for
    L → γ + Fe₃C, ``peritectic`` (T, x_δ, x_γ, x_L) for δ + L → γ, and the pure-Fe
    temperatures ``A3`` (α/γ), ``A4`` (γ/δ), ``melting`` (δ/L), and the congruent
    melting of cementite ``cementite_melting``, each in K.
    """
    out: dict[str, tuple[float, ...]] = {"eutectoid": db.eutectoid()}
    a3 = db.pure_fe_transition()
    a4 = db.pure_fe_transition(1500.0, 1800.0)
    tm = brentq(lambda T: K.gibbs_m(db.bcc, 0.0, T) - K.gibbs_m(db.liquid, 0.0, T), 1700.0, 1900.0,
                xtol=1e-10)

    def eut(T):
        xg, xl = _tangent(db, db.fcc, db.liquid, T)
        _, mfe, mc, _ = K.g_mu_d2(db.liquid, xl, T)
        return 0.75 * mfe + 0.25 * mc - db.gibbs("CEMENTITE", None, T)

    TE = brentq(eut, 1300.0, 1500.0, xtol=1e-8)
    xg, xl = _tangent(db, db.fcc, db.liquid, TE)
    out["eutectic"] = (TE, xg, xl)

    def per(T):
        xd, xl = _tangent(db, db.bcc, db.liquid, T)
        _, mfe, mc, _ = K.g_mu_d2(db.liquid, xl, T)
        xg = K.x_from_mu_c(db.fcc, mc, T)
        return K.mu_fe(db.fcc, xg, T) - mfe

    Tp = brentq(per, a4 + 1.0, tm - 1.0, xtol=1e-8)
    xd, xl = _tangent(db, db.bcc, db.liquid, Tp)
    xg = K.x_from_mu_c(db.fcc, K.mu_c(db.liquid, xl, Tp), Tp)
    out["peritectic"] = (Tp, xd, xg, xl)
    # congruent (metastable) melting of cementite: G_L(0.25) = G_cem
    out["cementite_melting"] = (brentq(
        lambda T: K.gibbs_m(db.liquid, 0.25, T) - db.gibbs("CEMENTITE", None, T),
        TE, 2500.0, xtol=1e-8),)
    out["A3"] = (a3,)
    out["A4"] = (a4,)
    out["melting"] = (tm,)
    return out


def lines(db: FeC | None = None, n: int = 60, T_min: float = 600.0,
          stored_energy: float = BAINITE_STORED_ENERGY) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """All lines of the diagram as ``{name: (T [K], x_C [mole fraction])}``.

    ``n`` points per line; ``stored_energy`` [J/mol of atoms] sets T0′.
    """
    db = db or FeC()
    inv = invariants(db)
    Te, xae, xge = inv["eutectoid"]
    TE, xgE, xlE = inv["eutectic"]
    Tp, xdp, xgp, xlp = inv["peritectic"]
    a3, a4, tm = inv["A3"][0], inv["A4"][0], inv["melting"][0]
    L: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    T = np.linspace(Te, a3 - 1e-6, n)
    xa, xg = db.alpha_gamma_boundary(T)
    L["alpha/alpha+gamma"] = (T, xa)
    L["gamma/alpha+gamma"] = (T, xg)
    T = np.linspace(T_min, Te, n)
    xa, xg = db.alpha_gamma_boundary(T)
    L["alpha/alpha+gamma (metastable)"] = (T, xa)
    L["gamma/alpha+gamma (metastable)"] = (T, xg)
    L["alpha/alpha+Fe3C"] = (T, db.alpha_cementite_boundary(T))
    T = np.linspace(Te, TE, n)
    L["gamma/gamma+Fe3C (Acm)"] = (T, db.gamma_cementite_boundary(T))

    T = np.linspace(a4 + 1e-6, Tp, n)
    pairs = [_tangent(db, db.bcc, db.fcc, t) for t in T]
    L["delta/delta+gamma"] = (T, np.array([p[0] for p in pairs]))
    L["gamma/delta+gamma"] = (T, np.array([p[1] for p in pairs]))
    T = np.linspace(Tp, tm - 1e-6, n)
    pairs = [_tangent(db, db.bcc, db.liquid, t) for t in T]
    L["delta/delta+L (solidus)"] = (T, np.array([p[0] for p in pairs]))
    L["L/delta+L (liquidus)"] = (T, np.array([p[1] for p in pairs]))
    T = np.linspace(TE, Tp, n)
    pairs = [_tangent(db, db.fcc, db.liquid, t) for t in T]
    L["gamma/gamma+L (solidus)"] = (T, np.array([p[0] for p in pairs]))
    L["L/gamma+L (liquidus)"] = (T, np.array([p[1] for p in pairs]))
    Tcm = inv["cementite_melting"][0]
    T = np.linspace(TE, Tcm - 1e-6, n)
    L["L/L+Fe3C (liquidus)"] = (T, np.array([db._solution_stoich(db.liquid, "CEMENTITE", t, 0.25)
                                             for t in T]))
    L["eutectoid"] = (np.array([Te, Te]), np.array([xae, 0.25]))
    L["eutectic"] = (np.array([TE, TE]), np.array([xgE, 0.25]))
    L["peritectic"] = (np.array([Tp, Tp]), np.array([xdp, xlp]))
    L["Fe3C"] = (np.array([T_min, Tcm]), np.array([0.25, 0.25]))

    T = np.linspace(T_min, a3 - 1e-6, n)
    L["T0"] = (T, db.t0(T))
    L["T0' (stored energy %g J/mol)" % stored_energy] = (T, db.t0(T, stored_energy))
    return L


def write_csv(path: str | Path, data: dict[str, tuple[np.ndarray, np.ndarray]]) -> Path:
    """Write lines in long format: columns ``line, T_K, x_C``."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["line", "T_K", "x_C"])
        for name, (T, x) in data.items():
            for t, xc in zip(T, x):
                if math.isfinite(xc):
                    w.writerow([name, f"{t:.12g}", f"{xc:.12e}"])
    return path


_M_C, _M_FE = 12.011, 55.845  # g/mol


def _x_to_wt(x):
    x = np.asarray(x, float)
    return 100.0 * _M_C * x / (_M_C * x + _M_FE * (1.0 - x))


def _wt_to_x(w):
    w = np.asarray(w, float) / 100.0
    return (w / _M_C) / (w / _M_C + (1.0 - w) / _M_FE)


def _style(name: str) -> dict:
    if name.startswith("T0'"):
        return dict(color="tab:green", ls="--", lw=1.2)
    if name == "T0":
        return dict(color="tab:red", ls="--", lw=1.2)
    if "metastable" in name:
        return dict(color="tab:blue", ls=":", lw=1.2)
    return dict(color="k", ls="-", lw=1.0)


def plot_diagram(data: dict[str, tuple[np.ndarray, np.ndarray]], path: str | Path,
                 dpi: int = 110) -> Path:
    """Draw the diagram (full Fe–Fe₃C at left, the α/γ corner with T0/T0′ at right)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.6))
    for ax, (xlim, ylim) in zip(axes, [((0, 0.27), (600, 1850)), ((0, 0.1), (600, 1200))]):
        labelled = set()
        for name, (T, x) in data.items():
            st = _style(name)
            key = ("T0'" if name.startswith("T0'") else name if name == "T0"
                   else "metastable α/γ" if "metastable" in name else "Fe–Fe₃C")
            lab = None if key in labelled else key
            labelled.add(key)
            ax.plot(x, T, label=lab, **st)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_xlabel("C mole fraction $x_C$")
        ax.set_ylabel("T [K]")
        ax.grid(alpha=0.3)
    axes[0].set_title("Fe–C (Gustafson 1985), cementite stable")
    axes[1].set_title("α/γ corner, T0 and T0′")
    axes[0].text(0.003, 1000, "α", fontsize=11)
    axes[0].text(0.04, 1250, "γ", fontsize=11)
    axes[0].text(0.12, 1650, "L", fontsize=11)
    axes[0].text(0.12, 850, "α + Fe₃C", fontsize=9)
    axes[1].legend(loc="upper right", fontsize=8)
    for ax in axes:
        sec = ax.secondary_xaxis("top", functions=(_x_to_wt, _wt_to_x))
        sec.set_xlabel("wt% C", fontsize=8)
        sec.tick_params(labelsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def plot_tangent(db: FeC, T: float, path: str | Path, dpi: int = 110) -> tuple[float, float]:
    """Fig. 2.5: G of ferrite and austenite at T and their common tangent.

    Left: the Gibbs energies per mole of atoms with the tangent; right: the same minus the
    tangent line, which makes the two touching points visible. Returns (x_α, x_γ).
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xa, xg = db.alpha_gamma_boundary(T)
    if not math.isfinite(xa):
        raise ValueError(f"no α+γ field at T = {T} K (needs T below {db.pure_fe_transition():.2f} K)")
    mfe, mc = db.chemical_potentials("FCC_A1", xg, T)
    xmax = min(0.45, max(2.0 * xg, 0.02))
    x = np.linspace(1e-6, xmax, 400)
    ga = db.gibbs("BCC_A2", x, T)
    gg = db.gibbs("FCC_A1", x, T)
    tangent = (1 - x) * mfe + x * mc
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    ax = axes[0]
    ax.plot(x, ga, label="ferrite (BCC_A2)")
    ax.plot(x, gg, label="austenite (FCC_A1)")
    ax.plot(x, tangent, "k:", label="common tangent")
    ax.plot([xa, xg], [(1 - xa) * mfe + xa * mc, (1 - xg) * mfe + xg * mc], "ko")
    ax.set_xlabel("C mole fraction $x_C$")
    ax.set_ylabel("G [J per mole of atoms]")
    ax.set_title(f"T = {T:.2f} K")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(x, ga - tangent, label="ferrite − tangent")
    ax.plot(x, gg - tangent, label="austenite − tangent")
    ax.axhline(0.0, color="k", ls=":")
    ax.plot([xa, xg], [0, 0], "ko")
    ax.annotate(f"$x_α$ = {xa:.3e}", (xa, 0), textcoords="offset points", xytext=(8, 12), fontsize=8)
    ax.annotate(f"$x_γ$ = {xg:.4f}", (xg, 0), textcoords="offset points", xytext=(-20, 12), fontsize=8)
    ax.set_ylim(-100, 400)
    ax.set_xlabel("C mole fraction $x_C$")
    ax.set_ylabel("G − tangent [J/mol]")
    ax.legend(fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(Path(path), dpi=dpi)
    plt.close(fig)
    return xa, xg


def steel_lines(steel, T_min: float = 450.0, T_max: float = 1150.0, n: int = 36,
                stored_energy: float = BAINITE_STORED_ENERGY) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Lines of a multicomponent steel (:class:`mesosteel.thermo.Steel`) against carbon at
    its substitutional ratios: T0, T0′ and the para-equilibrium α/γ boundaries."""
    T = np.linspace(T_min, T_max, n)
    xa, xg = steel.pe_boundaries(T)
    return {"PE alpha/(alpha+gamma)": (T, xa), "PE (alpha+gamma)/gamma": (T, xg),
            "T0": (T, steel.t0(T)),
            "T0' (stored energy %g J/mol)" % stored_energy: (T, steel.t0(T, stored_energy))}


def plot_steel(data: dict[str, tuple[np.ndarray, np.ndarray]], path: str | Path, title: str,
               x_steel: float | None = None, marks: dict[str, float] | None = None,
               dpi: int = 110) -> Path:
    """Draw :func:`steel_lines` (carbon mole fraction on x, T on y), the steel's carbon as a
    vertical line and temperatures ``marks`` (name → K) as points on it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for name, (T, x) in data.items():
        style = _style(name) if name.startswith("T0") else dict(color="tab:blue" if "/gamma" in name else "k", lw=1.2)
        ax.plot(x, T, label=name, **style)
    if x_steel is not None:
        ax.axvline(x_steel, color="0.6", lw=0.8)
        for i, (name, T) in enumerate((marks or {}).items()):
            if math.isfinite(T):
                ax.plot([x_steel], [T], "o", ms=4, color=f"C{i + 3}", label=f"{name} = {T:.0f} K")
    ax.set_xlabel("carbon mole fraction (substitutional ratios of the steel)")
    ax.set_ylabel("T [K]")
    ax.set_xlim(0, max(0.1, 1.2 * (x_steel or 0)))
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
