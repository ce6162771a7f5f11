"""Martensite and bainite on a real steel: K(T) and the carbon potentials from the TDB.

Independent references: pycalphad's Gibbs energies of the same database at site fractions
written out here (K of a martensite case); a Steel built separately from the model (the
carbon potential and K on the bainite grid; its kernels are checked against pycalphad in
tests/thermo); the Ms criterion ΔG(Ms) = −W_crit (K at Ms).
"""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.registry import get_model_class

# a superbainite-like steel in mole fractions (Fe the balance), and Fe-8Cr-1C (wt%)
STEEL_X = {"C": 0.035, "SI": 0.03, "MN": 0.019, "CR": 0.0137, "MO": 0.0017}
FE8CR1C = {"C": 1.0, "Cr": 8.0}


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("MESOSTEEL_CACHE", str(tmp_path_factory.mktemp("mesosteel-cache")))
    yield
    mp.undo()


def martensite(material, n=12):
    case = load_case({"model": "martensite", "name": "t", "grid": {"shape": [n, n, n]},
                      "material": {"shear_modulus_Pa": 72e9, **material},
                      "microstructure": {"grains": 1, "orientations": [[0.0, 0.0, 0.0]]}})
    return get_model_class("martensite")(case)


def test_martensite_K_from_composition_equals_pycalphad_delta_g():
    pytest.importorskip("pycalphad")
    from pycalphad import calculate

    from mesosteel.thermo import tdb
    from mesosteel.thermo.steel import default_tdb

    T, vm = 600.0, 7.1e-6
    m = martensite({"composition": STEEL_X, "composition_unit": "mole", "temperature_K": T,
                    "molar_volume_m3": vm})
    x = STEEL_X["C"]
    subs = {"FE": 1.0 - sum(STEEL_X.values()), **{k: v for k, v in STEEL_X.items() if k != "C"}}
    dbf = tdb.load_database(default_tdb())
    comps = sorted(subs) + ["C", "VA"]
    g = {}
    for phase, (a, b) in (("BCC_A2", (1.0, 3.0)), ("FCC_A1", (1.0, 1.0))):
        y = a * x / (b * (1.0 - x))
        order = [sorted(str(s.name) for s in sub if str(s.name) in comps) for sub in dbf.phases[phase].constituents]
        pts = np.array([[subs[e] / (1.0 - x) for e in order[0]] + [y if e == "C" else 1.0 - y for e in order[1]]])
        g[phase] = float(calculate(dbf, comps, phase, T=T, P=101325.0, N=1, points=pts).GM.values.ravel()[0])
    K_ref = (g["BCC_A2"] - g["FCC_A1"]) / ((1.0 - x) * vm)   # ΔG per mole of substitutional atoms
    # kernels equal pycalphad to ~1e-10 J/mol; ΔG is ~1e3 J/mol
    assert m.K == pytest.approx(K_ref, rel=1e-9)
    assert m.T == T


def test_martensite_at_ms_has_the_critical_driving_force():
    from mesosteel.thermo import Steel, ms

    vm = 1.0e-6
    m = martensite({"alloy": "Fe-8Cr-1C", "composition": FE8CR1C, "temperature_K": "Ms", "molar_volume_m3": vm})
    steel = Steel("C=1.0,Cr=8.0", unit="wt%")            # built apart from the model
    Ms, mtype = steel.martensite_start()
    assert m.T == pytest.approx(Ms, abs=1e-9)
    assert m.K == pytest.approx(float(steel.driving_force(steel.x_c, Ms, molar_volume=vm)), rel=1e-12)
    # at Ms, ΔG^{γ→α} = −W_crit (Ms is the linear root on a 2 K grid: ΔG is linear to
    # ~0.1 J/mol over 2 K here)
    dg = m.K * (1.0 - steel.x_c) * vm
    assert dg == pytest.approx(-ms.w_crit(ms.load_model(), steel.x, mtype), abs=0.5)
    assert m.summary()["temperature_K"] == pytest.approx(Ms)


def test_bainite_grid_potentials_equal_the_steels():
    from mesosteel.pf.bainite_kernel import carbon_potential, driving_force_field
    from mesosteel.thermo import Steel

    T, n = 573.15, 14
    case = load_case({"model": "bainite", "name": "t", "grid": {"shape": [n, n, n]},
                      "material": {"temperature_K": T, "composition": STEEL_X, "composition_unit": "mole",
                                   "shear_modulus_Pa": 67e9, "molar_volume_m3": 1.0e-6},
                      "carbon": {"diffusivity_ferrite_m2_s": 1e-5, "diffusivity_austenite_m2_s": 1e-5},
                      "phase_field": {"driving_force_scale": 600.0, "gradient_bound": 0.1},
                      "microstructure": {"orientations": [[0.0, 0.0, 0.0]]},
                      "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": 1}]}})
    m = get_model_class("bainite")(case)
    assert m.x_mean == pytest.approx(STEEL_X["C"], rel=1e-14)
    m.advance(40)                                   # carbon now varies across the sub-unit
    mu, mob = m.grid.zeros(), m.grid.zeros()
    carbon_potential(m.phi, m.c, mu, mob, m.Qa, m.db.bcc, m.Qg, m.db.fcc, 0, 0.0, m.D_a, m.D_g, m.RT,
                     m.xlo, m.xhi, m.fast_mu)
    K = m.grid.zeros()
    driving_force_field(m.c, K, m.Qa, m.db.bcc, m.Qg, m.db.fcc, m.vm, m.xlo, m.xhi)
    steel = Steel(STEEL_X, unit="mole")
    phi, c = m.phi[1:-1, 1:-1, 1:-1], m.c[1:-1, 1:-1, 1:-1]
    cells = [np.unravel_index(np.argmax(phi), phi.shape), (0, 0, 0),
             np.unravel_index(np.argmin(np.abs(phi - 0.5)), phi.shape), np.unravel_index(np.argmax(c), c.shape)]
    assert phi[cells[0]] > 0.9 and phi[cells[1]] == 0.0 and 0.1 < phi[cells[2]] < 0.9
    assert c[cells[3]] > 1.05 * STEEL_X["C"]        # enriched austenite next to the sub-unit
    for cell in cells:
        p, x = phi[cell], c[cell]
        h = 0.0 if p <= 0 else 1.0 if p >= 1 else p**3 * (6 * p * p - 15 * p + 10)
        ref = h * steel.mu_c("BCC_A2", x, T) + (1 - h) * steel.mu_c("FCC_A1", x, T)
        got = mu[1:-1, 1:-1, 1:-1][cell]
        assert got == pytest.approx(ref, abs=1e-6), cell     # J/mol (values ~ -1e4..1e4)
        assert K[1:-1, 1:-1, 1:-1][cell] == pytest.approx(
            float(steel.driving_force(x, T, molar_volume=1.0e-6)), rel=1e-10)
    # the growth rule and the reported x_T0' are the steel's T0'
    assert m.summary()["x_T0prime"] == pytest.approx(steel.t0(T, stored_energy=400.0), rel=1e-12)
    assert abs(m.total_carbon() / m.carbon0 - 1.0) < 1e-12


BAD = [
    ("martensite", {"K_J_m3": -3e9, "composition": {"C": 0.3, "Ni": 20}}, "material.K_J_m3 or material.composition"),
    ("martensite", {"composition": {"C": 0.3, "Xx": 2}}, "XX is not in the TDB"),
    ("martensite", {"temperature_K": "Ms"}, "needs material.composition"),
    ("martensite", {"composition": {"C": 0.3, "Ni": 20}, "tdb": "no-such.tdb"}, "material.tdb"),
    ("bainite", {"carbon_mole_fraction": 0.02, "composition": {"C": 0.79, "Mn": 1.94}}, "exactly one of"),
    ("bainite", {"composition": {"C": 0.79, "Unobtainium": 1}}, "UNOBTAINIUM is not in the TDB"),
]


@pytest.mark.parametrize("model,material,needle", BAD)
def test_bad_steel_input_is_one_line_exit_2(model, material, needle, tmp_path, capsys):
    import tomli_w

    from mesosteel.cli import main

    case = {"model": model, "name": "bad", "grid": {"shape": [12, 12, 12]}, "material": material}
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(case))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err
