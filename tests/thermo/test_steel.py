"""A steel's T0, para-equilibrium, ΔG_m, Bs and Ms; the ``thermo steel`` / ``thermo ms`` commands.

Independent references: pycalphad's Gibbs energies on the same TDB (T0 and the
para-equilibrium tangent), the closed-form binary Fe–C code on Gustafson's TDB (where
para-equilibrium is the ordinary α/γ equilibrium), and synthetic data of known constants
for the W_crit fit.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

pycalphad = pytest.importorskip("pycalphad")
from pycalphad import calculate  # noqa: E402

from mesosteel.thermo import ms, tdb  # noqa: E402
from mesosteel.thermo import transform as tr  # noqa: E402
from mesosteel.thermo.cli import main  # noqa: E402
from mesosteel.thermo.steel import Steel, default_tdb  # noqa: E402

SUPERBAINITE = "C=0.79,Si=1.59,Mn=1.94,Cr=1.33,Mo=0.30,V=0.02"
FEC_TDB = Path(__file__).resolve().parents[1] / "data" / "FeC_Gustafson1985.tdb"


@pytest.fixture(scope="module", autouse=True)
def cache(thermo_cache):
    return thermo_cache


@pytest.fixture(scope="module")
def steel():
    return Steel(SUPERBAINITE)


def _pyc_gm(steel, phase, x, T):
    """pycalphad G_m of a phase along the steel's carbon line (fixed substitutional ratios)."""
    dbf = tdb.load_database(default_tdb())
    subs = sorted(e for e in steel.x if e != "C")
    comps = subs + ["C", "VA"]
    tot = sum(steel.x[e] for e in subs)
    a, b = {"BCC_A2": (1.0, 3.0), "FCC_A1": (1.0, 1.0)}[phase]
    x = np.atleast_1d(np.asarray(x, float))
    y = a * x / (b * (1.0 - x))
    order = [sorted(str(s.name) for s in sub if str(s.name) in comps) for sub in dbf.phases[phase].constituents]
    pts = np.array([[steel.x[e] / tot for e in order[0]] + [yi if e == "C" else 1 - yi for e in order[1]] for yi in y])
    return calculate(dbf, comps, phase, T=T, P=101325.0, N=1, points=pts).GM.values.ravel()


def test_t0_compositions_have_equal_pycalphad_energies(steel):
    for T, E in ((573.15, 0.0), (573.15, 400.0), (700.0, 400.0)):
        x = steel.t0(T, stored_energy=E)
        ga, gg = _pyc_gm(steel, "BCC_A2", x, T)[0], _pyc_gm(steel, "FCC_A1", x, T)[0]
        assert abs(ga + E - gg) < 1e-6
    T0p = steel.t0_temperature(stored_energy=400.0)
    assert T0p < steel.t0_temperature()
    ga, gg = _pyc_gm(steel, "BCC_A2", steel.x_c, T0p)[0], _pyc_gm(steel, "FCC_A1", steel.x_c, T0p)[0]
    assert abs(ga + 400.0 - gg) < 1e-6


def test_para_equilibrium_is_the_common_tangent_of_pycalphad_curves(steel):
    """The line through (x_α, G_α) and (x_γ, G_γ) touches both pycalphad curves from below."""
    T = 973.15
    xa, xg = steel.pe_boundaries(T)
    assert 0 < xa < 0.003 < 0.02 < xg < 0.05
    ga = _pyc_gm(steel, "BCC_A2", xa, T)[0]
    gg = _pyc_gm(steel, "FCC_A1", xg, T)[0]
    s = (gg - ga) / (xg - xa)
    for phase, x0 in (("BCC_A2", xa), ("FCC_A1", xg)):
        xs = x0 * (1.0 + np.linspace(-0.5, 0.5, 41))
        gap = _pyc_gm(steel, phase, xs, T) - (ga + s * (xs - xa))
        # a tangent: gap >= 0 around the contact; curvature x 0.5 x0^2 >> 1e-6 J/mol
        assert gap.min() > -1e-6 and abs(gap[20]) < 1e-6


def test_binary_steel_equals_closed_form_fe_c():
    from mesosteel.thermo import FeC

    fec = FeC()
    s = Steel({"C": 0.0111}, unit="mole", tdb=FEC_TDB)
    T = np.array([900.0, 993.15, 1050.0])
    xa, xg = s.pe_boundaries(T)
    ra, rg = fec.alpha_gamma_boundary(T)
    np.testing.assert_allclose(xa, ra, rtol=1e-9)
    np.testing.assert_allclose(xg, rg, rtol=1e-9)
    np.testing.assert_allclose(s.t0(673.15, 400.0), fec.t0(673.15, 400.0), rtol=1e-9)
    dg, xn = s.nucleation_driving_force(0.0111, 673.15)
    rdg, rxn = fec.nucleation_driving_force(0.0111, 673.15)
    assert abs(dg - rdg) < 1e-6 and xn == pytest.approx(rxn, rel=1e-8)
    # the same Bs criteria serve the binary code
    assert s.bainite_start() == pytest.approx(tr.bainite_start(fec, 0.0111), abs=1e-4)


def test_bainite_start_meets_both_criteria_and_no_higher(steel):
    bs = steel.bainite_start()
    assert 500.0 < bs < steel.t0_temperature()
    x = steel.x_c

    def ok(T):
        dgm = steel.nucleation_driving_force(x, T)[0]
        return dgm < tr.universal_nucleation_function(T) and steel.delta_g(x, T) + 400.0 < 0

    assert ok(bs - 0.01) and not ok(bs + 0.01)


def test_w_crit_fit_recovers_known_constants():
    """Synthetic steels whose Ms obeys a known W_crit (ΔG linear in T): the fit returns it."""
    rng = np.random.default_rng(3)
    true = {"lath": (900.0, {"C": 2000.0, "MN": 1500.0}), "plate": (1500.0, {"C": 500.0, "MN": 800.0})}
    table = []
    for t, (w0, k) in true.items():
        for _ in range(40):
            x = {"C": rng.uniform(0.001, 0.06), "MN": rng.uniform(0.0, 0.05), "FE": 0.9}
            W = w0 + sum(k[e] * math.sqrt(x[e]) for e in k)
            slope = rng.uniform(3.0, 8.0)  # J/mol/K
            Ms = rng.uniform(300.0, 800.0)
            table.append({"type": t, "x": x, "Ms": Ms, "dg": -W + slope * (ms.T_GRID - Ms)})
    model = ms.fit(table, ["C", "MN"], min_rows=5)
    for t, (w0, k) in true.items():
        assert model[t]["W0"] == pytest.approx(w0, rel=1e-6)
        for e in k:
            assert model[t]["k"][e] == pytest.approx(k[e], rel=1e-5)


def test_ms_falls_with_carbon_and_nickel():
    m = [Steel(f"C={c},Mn=0.5,Ni={ni}").martensite_start()[0] for c, ni in ((0.1, 0), (0.4, 0), (0.8, 0), (0.4, 5))]
    assert m[0] > m[1] > m[2] and m[3] < m[1]
    assert all(300.0 < v < 800.0 for v in m)


def test_cli_steel_prints_numbers_and_writes_plot(tmp_path, capsys):
    out = tmp_path / "steel.png"
    assert main(["thermo", "steel", "--composition", SUPERBAINITE, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "T0 =" in text and "T0' =" in text and "Bs =" in text and "Ms =" in text
    assert out.stat().st_size > 10_000 and out.with_suffix(".csv").exists()


@pytest.mark.parametrize("argv,needle", [
    (["--composition", "C=0.4,Qq=1"], "QQ"),
    (["--composition", "C=0.5,Mn=0.6", "--unit", "mole"], "sum to 1.1"),
    (["--composition", "C=0.4", "--tdb", "nonexistent.tdb"], "nonexistent.tdb"),
])
def test_cli_steel_bad_input_exit_2(argv, needle, capsys, tmp_path):
    assert main(["thermo", "steel", "--out", str(tmp_path / "s.png")] + argv) == 2
    err = capsys.readouterr().err.strip()
    assert needle.upper() in err.upper() and "\n" not in err


def test_cli_ms_adds_columns_and_reasons(tmp_path, capsys):
    inp = tmp_path / "steels.csv"
    inp.write_text("name,X_C,X_MN,X_SI,X_N,X_XX\n"
                   "a,0.01,0.015,0.005,0,0\n"
                   "b,0.03,0.01,0,0.001,0\n"
                   "c,0.02,0.01,0,0,0.01\n"
                   "d,0.5,0.6,0,0,0\n")
    out = tmp_path / "out.csv"
    assert main(["thermo", "ms", "--input", str(inp), "--output", str(out), "--ignore", "N"]) == 0
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["name"] for r in rows] == ["a", "b", "c", "d"]
    assert float(rows[0]["Ms_K"]) > float(rows[1]["Ms_K"]) > 300.0
    assert rows[0]["Bs_K"] and rows[1]["reason"] == "ignored N"
    assert rows[2]["Ms_K"] == "" and "XX" in rows[2]["reason"]
    assert rows[3]["Ms_K"] == "" and "sum to" in rows[3]["reason"]
    assert main(["thermo", "ms", "--input", str(tmp_path / "none.csv"), "--output", str(out)]) == 2


def test_driving_force_is_delta_g_per_substitutional_volume(steel):
    x, T = 0.03, 500.0
    dg = _pyc_gm(steel, "BCC_A2", x, T)[0] - _pyc_gm(steel, "FCC_A1", x, T)[0]
    assert steel.driving_force(x, T, molar_volume=7.1e-6) == pytest.approx(dg / (1 - x) / 7.1e-6, rel=1e-10)


def test_cli_steel_json_is_valid(capsys):
    import json

    assert main(["thermo", "steel", "--composition", "C=0.01,Mn=0.015,Si=0.01", "--unit", "mole",
                 "--out", "", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["x_C"] == 0.01 and res["Ms_K"] < res["Bs_K"] <= res["T0prime_K"] < res["T0_K"]
