"""The test-side exact Riemann solver reproduces the reference values of docs/thesis-notes.md §4.4 and
conserves mass, momentum and energy across the wave pattern."""
import numpy as np
import pytest

from .exact_riemann import solve

SOD = dict(left=(1.0, 0.0, 1.0), right=(0.25, 0.0, 0.1795), gamma=1.4)


def test_notes_values():
    s = solve(**SOD)
    # docs/thesis-notes.md §4.4 quotes five significant digits
    assert s.p_star == pytest.approx(0.42935, abs=6e-6)
    assert s.u_star == pytest.approx(0.67310, abs=6e-6)
    assert s.rho_star_left == pytest.approx(0.54666, abs=6e-6)
    assert s.rho_star_right == pytest.approx(0.45733, abs=6e-6)
    assert s.speeds["right_shock"] == pytest.approx(1.48474, abs=6e-6)
    assert (s.left_wave, s.right_wave) == ("rarefaction", "shock")


def test_classic_sod_toro():
    """Toro's test 1 (Table 4.2): p* = 0.30313, u* = 0.92745."""
    s = solve((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 1.4)
    assert s.p_star == pytest.approx(0.30313, abs=6e-6)
    assert s.u_star == pytest.approx(0.92745, abs=6e-6)


def test_sampled_solution_conserves():
    """∫ρ, ∫ρu and ∫E over a box enclosing all waves change only by boundary fluxes (zero here)."""
    s = solve(**SOD)
    g = 1.4
    x = np.linspace(-1.0, 1.0, 400001)
    dx = x[1] - x[0]
    rho, u, p = s.sample(x, 0.2)
    E = p / (g - 1) + 0.5 * rho * u * u
    # initial integrals over [-1, 1]
    m0, e0 = 1.0 * 1 + 0.25 * 1, 1.0 / (g - 1) + 0.1795 / (g - 1)
    assert rho.sum() * dx == pytest.approx(m0, rel=1e-5)
    assert (rho * u).sum() * dx == pytest.approx(0.2 * (1.0 - 0.1795), rel=1e-4)  # net pressure impulse
    assert E.sum() * dx == pytest.approx(e0, rel=1e-5)
