"""Heat conduction on 900 fixed particles (thesis Fig. 4.10, Eq. 4.76) vs the analytic
solution of the heat equation for a Gaussian hot spot in a periodic box."""
import numpy as np
import pytest

from .conftest import build, case_dict


def analytic(x, y, t, D, T0=1.0, A=1.0, s0=3.0, c=15.0, L=30.0):
    """Gaussian of variance s0² + 2Dt in 2D, summed over periodic images."""
    s2 = s0**2 + 2 * D * t
    T = np.full_like(x, T0)
    for i in range(-2, 3):
        for j in range(-2, 3):
            T += A * s0**2 / s2 * np.exp(-((x - c - i * L) ** 2 + (y - c - j * L) ** 2) / (2 * s2))
    return T


@pytest.fixture(scope="module")
def heat():
    m = build(case_dict("sph_heat_diffusion"))
    u0 = m.energies()["internal_J"]
    m.advance(1000)
    return m, u0


def test_against_analytic(heat):
    m, _ = heat
    assert m.summary()["particles"] == 900 and m.time == pytest.approx(5.0, rel=1e-12)
    # diffusivity K/(ρ c_v) with the SPH density of the lattice (1 within 1e-4 here)
    D = 1.0 / (m.rho.mean() * 1.0)
    Tex = analytic(m.pos[:, 0], m.pos[:, 1], m.time, D)
    err = np.linalg.norm(m.T - Tex) / np.linalg.norm(Tex - 1.0)
    # acceptance figure 2 % of the temperature excess (measured 0.94 %: the O(h²/σ²)
    # error of the SPH Laplacian with h = 1.3 Δx, σ ≈ 4.4 Δx at t = 5)
    assert err <= 0.02
    # the peak has fallen to s0²/(s0² + 2Dt) = 9/19 of its initial excess
    assert m.T.max() - 1.0 == pytest.approx(9 / 19, rel=0.02)


def test_heat_is_conserved_and_particles_fixed(heat):
    m, u0 = heat
    # Eq. 4.76 exchanges heat pairwise and antisymmetrically: Σ m U is constant to round-off
    assert m.energies()["internal_J"] == pytest.approx(u0, rel=1e-13)
    assert np.all(m.vel == 0.0)
    lattice = build(case_dict("sph_heat_diffusion")).pos
    np.testing.assert_array_equal(m.pos, lattice)


def test_fixed_dt_above_limit_is_refused():
    from mesosteel.errors import CaseError

    data = case_dict("sph_heat_diffusion")
    data["run"]["dt"] = 1.0  # limit 0.1 ρ c_v h²/K = 0.169 s
    with pytest.raises(CaseError, match="run.dt"):
        build(data)
