"""Bainite model: composition units, carbon conservation and diffusion, partitioning,
local driving force, sub-unit life cycle, nucleation rules, restart."""
import math

import numpy as np
import pytest

from mesosteel.errors import CaseError
from mesosteel.pf import martensite_theory as th
from mesosteel.pf.bainite import mole_fraction_to_wt_percent, wt_percent_to_mole_fraction
from mesosteel.thermo import FeC

from bainite_helpers import make_model, single_subunit

X0 = 0.0111


def test_wt_percent_hand_calculation():
    # 0.241 wt% C (App. E): per 100 g, n_C = 0.241/12.011 = 0.0200649 mol,
    # n_Fe = 99.759/55.845 = 1.786355 mol, x = 0.0200649/1.8064199 = 0.0111076
    assert wt_percent_to_mole_fraction(0.241) == pytest.approx(0.0111076, abs=2e-7)
    # and back: x = 0.0111 -> 100*0.0111*12.011/(0.0111*12.011 + 0.9889*55.845) = 0.24083 wt%
    assert mole_fraction_to_wt_percent(0.0111) == pytest.approx(0.24083, abs=2e-5)
    x = np.array([1e-4, 0.01, 0.05])
    np.testing.assert_allclose(wt_percent_to_mole_fraction(mole_fraction_to_wt_percent(x)), x, rtol=1e-13)


def test_composition_in_wt_percent_reaches_the_model():
    m = make_model({"grid": {"shape": [12, 12, 12]},
                    "material": {"carbon_wt_percent": 0.241, "temperature_K": 773.15, "molar_volume_m3": 1e-6}})
    assert m.x_mean == wt_percent_to_mole_fraction(0.241)
    assert np.allclose(m.grid.interior(m.c), m.x_mean)
    with pytest.raises(Exception, match="exactly one"):
        make_model({"grid": {"shape": [12, 12, 12]},
                    "material": {"carbon_wt_percent": 0.241, "carbon_mole_fraction": 0.0111}})


def test_aspect_ratio_thesis_values():
    # §3.4: with 0.8575 = (2 - 0.285)/2, mu = 67 GPa and the printed (rounded) K = -1.8e9 and
    # -1.4e9 J/m3, Eq. 3.33 gives c/a = 0.0244 and 0.019 (printed to 3 and 2 digits)
    for K, expect, tol in ((-1.8e9, 0.0244, 5e-5), (-1.4e9, 0.019, 5e-4)):
        assert th.aspect_ratio(K, 67e9, 0.285, 0.8575) == pytest.approx(expect, abs=tol)
    # the thermodynamic K at x = 0.0111, 673.15 K is -1.7796e9 J/m3 (molar volume 1e-6):
    # c/a = 0.02410, the value a sub-unit nucleated at the mean carbon takes
    K = FeC().driving_force(X0, 673.15, molar_volume=1e-6)
    assert K == pytest.approx(-1.7796e9, rel=1e-4)
    m = single_subunit(16, material={"f1": 0.8575})
    assert m.plate_aspect[0] == pytest.approx(th.aspect_ratio(K, 67e9, 0.285, 0.8575), rel=1e-12)
    assert m.plate_aspect[0] == pytest.approx(0.02410, abs=5e-6)
    # the sub-unit takes the aspect ratio of K at its nucleation site


@pytest.mark.parametrize("boundary", ["noflux", "periodic"])
def test_total_carbon_conserved(boundary):
    m = single_subunit(24, boundary=boundary)
    s0 = m.total_carbon()
    m.advance(150)
    # sub-unit grown and carbon redistributed...
    assert m.bainite_fraction() > 0
    assert m.grid.interior(m.c).min() < 0.1 * X0
    # ...but the sum changes only by round-off: 150 steps x 24^3 terms of ~1e-16 relative
    assert abs(m.total_carbon() / s0 - 1.0) < 1e-10


def test_linear_diffusion_matches_analytic_decay():
    """A small sine of carbon in austenite decays as exp(-D_eff k_h^2 t) with the discrete
    wavenumber k_h^2 = (4/dx^2) sin^2(pi/N) and D_eff = D x(1-x)(1-x) G''/RT from the
    CALPHAD curvature (the atomic mobility, linearised)."""
    n = 32
    m = make_model({"grid": {"shape": [n, 9, 9]},
                    "material": {"temperature_K": 673.15, "carbon_mole_fraction": X0, "molar_volume_m3": 1e-6},
                    "phase_field": {"gradient_bound": 0.1},   # no sub-unit: a larger step
                    "carbon": {"diffusivity_ferrite_m2_s": 2e-6, "diffusivity_austenite_m2_s": 2e-6,
                               "boundary": "periodic"}})
    eps = 1e-6
    i = np.arange(n)
    m.grid.interior(m.c)[...] = X0 + eps * np.sin(2 * np.pi * (i + 0.5) / n)[:, None, None]
    steps = 400
    m.advance(steps)
    db = FeC()
    deff = 2e-6 * X0 * (1 - X0) * (1 - X0) * db.d2gibbs("FCC_A1", X0, 673.15) / (db.R * 673.15)
    lam = deff * 4 / m.dx**2 * math.sin(math.pi / n) ** 2
    expect = (1 - m.dt * lam) ** steps          # explicit Euler amplification
    got = np.sum((m.grid.interior(m.c)[:, 0, 0] - X0) * np.sin(2 * np.pi * (i + 0.5) / n)) / (eps * n / 2)
    assert expect < 0.9                          # the mode has decayed measurably
    # eps/x = 1e-4: the quadratic part of mu(x) feeds the 2k mode, not this one; the rate
    # changes at O((eps/x)^2) = 1e-8 (measured agreement 3e-12)
    assert got == pytest.approx(expect, rel=1e-6)


def test_carbon_partitions(grown_subunit):
    m = grown_subunit
    c = m.grid.interior(m.c)
    phi = m.grid.interior(m.phi)
    # ferrite of the grown sub-unit is emptied of carbon (paraequilibrium x_alpha ~ 1e-5)
    assert c[phi > 0.9].mean() < 0.1 * X0
    centre, nrm, lng, half_t, half_l = m.subunit_axes(0)
    assert half_l > 3 * half_t          # a plate, not a sphere
    pr = m.line_profiles(0)
    s = pr["distance_cells"]
    face = pr["c_normal"][(np.abs(s) > half_t) & (np.abs(s) <= half_t + 4)].max()
    tip = pr["c_length"][(np.abs(s) > half_l) & (np.abs(s) <= half_l + 4)].max()
    # austenite at the broad faces is enriched above the mean, and more than at the tips
    assert face > 1.1 * X0
    assert face > tip
    # the driving force there is smaller (less negative): Fig. 3.10
    K_face = pr["driving_force_normal_J_m3"][(np.abs(s) > half_t) & (np.abs(s) <= half_t + 4)].max()
    assert K_face > m.driving_force(X0)


def test_driving_force_field_is_the_thermodynamic_K(grown_subunit):
    m = grown_subunit
    fr = m.frame()
    assert set(fr.fields) >= {"phi", "c", "grain_id", "driving_force"}
    c = fr.fields["c"][::5, ::5, ::5]
    K = FeC().driving_force(c, 673.15, molar_volume=1e-6)
    np.testing.assert_allclose(fr.fields["driving_force"][::5, ::5, ::5], K, rtol=1e-9)


def test_summary_keys_and_lever_rule(grown_subunit):
    s = grown_subunit.summary()
    for k in ("temperature_K", "x_mean", "bainite_fraction", "x_austenite_mean", "x_ferrite_mean"):
        assert k in s
    # mass balance of the reported numbers (phases split at phi = 0.5)
    f = s["bainite_fraction"]
    assert f * s["x_ferrite_mean"] + (1 - f) * s["x_austenite_mean"] == pytest.approx(s["x_mean"], rel=1e-9)
    assert s["dt_s"] <= min(s["dt_limit_phi_s"], s["dt_limit_carbon_s"])
    t = grown_subunit.tables()
    assert {"history", "subunits", "sheaves", "profiles"} <= set(t)


def test_subunit_stops_after_lifetime_and_carbon_keeps_moving():
    m = single_subunit(20, subunits={"lifetime_steps": 40})
    m.advance(40)
    assert m.active[m.n_grains + 1] == 0
    phi1 = m.phi.copy()
    c1 = m.c.copy()
    m.advance(30)
    np.testing.assert_array_equal(m.phi, phi1)      # frozen
    assert np.abs(m.c - c1).max() > 1e-6            # carbon still diffusing


def test_no_growth_above_T0_prime():
    # carbon raised above x_T0' (0.0415 at 400 °C) everywhere: the sub-unit cannot claim
    # a single new cell (growth rule Delta G < -400 J/mol; the nucleus rejects carbon, so
    # its neighbours only get richer)
    m = single_subunit(20)
    db = FeC()
    x_t0p = db.t0(673.15, stored_energy=400.0)
    assert m.growth_possible(x_t0p - 1e-4) and not m.growth_possible(x_t0p + 1e-4)
    pid = m.n_grains + 1
    ids = m.grid.interior(m.ids)
    n0 = np.count_nonzero(ids == pid)
    cint = m.grid.interior(m.c)
    cint[...] = x_t0p + 2e-3
    m.advance(40)
    assert np.count_nonzero(m.grid.interior(m.ids) == pid) <= n0
    with pytest.raises(CaseError, match="T0'"):
        single_subunit(12, material={"carbon_mole_fraction": x_t0p + 1e-3})


def test_boundary_nucleation_criterion():
    base = {"grid": {"shape": [16, 16, 16]},
            "material": {"temperature_K": 673.15, "carbon_mole_fraction": X0, "molar_volume_m3": 1e-6}}
    # Delta G_m(0.0111, 673 K) = -2200 J/mol (parallel tangent). W_s = 550 °C: G_N = -539 J/mol,
    # nucleation possible; W_s = 0 °C: G_N = -2540 < Delta G_m, no nucleus
    ok = make_model({**base, "nucleation": {"boundary_every": 1, "boundary_max": 1, "ws_celsius": 550.0}})
    assert ok.G_N() == pytest.approx(3.6375 * 550 - 2540)
    assert ok.n_plates == 1 and ok.counts[1] == 1
    no = make_model({**base, "nucleation": {"boundary_every": 1, "boundary_max": 1, "ws_celsius": 0.0}})
    no.advance(3)
    assert no.n_plates == 0 and no.counts[0] == 3   # trials at steps 0, 1, 2


def test_autocatalysis_acceptance_favours_tips(grown_subunit):
    m = grown_subunit
    pr = m.line_profiles(0)
    s = pr["distance_cells"]
    _, _, _, half_t, half_l = m.subunit_axes(0)
    face = m.acceptance(pr["c_normal"][(np.abs(s) > half_t + 1) & (np.abs(s) <= half_t + 3)]).mean()
    tip = m.acceptance(pr["c_length"][(np.abs(s) > half_l + 1) & (np.abs(s) <= half_l + 3)]).mean()
    assert tip > face
    # p rises with the driving force: 1 at the mean carbon, 0 at x_T0'
    assert m.acceptance(X0) == pytest.approx(1.0)
    assert m.acceptance(FeC().t0(673.15, stored_energy=400.0) + 1e-5) == 0.0


def _sheaf_case(n=20):
    return {"grid": {"shape": [n, n, n]},
            "material": {"temperature_K": 673.15, "carbon_mole_fraction": X0, "shear_modulus_Pa": 67e9,
                         "molar_volume_m3": 1e-6},
            "carbon": {"diffusivity_ferrite_m2_s": 2e-6, "diffusivity_austenite_m2_s": 2e-7},
            "run": {"seed": 4},
            "microstructure": {"grains": 2, "coordinates": "fraction",
                               "grain_seeds": [[0.25, 0.5, 0.5], [0.75, 0.5, 0.5]]},
            "nucleation": {"boundary_every": 15, "boundary_max": 2},
            "subunits": {"lifetime_steps": 20},
            "autocatalysis": {"every": 10, "trials": 40, "sharpness": 1.0, "sequential": False}}


def test_sheaf_shares_variant_and_restart_is_bit_for_bit():
    a = make_model(_sheaf_case())
    a.advance(60)
    assert a.counts[3] >= 1, "no autocatalytic nucleus in the test case"
    sh = a.plate_sheaf[:a.n_plates]
    for s in range(a.n_sheaves):
        assert len(set(a.plate_variant[:a.n_plates][sh == s])) == 1
    assert a.sheaves()["n_subunits"].sum() == a.n_plates

    b = make_model(_sheaf_case())
    b.advance(30)
    state = {k: np.array(v, copy=True) for k, v in b.checkpoint_arrays().items()}
    rng, step, time = b.rng_state(), b.step, b.time
    c = make_model(_sheaf_case())
    c.restore_arrays(state)
    c.set_rng_state(rng)
    c.step, c.time = step, time
    c.advance(30)
    for k, v in a.checkpoint_arrays().items():
        np.testing.assert_array_equal(np.asarray(c.checkpoint_arrays()[k]), np.asarray(v), err_msg=k)


def test_requested_dt_above_limit_is_refused():
    m = single_subunit(12)
    with pytest.raises(CaseError, match="stability limit"):
        single_subunit(12, run={"dt": 2 * m.dt_limit})


def test_constant_mobility_is_stiffer():
    # docs/thesis-notes.md §3.3: with a constant M_c the diffusivity grows like RT/x as ferrite empties, and the
    # explicit limit shrinks accordingly; the atomic mobility does not
    m = single_subunit(12)
    deff = m.D_a  # the constant M_c with the same D_eff at the mean carbon
    db = FeC()
    Mc = deff / ((1 - X0) * db.d2gibbs("BCC_A2", X0, 673.15))
    k = single_subunit(12, carbon={"mobility": "constant", "constant_mobility": float(Mc)})
    assert k.dt_limit_carbon < 1e-2 * m.dt_limit_carbon


def test_lean_carbon_potential_matches_the_thermodynamics():
    # the one-logarithm mu_C of the carbon kernel against FeC.chemical_potentials (the
    # general kernel path, itself checked against pycalphad): round-off agreement
    from mesosteel.pf.bainite_kernel import fast_potential_ok, mu_c_folded
    from mesosteel.thermo import kernels as TK

    db = FeC()
    x = np.array([1e-7, 1e-4, 0.0111, 0.05, 0.14])
    for T in (673.15, 773.15):
        Qa, Qg = TK.fixed_T_coeffs(db.bcc, T), TK.fixed_T_coeffs(db.fcc, T)
        assert fast_potential_ok(Qa, Qg)
        for Q, name in ((Qa, "BCC_A2"), (Qg, "FCC_A1")):
            got = np.array([mu_c_folded(Q, v) for v in x])
            np.testing.assert_allclose(got, db.chemical_potentials(name, x, T)[1], rtol=1e-12)


def test_constant_mobility_runs_and_conserves():
    db = FeC()
    Mc = 2e-6 / ((1 - X0) * db.d2gibbs("BCC_A2", X0, 673.15))
    m = single_subunit(16, carbon={"mobility": "constant", "constant_mobility": float(Mc)})
    s0 = m.total_carbon()
    m.advance(30)
    m.check()
    assert abs(m.total_carbon() / s0 - 1.0) < 1e-10
    assert np.ptp(m.grid.interior(m.c)) > 0      # carbon moved


def test_cells_by_id_are_the_masked_cells_in_order():
    """A sheaf's ferrite cells from the id-grouped list are those of a mask over the
    whole list, in the same (C) order: members with several cells, one, none, and ids
    that are absent."""
    from mesosteel.pf.bainite import CellsById

    rng = np.random.default_rng(3)
    cells = np.sort(rng.choice(10**6, size=5000, replace=False))  # C order: ascending
    ids = rng.integers(5, 60, size=cells.size)
    groups = CellsById(cells, ids)
    for wanted in ([7], [5, 59, 12], [60, 61], [], list(range(5, 60))):
        wanted = np.array(wanted, dtype=np.int64)
        assert np.array_equal(groups.of(wanted), cells[np.isin(ids, wanted)])
