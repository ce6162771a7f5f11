"""Equations of state (Eqs 4.59, 4.60): values, sound speed = sqrt(dP/dρ at constant
entropy), Tait inverse, hydrostatic start."""
import numpy as np
import pytest

from mesosteel.sph import eos


def _run(code, rho, u, gamma=1.4, rho0=1000.0, b=1e5, chi=0.0, cv=2.0, pmin=-np.inf):
    n = rho.size
    p, c, T, s = (np.zeros(n) for _ in range(4))
    eos.eos_kernel(rho, u, np.zeros(n, np.int64), np.zeros(n, np.int8), np.array([code]), np.array([gamma]),
                   np.array([rho0]), np.array([b]), np.array([chi]), np.array([cv]), np.array([pmin]), p, c, T, s)
    return p, c, T, s


def test_ideal_gas():
    rho = np.array([0.25, 1.0, 3.0])
    u = np.array([1.795, 2.5, 0.7])
    p, c, T, s = _run(eos.IDEAL_GAS, rho, u)
    np.testing.assert_allclose(p, 0.4 * rho * u, rtol=1e-15)
    assert p[0] == pytest.approx(0.1795) and p[1] == pytest.approx(1.0)   # the Sod states
    # c² = (∂P/∂ρ)_s; along an adiabat U ∝ ρ^(γ−1): finite difference of P(ρ, U(ρ))
    eps = 1e-6
    for k in range(3):
        up = u[k] * ((rho[k] + eps) / rho[k]) ** 0.4
        um = u[k] * ((rho[k] - eps) / rho[k]) ** 0.4
        dp = 0.4 * ((rho[k] + eps) * up - (rho[k] - eps) * um) / (2 * eps)
        assert c[k] ** 2 == pytest.approx(dp, rel=1e-7)
    np.testing.assert_allclose(T, u / 2.0)
    # entropy is constant along the adiabat
    s2 = _run(eos.IDEAL_GAS, 2 * rho, u * 2**0.4)[3]
    np.testing.assert_allclose(s2, s, rtol=1e-12)


def test_tait_with_background_pressure():
    rho = np.array([990.0, 1000.0, 1010.0])
    p, c, _, _ = _run(eos.TAIT, rho, np.zeros(3), gamma=7.0, chi=3e4)
    np.testing.assert_allclose(p, 1e5 * ((rho / 1000.0) ** 7 - 1) + 3e4, rtol=1e-14)
    assert p[1] == pytest.approx(3e4)    # χ at the reference density
    eps = 1e-4
    dp = (_run(eos.TAIT, rho + eps, np.zeros(3), gamma=7.0)[0] - _run(eos.TAIT, rho - eps, np.zeros(3), gamma=7.0)[0]) / (2 * eps)
    np.testing.assert_allclose(c**2, dp, rtol=1e-7)
    # pressure floor (free-surface clipping)
    assert _run(eos.TAIT, rho, np.zeros(3), gamma=7.0, pmin=0.0)[0][0] == 0.0
    # inverse
    np.testing.assert_allclose(eos.tait_density(p, 1000.0, 1e5, 3e4, 7.0), rho, rtol=1e-13)


def test_hydrostatic_block_balances_gravity():
    """A hydrostatic Tait block has dP/dy = −ρ₀ g to the lattice spacing."""
    from .conftest import build

    d = {
        "model": "sph",
        "sph": {"dimension": 2, "h_m": 0.13, "density": "continuity"},
        "fluids": {"w": {"eos": "tait", "rho0_kg_m3": 1000.0, "gamma": 7.0, "c0_m_s": 20.0}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [1.0, 2.0], "boundary": "reflective"},
        "gravity": {"g_m_s2": [0.0, -9.81]},
        "block": [{"fluid": "w", "lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "spacing_m": 0.1, "hydrostatic": True}],
    }
    m = build(d)
    y, p = m.pos[:, 1], m.p
    slope = np.polyfit(y, p, 1)[0]
    assert slope == pytest.approx(-1000.0 * 9.81, rel=1e-12)
    # masses follow the density (mass = ρ Δx²)
    np.testing.assert_allclose(m.mass, m.rho * 0.01, rtol=1e-14)


def test_per_fluid_parameters():
    """Two Tait fluids with the thesis' rising-bubble parameters (§4.10.1): each particle's
    pressure follows its own fluid's Eq. 4.59."""
    from .conftest import build

    d = {
        "model": "sph",
        "sph": {"dimension": 2, "h_m": 0.013, "density": "continuity"},
        "fluids": {
            "dense": {"eos": "tait", "gamma": 7.0, "rho0_kg_m3": 1000.0, "b_Pa": 28000.0, "chi_Pa": 0.0},
            "light": {"eos": "tait", "gamma": 1.4, "rho0_kg_m3": 500.0, "b_Pa": 5000.0, "chi_Pa": 30000.0},
        },
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [0.4, 0.2], "boundary": "reflective"},
        "block": [
            {"fluid": "dense", "lo_m": [0.0, 0.0], "hi_m": [0.2, 0.2], "spacing_m": 0.01, "density_kg_m3": 1010.0},
            {"fluid": "light", "lo_m": [0.2, 0.0], "hi_m": [0.4, 0.2], "spacing_m": 0.01, "density_kg_m3": 495.0},
        ],
    }
    m = build(d)
    dense = m.ftype == 0
    np.testing.assert_allclose(m.p[dense], 28000.0 * (1.01**7 - 1), rtol=1e-13)
    np.testing.assert_allclose(m.p[~dense], 5000.0 * (0.99**1.4 - 1) + 30000.0, rtol=1e-13)
    assert m.frame().attributes["fluid_type"].tolist().count(1) == (~dense).sum() == 400
