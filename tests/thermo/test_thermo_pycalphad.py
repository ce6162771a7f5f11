"""mesosteel.thermo against an independent CALPHAD code: pycalphad reading a TDB of the same
assessment (tests/data/FeC_Gustafson1985.tdb, provenance in its header).

The reference numbers are computed here, by pycalphad, never by mesosteel: G from
``pycalphad.calculate``; μ and d²G/dx² from the derivatives of pycalphad's own symbolic
model (``Model.GM``); phase boundaries from ``pycalphad.equilibrium``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pycalphad = pytest.importorskip("pycalphad")
from pycalphad import Database, Model, calculate, equilibrium  # noqa: E402
from pycalphad import variables as v  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

from mesosteel.thermo import FeC  # noqa: E402

TDB = Path(__file__).resolve().parents[1] / "data" / "FeC_Gustafson1985.tdb"
COMPS = ["FE", "C", "VA"]
P0 = 101325.0

# Grid of the comparison: x in [1e-5, 0.05], T in [600, 1200] K, kept coarse.
X_GRID = np.geomspace(1e-5, 0.05, 7)
T_GRID = np.linspace(600.0, 1200.0, 7)
SITES = {"BCC_A2": (1.0, 3.0), "FCC_A1": (1.0, 1.0)}


@pytest.fixture(scope="module")
def pyc():
    """pycalphad database, models and symbolic derivatives, built once for this module."""
    import symengine as se

    dbf = Database(str(TDB))
    models = {p: Model(dbf, COMPS, p) for p in ["BCC_A2", "FCC_A1", "LIQUID", "CEMENTITE", "GRAPHITE"]}
    derivs = {}
    for p in ("BCC_A2", "FCC_A1"):
        yc = v.SiteFraction(p, 1, "C")
        yva = v.SiteFraction(p, 1, "VA")
        yfe = v.SiteFraction(p, 0, "FE")
        gm = models[p].GM.xreplace({yva: 1 - yc, yfe: 1})  # G per mole of atoms, in y_C
        d1 = gm.diff(yc)
        d2 = d1.diff(yc)
        derivs[p] = se.Lambdify([v.T, yc], [gm, d1, d2], backend="llvm")
    return {"dbf": dbf, "models": models, "derivs": derivs}


@pytest.fixture(scope="module")
def db():
    return FeC()


def _site(phase, x):
    a, b = SITES[phase]
    return a * x / (b * (1.0 - x))


@pytest.mark.parametrize("phase", ["BCC_A2", "FCC_A1"])
def test_gibbs_matches_pycalphad_calculate(pyc, db, phase):
    y = _site(phase, X_GRID)
    points = np.column_stack([np.ones_like(y), y, 1.0 - y])  # FE : C, VA (pycalphad order)
    res = calculate(pyc["dbf"], COMPS, phase, T=T_GRID, P=P0, N=1, points=points,
                    model=pyc["models"])
    g_ref = res.GM.values.reshape(len(T_GRID), len(X_GRID))
    x_ref = res.X.sel(component="C").values.reshape(len(T_GRID), len(X_GRID))
    np.testing.assert_allclose(x_ref, np.broadcast_to(X_GRID, x_ref.shape), rtol=1e-12)
    g = db.gibbs(phase, X_GRID[None, :], T_GRID[:, None])
    # 1e-6 J/mol: the bar; float64 rounding of |G| ~ 5e4 J/mol is ~1e-11 J/mol and
    # pycalphad's 1e-9 K guard in tau = T/(T_C + 1e-9) moves G_mag by < 1e-8 J/mol.
    assert np.max(np.abs(g - g_ref)) < 1e-6


@pytest.mark.parametrize("phase", ["BCC_A2", "FCC_A1"])
def test_mu_and_curvature_match_pycalphad_model(pyc, db, phase):
    a, b = SITES[phase]
    xx, TT = np.meshgrid(X_GRID, T_GRID)
    yy = _site(phase, xx)
    ref = np.array([pyc["derivs"][phase]([t, y]) for t, y in zip(TT.ravel(), yy.ravel())])
    gm, dgdy, d2gdy2 = ref.T.reshape(3, *xx.shape)
    # change of variable y -> x: y = a x / (b (1-x)), dy/dx = a / (b (1-x)^2)
    dydx = a / (b * (1.0 - xx) ** 2)
    d2ydx2 = 2.0 * a / (b * (1.0 - xx) ** 3)
    dgdx = dgdy * dydx
    d2gdx2 = d2gdy2 * dydx**2 + dgdy * d2ydx2
    mu_c_ref = gm + (1.0 - xx) * dgdx
    mu_fe_ref = gm - xx * dgdx
    mu_fe, mu_c = db.chemical_potentials(phase, xx, TT)
    assert np.max(np.abs(mu_c - mu_c_ref)) < 1e-6
    assert np.max(np.abs(mu_fe - mu_fe_ref)) < 1e-6
    # d2G/dx2 reaches RT/x ~ 1e9 at x = 1e-5: compare relatively (1e-11, float64 rounding
    # of the derivative chain ~1e-13 relative)
    np.testing.assert_allclose(db.d2gibbs(phase, xx, TT), d2gdx2, rtol=1e-10)


@pytest.mark.parametrize("phase,x", [("LIQUID", 0.02), ("LIQUID", 0.17), ("CEMENTITE", 0.25),
                                     ("GRAPHITE", 1.0)])
def test_other_phases_match_pycalphad(pyc, db, phase, x):
    T = np.array([700.0, 1200.0, 1500.0, 1900.0])  # both sides of the 1811 K range break
    if phase == "LIQUID":
        points = np.array([[x, 1.0 - x]])  # C, FE
    elif phase == "CEMENTITE":
        points = np.array([[1.0, 1.0]])
    else:
        points = np.array([[1.0]])
    res = calculate(pyc["dbf"], COMPS, phase, T=T, P=P0, N=1, points=points, model=pyc["models"])
    g_ref = res.GM.values.ravel()
    g = db.gibbs(phase, x if phase == "LIQUID" else None, T)
    assert np.max(np.abs(g - g_ref)) < 1e-6


def _pyc_two_phase(pyc, T, x0):
    eq = equilibrium(pyc["dbf"], COMPS, ["BCC_A2", "FCC_A1"],
                     {v.T: T, v.P: P0, v.N: 1, v.X("C"): x0}, model=pyc["models"])
    phases = list(eq.Phase.values.squeeze())
    xs = eq.X.sel(component="C").values.squeeze()
    assert "BCC_A2" in phases and "FCC_A1" in phases, f"pycalphad found {phases} at {T} K"
    mu = eq.MU.values.squeeze()  # (C, FE) in component order
    return xs[phases.index("BCC_A2")], xs[phases.index("FCC_A1")], mu


@pytest.mark.parametrize("T", [700.0, 800.0, 900.0, 993.15, 1100.0, 1180.0])
def test_alpha_gamma_boundary_matches_pycalphad_equilibrium(pyc, db, T):
    xa, xg = db.alpha_gamma_boundary(T)
    # overall composition inside the two-phase field; pycalphad's phase compositions do
    # not depend on it (checked by the assert on the phases found)
    xa_ref, xg_ref, _ = _pyc_two_phase(pyc, T, np.sqrt(xa * xg))
    # 1e-8 in mole fraction (the accuracy asked of the kernels); the two codes agree to ~1e-12
    assert abs(xa - xa_ref) < 1e-8
    assert abs(xg - xg_ref) < 1e-8


def test_eutectoid_matches_pycalphad(pyc, db):
    """pycalphad: T where the metastable alpha/gamma tangent passes through G(Fe3C)."""
    def h(T):
        _, _, mu = _pyc_two_phase(pyc, T, 0.01)
        g_cem = calculate(pyc["dbf"], COMPS, "CEMENTITE", T=T, P=P0, N=1,
                          model=pyc["models"]).GM.values.ravel()[0]
        return 0.25 * mu[0] + 0.75 * mu[1] - g_cem

    T_ref = brentq(h, 990.0, 1010.0, xtol=1e-4)
    Te, xa, xg = db.eutectoid()
    assert abs(Te - T_ref) < 0.01  # issue's bar; brentq xtol is 1e-4 K
    xa_ref, xg_ref, _ = _pyc_two_phase(pyc, Te, 0.01)
    assert abs(xa - xa_ref) < 1e-8 and abs(xg - xg_ref) < 1e-8


def test_pure_iron_a3_matches_pycalphad(pyc, db):
    def dg(T):
        ga = calculate(pyc["dbf"], COMPS, "BCC_A2", T=T, P=P0, N=1, points=np.array([[1.0, 0.0, 1.0]]),
                       model=pyc["models"]).GM.values.ravel()[0]
        gg = calculate(pyc["dbf"], COMPS, "FCC_A1", T=T, P=P0, N=1, points=np.array([[1.0, 0.0, 1.0]]),
                       model=pyc["models"]).GM.values.ravel()[0]
        return ga - gg

    T_ref = brentq(dg, 1100.0, 1300.0, xtol=1e-6)
    assert abs(db.pure_fe_transition() - T_ref) < 1e-4


def test_t0_matches_pycalphad(pyc, db):
    """x(T0) at 673.15 K from pycalphad's G curves (docs/thesis-notes.md §1.6: 0.05064, the thesis' x < 0.051)."""
    T = 673.15

    def dg(x):
        out = []
        for p in ("BCC_A2", "FCC_A1"):
            y = _site(p, x)
            out.append(calculate(pyc["dbf"], COMPS, p, T=T, P=P0, N=1,
                                 points=np.array([[1.0, y, 1.0 - y]]),
                                 model=pyc["models"]).GM.values.ravel()[0])
        return out[0] - out[1]

    x_ref = brentq(dg, 0.02, 0.08, xtol=1e-12)
    assert abs(db.t0(T) - x_ref) < 1e-9


def test_eutectic_matches_pycalphad(pyc, db):
    """L -> gamma + Fe3C: T where pycalphad's gamma+L tangent passes through G(Fe3C)."""
    from mesosteel.thermo.diagram import invariants

    def eq(T):
        res = equilibrium(pyc["dbf"], COMPS, ["FCC_A1", "LIQUID"],
                          {v.T: T, v.P: P0, v.N: 1, v.X("C"): 0.12}, model=pyc["models"])
        phases = list(res.Phase.values.squeeze())
        assert "FCC_A1" in phases and "LIQUID" in phases, f"pycalphad found {phases} at {T} K"
        xs = res.X.sel(component="C").values.squeeze()
        return res.MU.values.squeeze(), xs[phases.index("FCC_A1")], xs[phases.index("LIQUID")]

    def h(T):
        mu = eq(T)[0]
        g_cem = calculate(pyc["dbf"], COMPS, "CEMENTITE", T=T, P=P0, N=1,
                          model=pyc["models"]).GM.values.ravel()[0]
        return 0.25 * mu[0] + 0.75 * mu[1] - g_cem

    T_ref = brentq(h, 1400.0, 1440.0, xtol=1e-4)
    TE, xg, xl = invariants(db)["eutectic"]
    assert abs(TE - T_ref) < 0.01  # same bar as the eutectoid
    _, xg_ref, xl_ref = eq(TE)
    assert abs(xg - xg_ref) < 1e-8 and abs(xl - xl_ref) < 1e-8
