"""Print the mesosteel-vs-pycalphad comparison table of docs/validation.md (thermodynamics).

    PYTHONPATH=src python3 tests/thermo/thermo_pycalphad_report.py

Same references as tests/thermo/test_thermo_pycalphad.py (computed by pycalphad here), on the
test grids and on a finer one (x: 40 log-spaced values in [1e-5, 0.05], T: 25 values in
[600, 1200] K; boundaries every 20 K from 700 to 1180 K).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parent))
import test_thermo_pycalphad as tp  # noqa: E402

from mesosteel.thermo import FeC  # noqa: E402


class _Fix:
    pass


def main() -> None:
    pyc = tp.pyc.__wrapped__()
    db = FeC()
    X = np.geomspace(1e-5, 0.05, 40)
    T = np.linspace(600.0, 1200.0, 25)
    rows = []
    for phase in ("BCC_A2", "FCC_A1"):
        a, b = tp.SITES[phase]
        y = tp._site(phase, X)
        pts = np.column_stack([np.ones_like(y), y, 1.0 - y])
        res = tp.calculate(pyc["dbf"], tp.COMPS, phase, T=T, P=tp.P0, N=1, points=pts, model=pyc["models"])
        g_ref = res.GM.values.reshape(len(T), len(X))
        g = db.gibbs(phase, X[None, :], T[:, None])
        xx, TT = np.meshgrid(X, T)
        yy = tp._site(phase, xx)
        ref = np.array([pyc["derivs"][phase]([t, yv]) for t, yv in zip(TT.ravel(), yy.ravel())])
        gm, d1, d2 = ref.T.reshape(3, *xx.shape)
        dydx = a / (b * (1 - xx) ** 2)
        d2ydx2 = 2 * a / (b * (1 - xx) ** 3)
        dgdx = d1 * dydx
        mu_c_ref = gm + (1 - xx) * dgdx
        mu_fe_ref = gm - xx * dgdx
        d2_ref = d2 * dydx**2 + d1 * d2ydx2
        mfe, mc = db.chemical_potentials(phase, xx, TT)
        rows.append((f"G {phase} [J/mol]", np.max(np.abs(g - g_ref))))
        rows.append((f"mu_C {phase} [J/mol]", np.max(np.abs(mc - mu_c_ref))))
        rows.append((f"mu_Fe {phase} [J/mol]", np.max(np.abs(mfe - mu_fe_ref))))
        rows.append((f"d2G/dx2 {phase} (relative)", np.max(np.abs(db.d2gibbs(phase, xx, TT) / d2_ref - 1))))
    da = dg = 0.0
    for t in np.arange(700.0, 1181.0, 20.0):
        xa, xg = db.alpha_gamma_boundary(t)
        ra, rg, _ = tp._pyc_two_phase(pyc, t, np.sqrt(xa * xg))
        da, dg = max(da, abs(xa - ra)), max(dg, abs(xg - rg))
    rows.append(("x_alpha of alpha/gamma, 700-1180 K", da))
    rows.append(("x_gamma of alpha/gamma, 700-1180 K", dg))

    def h(t):
        _, _, mu = tp._pyc_two_phase(pyc, t, 0.01)
        gc = tp.calculate(pyc["dbf"], tp.COMPS, "CEMENTITE", T=t, P=tp.P0, N=1,
                          model=pyc["models"]).GM.values.ravel()[0]
        return 0.25 * mu[0] + 0.75 * mu[1] - gc

    Tref = brentq(h, 990.0, 1010.0, xtol=1e-9)
    Te, xa, xg = db.eutectoid()
    ra, rg, _ = tp._pyc_two_phase(pyc, Te, 0.01)
    rows.append((f"eutectoid T [K] (pycalphad {Tref:.4f})", abs(Te - Tref)))
    rows.append((f"eutectoid x_alpha, x_gamma (pycalphad {ra:.4e}, {rg:.6f})", max(abs(xa - ra), abs(xg - rg))))
    from mesosteel.thermo.diagram import invariants

    def eqL(t):
        res = tp.equilibrium(pyc["dbf"], tp.COMPS, ["FCC_A1", "LIQUID"],
                             {tp.v.T: t, tp.v.P: tp.P0, tp.v.N: 1, tp.v.X("C"): 0.12}, model=pyc["models"])
        ph = list(res.Phase.values.squeeze())
        xs = res.X.sel(component="C").values.squeeze()
        return res.MU.values.squeeze(), xs[ph.index("FCC_A1")], xs[ph.index("LIQUID")]

    def hE(t):
        gc = tp.calculate(pyc["dbf"], tp.COMPS, "CEMENTITE", T=t, P=tp.P0, N=1,
                          model=pyc["models"]).GM.values.ravel()[0]
        mu = eqL(t)[0]
        return 0.25 * mu[0] + 0.75 * mu[1] - gc

    TEref = brentq(hE, 1400.0, 1440.0, xtol=1e-9)
    TE, xgE, xlE = invariants(db)["eutectic"]
    _, rg, rl = eqL(TE)
    rows.append((f"eutectic T [K] (pycalphad {TEref:.4f})", abs(TE - TEref)))
    rows.append((f"eutectic x_gamma, x_L (pycalphad {rg:.6f}, {rl:.6f})", max(abs(xgE - rg), abs(xlE - rl))))
    print("| quantity | max abs deviation |")
    print("| --- | --- |")
    for name, val in rows:
        print(f"| {name} | {val:.2e} |")


if __name__ == "__main__":
    main()
