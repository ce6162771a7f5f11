"""Conservation laws in a periodic box: momentum to round-off, mass exactly, energy to the
time-integration error; restart from state_arrays is bit-for-bit."""
import numpy as np
import pytest

from .conftest import build


def periodic_gas(dim, kernel="cubic_spline", integrator="verlet", density="summation", xsph=0.0):
    n = {1: 64, 2: 16, 3: 6}[dim]
    L = 1.0
    dx = L / n
    return {
        "model": "sph",
        "sph": {"dimension": dim, "kernel": kernel, "h_m": 1.3 * dx if kernel != "lucy" else 2.6 * dx,
                "integrator": integrator, "density": density, "xsph_epsilon": xsph},
        "fluids": {"gas": {"eos": "ideal_gas", "gamma": 1.4}},
        "domain": {"lo_m": [0.0] * dim, "hi_m": [L] * dim, "boundary": "periodic"},
        "block": [{"fluid": "gas", "lo_m": [0.0] * dim, "hi_m": [L] * dim, "spacing_m": dx,
                   "density_kg_m3": 1.0, "pressure_Pa": 1.0}],
    }


def _kick(m, rng):
    """Random velocities with zero total momentum is not needed: any initial momentum must stay."""
    fl = m.kind == 0
    m.vel[fl, : m.dim] = 0.3 * rng.standard_normal((fl.sum(), m.dim))
    m._evaluate(m.pos, m.vel, m.u, m.rho, m.case.sph.density == "summation")


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("integrator", ["verlet", "predictor_corrector"])
def test_momentum_roundoff_periodic(dim, integrator):
    m = build(periodic_gas(dim, integrator=integrator))
    _kick(m, np.random.default_rng(dim))
    p0 = m.momentum()
    scale = float((m.mass[:, None] * np.abs(m.vel)).sum())
    e0 = m.energies()["total_J"]
    m.advance(30)
    # pair forces are antisymmetric to the last bit; only summation order differs → ~1e-15 relative
    assert np.all(np.abs(m.momentum() - p0) <= 1e-12 * scale)
    # energy: second-order integrator, small steps → drift well below 0.1 %
    assert abs(m.energies()["total_J"] - e0) <= 1e-3 * abs(e0)


@pytest.mark.parametrize("density", ["summation", "continuity"])
@pytest.mark.parametrize("kernel", ["lucy", "hyperbolic_spline", "wendland_c2"])
def test_other_kernels_and_continuity_conserve(kernel, density):
    m = build(periodic_gas(2, kernel=kernel, density=density, xsph=0.1))
    _kick(m, np.random.default_rng(7))
    p0, m0 = m.momentum(), m.mass.sum()
    scale = float((m.mass[:, None] * np.abs(m.vel)).sum())
    m.advance(20)
    assert np.all(np.abs(m.momentum() - p0) <= 1e-12 * scale)
    assert m.mass.sum() == m0


def test_uniform_state_stays_at_rest():
    """A uniform periodic lattice is an equilibrium: forces vanish by symmetry."""
    m = build(periodic_gas(2))
    m.advance(5)
    assert np.abs(m.vel).max() < 1e-12
    assert m.rho == pytest.approx(np.full_like(m.rho, m.rho[0]), rel=1e-12)
    # summation density of a uniform lattice equals the lattice density to the kernel's
    # discretisation error (h = 1.3 dx): within 1 %
    assert m.rho[0] == pytest.approx(1.0, rel=1e-2)


def test_restart_bit_for_bit():
    data = periodic_gas(2)
    a = build(data)
    _kick(a, np.random.default_rng(3))
    a.advance(5)
    saved = a.state_arrays()
    step, time = a.step, a.time
    a.advance(5)
    b = build(data)
    b.load_state_arrays(saved)
    b.step, b.time = step, time
    b.advance(5)
    for k, v in a.state_arrays().items():
        np.testing.assert_array_equal(v, b.state_arrays()[k], err_msg=k)


def test_xsph_velocity_matches_rates_correction():
    """The XSPH velocity used in the continuity equation (§4.7) is v + the correction
    that moves the particles."""
    from mesosteel.sph import equations
    from mesosteel.sph.neighbours import neighbour_list

    m = build(periodic_gas(2, density="continuity", xsph=0.2))
    _kick(m, np.random.default_rng(11))
    nl = neighbour_list(m.pos, m.support, m.lo, m.hi, m.periodic)
    out = np.empty_like(m.vel)
    equations.xsph_velocity(m.pos, m.vel, m.mass, m.rho, m.kind, nl.offsets, nl.indices, m.length, m.periodic,
                            m.kernel.code, m.h, m.dim, 0.2, False, out)
    np.testing.assert_allclose(out, m.vel + m.dvx, rtol=0, atol=1e-13)
    assert np.abs(m.dvx).max() > 1e-3  # the correction is not trivially zero
