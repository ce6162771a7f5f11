"""Internal consistency of the Fe–C model: conversions, calculus, the thesis' numbers,
the Numba kernels and the error handling."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from mesosteel.thermo import FeC
from mesosteel.thermo import kernels as K


@pytest.fixture(scope="module")
def db():
    return FeC()


# ------------------------------------------------------------------ conversions
def test_site_fraction_eq_2_58_to_2_63(db):
    x = np.array([1e-4, 0.01, 0.05, 0.2])
    u = x / (1 - x)
    # BCC Fe1(Va,C)3: y = u/3 (Eq. 2.59), x = 3y/(1+3y) (Eq. 2.58)
    np.testing.assert_allclose(db.site_fraction("BCC_A2", x), u / 3, rtol=1e-15)
    y = db.site_fraction("BCC_A2", x)
    np.testing.assert_allclose(3 * y / (1 + 3 * y), x, rtol=1e-15)
    # FCC Fe1(Va,C)1: y = u (Eq. 2.62), x = y/(1+y) (Eq. 2.61)
    np.testing.assert_allclose(db.site_fraction("FCC_A1", x), u, rtol=1e-15)
    np.testing.assert_allclose(db.mole_fraction("FCC_A1", u), x, rtol=1e-15)
    np.testing.assert_allclose(db.x_from_u(db.u_fraction(x)), x, rtol=1e-15)
    assert db.x_max("BCC_A2") == 0.75 and db.x_max("FCC_A1") == 0.5


# ------------------------------------------------------------------ calculus
@pytest.mark.parametrize("phase", ["BCC_A2", "FCC_A1", "LIQUID"])
@pytest.mark.parametrize("T", [650.0, 1000.0, 1850.0])
def test_gibbs_duhem_and_derivatives(db, phase, T):
    x = np.array([2e-4, 3e-3, 0.02, 0.08])
    g = db.gibbs(phase, x, T)
    mu_fe, mu_c = db.chemical_potentials(phase, x, T)
    # G_m = (1-x) mu_Fe + x mu_C holds identically (rounding only)
    np.testing.assert_allclose((1 - x) * mu_fe + x * mu_c, g, rtol=1e-13)
    # dG/dx = mu_C - mu_Fe against a central difference; h = 1e-4 x gives a truncation
    # error ~ (h^2/6) G''' / G' ~ 1e-8 relative, rounding ~ eps*G/h ~ 1e-7 relative at most
    h = 1e-4 * x
    fd1 = (db.gibbs(phase, x + h, T) - db.gibbs(phase, x - h, T)) / (2 * h)
    np.testing.assert_allclose(mu_c - mu_fe, fd1, rtol=1e-6)
    # second difference: rounding eps*|G|/h^2 relative to RT/x; h larger for this one
    h2 = 1e-2 * x
    fd2 = (db.gibbs(phase, x + h2, T) - 2 * g + db.gibbs(phase, x - h2, T)) / h2**2
    np.testing.assert_allclose(db.d2gibbs(phase, x, T), fd2, rtol=1e-3)


def test_dilute_limit_is_ideal(db):
    """At x -> 0, d2G/dx2 -> RT/x (ideal mixing dominates): a limit independent of the data."""
    T, x = 900.0, 1e-9
    for phase in ("BCC_A2", "FCC_A1"):
        assert db.d2gibbs(phase, x, T) == pytest.approx(db.R * T / x, rel=1e-5)


def test_per_fe_basis(db):
    x, T = np.array([0.001, 0.0111, 0.03]), 993.15
    for phase in ("BCC_A2", "FCC_A1"):
        np.testing.assert_allclose(db.gibbs(phase, x, T, per="Fe"), db.gibbs(phase, x, T) / (1 - x),
                                   rtol=1e-15)
    assert db.gibbs("CEMENTITE", None, T, per="Fe") == pytest.approx(db.gibbs("CEMENTITE", None, T) / 0.75)


def test_broadcasting(db):
    x = np.linspace(0.001, 0.02, 5)[None, :]
    T = np.array([700.0, 900.0, 1100.0])[:, None]
    g = db.gibbs("FCC_A1", x, T)
    assert g.shape == (3, 5)
    assert g[1, 2] == db.gibbs("FCC_A1", x[0, 2], 900.0)
    assert isinstance(db.gibbs("BCC", 0.01, 900.0), float)
    assert db.gibbs("CEMENTITE", None, T).shape == (3, 1)


# ------------------------------------------------------------------ thesis numbers (docs/thesis-notes.md §1.4, §1.6)
def test_thesis_energies_at_720C(db):
    """docs/thesis-notes.md §1.4: G_alpha = -41783, G_gamma = -41797 J/mol Fe at x = 0.0111, 993.15 K
    (pycalphad values rounded to 1 J/mol, hence the 0.5 J/mol tolerance)."""
    assert db.gibbs("BCC_A2", 0.0111, 993.15, per="Fe") == pytest.approx(-41783, abs=0.5)
    assert db.gibbs("FCC_A1", 0.0111, 993.15, per="Fe") == pytest.approx(-41797, abs=0.5)


def test_thesis_driving_forces_at_400C(db):
    """docs/thesis-notes.md §1.4: K = -1780 and -1336 J/mol Fe at 673.15 K (thesis: -1.8e9, -1.4e9 'Pa' with a
    molar volume of 1e-6 m^3/mol Fe). Tolerance: rounding to 1 J/mol."""
    K1, K2 = db.driving_force([0.0111, 0.0211], 673.15, molar_volume=1.0e-6)
    assert K1 / 1e6 == pytest.approx(-1780, abs=0.5)
    assert K2 / 1e6 == pytest.approx(-1336, abs=0.5)
    # the physical default is 7.1x smaller
    assert db.driving_force(0.0111, 673.15) == pytest.approx(K1 / 7.1, rel=1e-14)


def test_thesis_t0_at_400C(db):
    """docs/thesis-notes.md §1.6: x(T0) = 0.05064 at 673.15 K (the thesis' 'c < 0.051'); T0' lies at lower x."""
    x0 = db.t0(673.15)
    assert x0 == pytest.approx(0.05064, abs=5e-6)
    assert db.delta_g(x0, 673.15) == pytest.approx(0.0, abs=1e-8)
    x1 = db.t0(673.15, stored_energy=400.0)
    assert db.delta_g(x1, 673.15) == pytest.approx(-400.0, abs=1e-8)
    assert x1 < x0


def test_boundary_is_a_common_tangent(db):
    for T in (750.0, 993.15, 1150.0):
        xa, xg = db.alpha_gamma_boundary(T)
        mfa, mca = db.chemical_potentials("BCC_A2", xa, T)
        mfg, mcg = db.chemical_potentials("FCC_A1", xg, T)
        assert abs(mfa - mfg) < 1e-7 and abs(mca - mcg) < 1e-7  # J/mol; both ~1e4-1e5
    assert np.isnan(db.alpha_gamma_boundary(1300.0)[0])  # gamma only above A3 of pure Fe


def test_eutectoid_three_phase_condition(db):
    Te, xa, xg = db.eutectoid()
    mfe, mc = db.chemical_potentials("FCC_A1", xg, Te)
    assert 0.75 * mfe + 0.25 * mc == pytest.approx(db.gibbs("CEMENTITE", None, Te), abs=1e-6)
    # the alpha/cementite and gamma/cementite solvi meet the alpha/gamma lines there
    assert db.alpha_cementite_boundary(Te) == pytest.approx(xa, rel=1e-8)
    assert db.gamma_cementite_boundary(Te) == pytest.approx(xg, rel=1e-8)


def test_nucleation_driving_force_is_the_largest_drop_below_the_tangent(db):
    """Parallel tangent: dG_m equals the minimum over x_n of G_a(x_n) - tangent_gamma(x_n),
    checked by brute force on a fine log grid."""
    x0, T = 0.0111, 673.15
    dgm, xn = db.nucleation_driving_force(x0, T)
    g0 = db.gibbs("FCC_A1", x0, T)
    mfe, mc = db.chemical_potentials("FCC_A1", x0, T)
    xs = np.geomspace(1e-9, 0.05, 20001)
    dist = db.gibbs("BCC_A2", xs, T) - (g0 + (xs - x0) * (mc - mfe))
    assert dgm <= dist.min() + 1e-9
    assert dgm == pytest.approx(dist.min(), abs=1e-3)  # grid spacing 0.1% around x_n
    assert dgm < db.delta_g(x0, T)  # partitioning nucleus beats the diffusionless change


# ------------------------------------------------------------------ kernels
def test_kernels_callable_inside_njit(db):
    @njit
    def sweep(Pa, Pg, x, T, vm):
        out = np.empty((x.size, 4))
        for i in range(x.size):
            out[i, 0] = K.mu_c(Pa, x[i], T)
            out[i, 1] = K.d2gibbs_m(Pg, x[i], T)
            out[i, 2] = K.driving_force_density(Pa, Pg, x[i], T, vm)
            out[i, 3] = K.mu_c(Pg, x[i], T)
        return out

    x = np.array([1e-4, 0.0111, 0.03])
    out = sweep(db.bcc, db.fcc, x, 673.15, 1e-6)
    np.testing.assert_array_equal(out[:, 0], db.chemical_potentials("BCC_A2", x, 673.15)[1])
    np.testing.assert_array_equal(out[:, 1], db.d2gibbs("FCC_A1", x, 673.15))
    np.testing.assert_allclose(out[:, 2], db.driving_force(x, 673.15, molar_volume=1e-6), rtol=1e-14)


@pytest.mark.parametrize("T", [673.15, 993.15])
def test_fixed_temperature_kernels_equal_full_kernels(db, T):
    """The fixed-T variant only precomputes the T polynomials: same numbers to rounding."""
    x = np.geomspace(1e-6, 0.1, 50)
    for P in (db.bcc, db.fcc, db.liquid):
        Q = K.fixed_T_coeffs(P, T)
        full = np.array([K.g_mu_d2(P, xi, T) for xi in x])
        fixed = np.array([K.g_mu_d2_fixed_T(Q, P, xi) for xi in x])
        np.testing.assert_allclose(fixed, full, rtol=1e-12, atol=1e-9)
    Qa, Qg = K.fixed_T_coeffs(db.bcc, T), K.fixed_T_coeffs(db.fcc, T)
    assert K.driving_force_density_fixed_T(Qa, db.bcc, Qg, db.fcc, 0.0111, 1e-6) == pytest.approx(
        K.driving_force_density(db.bcc, db.fcc, 0.0111, T, 1e-6), rel=1e-12)


def test_x_from_mu_c_inverts_mu_c(db):
    for P in (db.bcc, db.fcc, db.liquid):
        for x in (1e-8, 1e-3, 0.04, 0.15):
            m = K.mu_c(P, x, 900.0)
            assert K.x_from_mu_c(P, m, 900.0) == pytest.approx(x, rel=1e-12)


def test_magnetic_term_derivatives_by_finite_differences():
    """Hillert–Jarl g(tau): analytic g', g'' against central differences on both branches."""
    for p in (0.4, 0.28):
        for tau in (0.3, 0.9, 1.2, 3.0):
            h = 1e-5
            g, dg, d2g = K._hj_g(tau, p)
            gp, gm = K._hj_g(tau + h, p)[0], K._hj_g(tau - h, p)[0]
            assert dg == pytest.approx((gp - gm) / (2 * h), rel=1e-7, abs=1e-10)
            assert d2g == pytest.approx((gp - 2 * g + gm) / h**2, rel=1e-4, abs=1e-6)
    # continuity of g at tau = 1
    assert K._hj_g(1 - 1e-12, 0.4)[0] == pytest.approx(K._hj_g(1 + 1e-12, 0.4)[0], abs=1e-9)


# ------------------------------------------------------------------ errors
def test_errors_name_the_problem(db):
    with pytest.raises(ValueError, match="unknown phase"):
        db.gibbs("SIGMA", 0.01, 900.0)
    with pytest.raises(ValueError, match=r"\[0, 0.5\)"):
        db.gibbs("FCC_A1", 0.6, 900.0)
    with pytest.raises(ValueError, match="T must be"):
        db.gibbs("BCC_A2", 0.01, -5.0)
    with pytest.raises(ValueError, match="stoichiometric"):
        db.gibbs("CEMENTITE", 0.1, 900.0)
    with pytest.raises(ValueError, match="per must be"):
        db.gibbs("CEMENTITE", None, 900.0, per="formula")
    with pytest.raises(ValueError, match="molar_volume"):
        db.driving_force(0.01, 900.0, molar_volume=0.0)


def test_data_file_cites_its_sources(db):
    assert "Scand. J. Metall. 14 (1985) 259" in db.references["Gustafson1985"]
    assert "Calphad 15 (1991) 317" in db.references["SGTE1991"]
    assert db.R == 8.3145
    assert not math.isnan(db.gibbs("LIQUID", 0.2, 1500.0))


def test_nucleation_kernel_callable_inside_njit(db):
    @njit
    def f(Pa, Pg, x, T):
        return K.nucleation_driving_force_m(Pa, Pg, x, T)

    d, xn = f(db.bcc, db.fcc, 0.0211, 673.15)
    d_api, xn_api = db.nucleation_driving_force(0.0211, 673.15)
    assert d == d_api and xn == xn_api
    # parallel tangents: equal dG/dx of alpha at x_n and gamma at x
    mfa, mca = db.chemical_potentials("BCC_A2", xn, 673.15)
    mfg, mcg = db.chemical_potentials("FCC_A1", 0.0211, 673.15)
    assert (mca - mfa) == pytest.approx(mcg - mfg, abs=1e-6)


def test_pure_iron_limit(db):
    """x = 0: mu_Fe equals G of pure Fe (no 0*inf), mu_C = -inf, d2G = +inf."""
    for phase in ("BCC_A2", "FCC_A1", "LIQUID"):
        mu_fe, mu_c = db.chemical_potentials(phase, 0.0, 1000.0)
        assert mu_fe == db.gibbs(phase, 0.0, 1000.0)
        assert mu_c == -np.inf
        assert db.d2gibbs(phase, 0.0, 1000.0) == np.inf


def test_pair_kernel_equals_single_phase_kernels(db):
    for x, T in ((1e-4, 650.0), (0.0111, 993.15), (0.03, 1900.0)):
        pair = K.g_mu_d2_pair(db.bcc, db.fcc, x, T)
        assert pair[:4] == K.g_mu_d2(db.bcc, x, T)
        assert pair[4:] == K.g_mu_d2(db.fcc, x, T)
