"""Para-equilibrium kernels of multicomponent steels against pycalphad on the same TDB.

References are pycalphad's, never mesosteel's: G from ``pycalphad.calculate`` at the site
fractions of the steel; μ_C and d²G/dx_C² from symbolic derivatives (symengine) of pycalphad's
own ``Model.GM`` written as a function of the carbon mole fraction x at fixed substitutional
site fractions (μ_C = G_m + (1 − x)·dG_m/dx, the definition, not the kernels' formula).
The database is the steel subset of MF Steel shipped with the package.
"""
from __future__ import annotations

import numpy as np
import pytest

pycalphad = pytest.importorskip("pycalphad")
import symengine as se  # noqa: E402
from numba import njit  # noqa: E402
from pycalphad import Model, calculate  # noqa: E402
from pycalphad import variables as v  # noqa: E402

from mesosteel.thermo import paraeq as pe  # noqa: E402
from mesosteel.thermo import tdb  # noqa: E402
from mesosteel.thermo.steel import Steel, default_tdb  # noqa: E402

# Real steels, wt%, balance Fe (4 to 8 components with Fe and C)
STEELS = {
    "superbainite": "C=0.79,Si=1.59,Mn=1.94,Cr=1.33,Mo=0.30,V=0.02",
    "AISI4340": "C=0.40,Mn=0.70,Si=0.25,Cr=0.80,Ni=1.80,Mo=0.25",
    "AISI52100": "C=1.00,Mn=0.35,Si=0.25,Cr=1.50",
    "TRIP": "C=0.20,Mn=1.50,Si=1.50",
    "HSLA": "C=0.08,Mn=1.40,Si=0.30,Nb=0.04,Ti=0.02,V=0.05,Al=0.03",
    "H13": "C=0.40,Si=1.00,Mn=0.40,Cr=5.20,Mo=1.30,V=1.00",
}
X_GRID = np.geomspace(1e-5, 0.08, 9)
T_GRID = np.array([400.0, 550.0, 700.0, 790.0, 933.0, 1000.0, 1155.0, 1200.0])  # incl. breakpoints


@pytest.fixture(scope="module", autouse=True)
def cache(thermo_cache):
    return thermo_cache


@pytest.fixture(scope="module")
def dbf():
    return tdb.load_database(default_tdb())


def _reference(dbf, steel, phase):
    """pycalphad G on the (x, T) grid, and μ_C, d²G/dx² from its symbolic model."""
    P = steel.phase(phase)
    a, b = P[pe.H_A], P[pe.H_B]
    subs = sorted(e for e in steel.x if e != "C")
    comps = subs + ["C", "VA"]
    model = Model(dbf, comps, phase)
    tot = sum(steel.x[e] for e in subs)
    ysub = {e: steel.x[e] / tot for e in subs}
    order = [sorted(str(s.name) for s in sub if str(s.name) in comps) for sub in dbf.phases[phase].constituents]
    xx, TT = np.meshgrid(X_GRID, T_GRID)
    yy = a * xx / (b * (1.0 - xx))
    pts = np.array([[ysub[e] for e in order[0]] + [y if e == "C" else 1.0 - y for e in order[1]]
                    for y in yy.ravel()])
    res = calculate(dbf, comps, phase, T=TT.ravel(), P=np.full(TT.size, 101325.0), N=np.ones(TT.size),
                    broadcast=False, points=pts, model={phase: model})
    g_calc = res.GM.values.reshape(xx.shape)
    x = se.Symbol("x")
    rep = {v.Y(phase, 0, e): ysub[e] for e in subs}
    rep[v.Y(phase, 1, "C")] = a * x / (b * (1 - x))
    rep[v.Y(phase, 1, "VA")] = 1 - a * x / (b * (1 - x))
    rep[v.P] = 101325.0
    gm = model.GM.xreplace(rep)
    d1 = gm.diff(x)
    d2 = d1.diff(x)
    f = se.Lambdify([v.T, x], [gm, d1, d2], backend="llvm")
    ref = np.array([f([t, xi]) for t, xi in zip(TT.ravel(), xx.ravel())]).T.reshape(3, *xx.shape)
    return xx, TT, g_calc, ref


@pytest.mark.parametrize("name", list(STEELS))
def test_kernels_match_pycalphad(dbf, name):
    steel = Steel(STEELS[name], unit="wt%")
    assert 4 <= len(steel.x) <= 8
    for phase in ("BCC_A2", "FCC_A1"):
        xx, TT, g_calc, (gm, d1, d2) = _reference(dbf, steel, phase)
        g, mu_m, mu_c, d2g = steel.properties(phase, xx, TT)
        # required accuracy 1e-6 J/mol; float64 rounding of |G| ~ 5e4 J/mol is ~1e-10 J/mol
        assert np.max(np.abs(g - g_calc)) < 1e-6, phase
        assert np.max(np.abs(g - gm)) < 1e-6, phase
        mu_c_ref = gm + (1.0 - xx) * d1
        mu_m_ref = gm - xx * d1
        # μ_C carries (1 − x)·dG/dx ~ RT/x ~ 1e8 at x = 1e-5: 1e-6 J/mol + 1e-12 relative
        np.testing.assert_allclose(mu_c, mu_c_ref, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(mu_m, mu_m_ref, rtol=1e-12, atol=1e-6)
        # d²G/dx² ~ RT/x² up to 1e13: relative, float64 rounding of the chain ~1e-13
        np.testing.assert_allclose(d2g, d2, rtol=1e-10)


def test_cementite_kernel_matches_pycalphad(dbf):
    """Cementite (M)3(C,Va)1 through the same template, for a steel without Cr (the Cr
    part of MF Steel's cementite names an undefined function, GSHERCR)."""
    steel = Steel(STEELS["TRIP"], unit="wt%")
    assert steel.cementite is not None
    phase = "CEMENTITE_D011"
    P = steel.cementite
    subs = sorted(e for e in steel.x if e != "C")
    comps = subs + ["C", "VA"]
    tot = sum(steel.x[e] for e in subs)
    order = [sorted(str(s.name) for s in sub if str(s.name) in comps) for sub in dbf.phases[phase].constituents]
    y = np.array([0.9, 0.99, 0.999])
    a, b = P[pe.H_A], P[pe.H_B]
    x = b * y / (a + b * y)
    pts = np.array([[steel.x[e] / tot for e in order[0]] + [yi if e == "C" else 1 - yi for e in order[1]] for yi in y])
    res = calculate(dbf, comps, phase, T=T_GRID, P=101325.0, N=1, points=pts)
    g_ref = res.GM.values.reshape(T_GRID.size, y.size)
    g = steel.gibbs("CEMENTITE", x[None, :], T_GRID[:, None])
    assert np.max(np.abs(g - g_ref)) < 1e-6
    assert "GSHERCR" in Steel(STEELS["AISI52100"]).cementite_error


def test_binary_tdb_matches_closed_form_fe_c():
    """On the Fe–C TDB of Gustafson's assessment the template kernels equal the independent
    closed-form Fe–C code (mesosteel.thermo.FeC)."""
    from pathlib import Path

    from mesosteel.thermo import FeC

    path = Path(__file__).resolve().parents[1] / "data" / "FeC_Gustafson1985.tdb"
    steel = Steel({"C": 0.01}, unit="mole", tdb=path)
    fec = FeC()
    xx, TT = np.meshgrid(X_GRID[:-1] * 0.6, T_GRID)
    for phase in ("BCC_A2", "FCC_A1"):
        g, mu_m, mu_c, d2g = steel.properties(phase, xx, TT)
        assert np.max(np.abs(g - fec.gibbs(phase, xx, TT))) < 1e-6
        mfe, mc = fec.chemical_potentials(phase, xx, TT)
        np.testing.assert_allclose(mu_c, mc, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(mu_m, mfe, rtol=1e-12, atol=1e-6)
        np.testing.assert_allclose(d2g, fec.d2gibbs(phase, xx, TT), rtol=1e-10)


@njit
def _pair_in_njit(Pa, Pg, x, T):
    return pe.g_mu_d2_pair(Pa, Pg, x, T)


def test_kernels_callable_from_njit_and_pair_equals_single():
    steel = Steel(STEELS["superbainite"])
    got = _pair_in_njit(steel.alpha, steel.gamma, 0.02, 650.0)
    ref = pe.g_mu_d2(steel.alpha, 0.02, 650.0) + pe.g_mu_d2(steel.gamma, 0.02, 650.0)
    np.testing.assert_allclose(got, ref, rtol=1e-14)


def test_subset_equals_source_for_its_components():
    """A subset of the Fe–C TDB restricted to its own elements gives pycalphad the same G,
    keeps the header comments and drops other elements' commands."""
    from pathlib import Path

    from pycalphad import Database

    path = Path(__file__).resolve().parents[1] / "data" / "FeC_Gustafson1985.tdb"
    text = path.read_text()
    sub = tdb.subset_tdb(text, ["FE", "C"], ["BCC_A2", "FCC_A1"])
    assert sub.splitlines()[0] == text.splitlines()[0]
    assert "LIQUID" not in sub.split("$ Subset")[1]
    d1, d2 = Database(str(path)), Database(sub)
    for ph in ("BCC_A2", "FCC_A1"):
        r1 = calculate(d1, ["FE", "C", "VA"], ph, T=[500.0, 900.0], P=101325.0, N=1, pdens=20)
        r2 = calculate(d2, ["FE", "C", "VA"], ph, T=[500.0, 900.0], P=101325.0, N=1, points=r1.Y.values[0, 0, 0])
        np.testing.assert_array_equal(r1.GM.values, r2.GM.values)


@pytest.mark.parametrize("comp,unit,needle", [
    ("C=0.4,Xx=1", "wt%", "Xx"),
    ("C=0.4,Pu=1", "wt%", "PU is not in the TDB"),
    ("C=0.5,Mn=0.6", "mole", "sum to 1.1"),
    ("C=60,Mn=50", "wt%", "sum to 110"),
    ("C=abc", "wt%", "not a number"),
])
def test_bad_composition_is_a_one_line_error(comp, unit, needle):
    with pytest.raises(tdb.TDBError) as err:
        Steel(comp, unit=unit)
    assert needle.upper() in str(err.value).upper() and "\n" not in str(err.value)


def test_bad_tdb_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.tdb"
    bad.write_text("ELEMENT FE BCC_A2 55.847 0 0 !\nPHASE BCC_A2 % 2 1 3 !\nPARAMETER G(BCC_A2,FE:VA;0) 298.15 +((; 6000 N !\n")
    with pytest.raises(tdb.TDBError) as err:
        Steel("C=0.1", tdb=bad)
    assert "bad.tdb" in str(err.value) and "\n" not in str(err.value)
    nophase = tmp_path / "nophase.tdb"
    nophase.write_text("ELEMENT FE BCC_A2 55.847 0 0 !\nELEMENT C GRAPHITE 12.011 0 0 !\n"
                       "PHASE LIQUID % 1 1 !\nCONSTITUENT LIQUID :FE,C: !\n")
    with pytest.raises(tdb.TDBError) as err:
        Steel("C=0.1", tdb=nophase)
    assert "BCC_A2" in str(err.value) and "\n" not in str(err.value)


def test_fixed_temperature_vector_equals_full_kernels():
    steel = Steel(STEELS["AISI4340"])
    x = np.geomspace(1e-5, 0.08, 25)
    for phase, P in (("BCC_A2", steel.alpha), ("FCC_A1", steel.gamma)):
        for T in (450.0, 790.0, 1043.0):
            Q = pe.at_temperature(P, T)
            full = np.array([pe.g_mu_d2(P, xi, T) for xi in x])
            fixed = np.array([pe.g_mu_d2(Q, xi, T) for xi in x])
            np.testing.assert_allclose(fixed, full, rtol=1e-12, atol=1e-8)


def _cuda_check(mode, thermo_cache):
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, MESOSTEEL_CACHE=thermo_cache)
    if mode == "sim":
        env["NUMBA_ENABLE_CUDASIM"] = "1"
    script = Path(__file__).with_name("paraeq_cuda_check.py")
    return subprocess.run([sys.executable, str(script), mode], env=env, capture_output=True, text=True, timeout=600)


def test_kernels_through_cuda_twin_layer_in_simulator(thermo_cache):
    pytest.importorskip("numba_cuda")
    r = _cuda_check("sim", thermo_cache)
    assert r.returncode == 0, r.stderr[-2000:]
    # the simulator runs the same Python source in float64: equal to rounding
    assert float(r.stdout.split()[-1]) < 1e-12


@pytest.mark.slow
def test_kernels_compile_to_ptx(thermo_cache):
    pytest.importorskip("numba_cuda")
    r = _cuda_check("ptx", thermo_cache)
    if r.returncode == 3:
        pytest.skip(r.stdout.strip())
    assert r.returncode == 0 and "ptx ok" in r.stdout, r.stderr[-2000:]
