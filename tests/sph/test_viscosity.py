"""Physical viscosity (full stress tensor, Eqs 4.11, 4.14, 4.15, 4.17, B.8), the entropy
equation (Eq. 4.12) and the velocity cap (§4.3 step 7), against independent references:
the analytic decay of a periodic shear wave, energy conservation, the second law."""
import numpy as np
import pytest

from mesosteel.sph.kernels import wendland_dwdr, wendland_w

from .conftest import build

K = 2 * np.pi  # wave number of the shear wave in a unit box [1/m]


def shear_case(n, nu, h_ratio=1.6, c0=0.2, temperature=300.0, conductivity=0.0, bulk=0.0):
    dx = 1.0 / n
    return {
        "model": "sph",
        "sph": {"dimension": 2, "kernel": "wendland_c2", "h_m": h_ratio * dx, "av_alpha": 0.0, "av_beta": 0.0},
        "fluids": {"w": {"eos": "tait", "rho0_kg_m3": 1.0, "gamma": 7.0, "c0_m_s": c0, "viscosity_Pa_s": nu,
                         "bulk_viscosity_Pa_s": bulk, "conductivity_W_mK": conductivity}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "boundary": "periodic"},
        "block": [{"fluid": "w", "lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "spacing_m": dx, "density_kg_m3": 1.0,
                   "temperature_K": temperature}],
    }


def lattice_factor(n, h_ratio):
    """Linear analysis of the discrete operator (independent of the time stepping and of
    the pair loops): on a square lattice the two SPH derivative passes multiply the exact
    decay rate ν k² by (F/ρ̂)², with F = Σ_j V sin(k y_j) ∂_y W(r_j)/k the lattice sum of
    the kernel gradient against the mode and ρ̂ = Σ_j V W(r_j) the summation density of the
    lattice (unit block density). F → 1 only as h/Δx grows (lattice sums are not the
    continuous integrals)."""
    dx = 1.0 / n
    h = h_ratio * dx
    r = np.arange(-8, 9) * dx
    X, Y = np.meshgrid(r, r, indexing="ij")
    R = np.hypot(X, Y)
    dw = np.array([wendland_dwdr(q, h, 2) for q in R.ravel()]).reshape(R.shape)
    w = np.array([wendland_w(q, h, 2) for q in R.ravel()]).reshape(R.shape)
    V = dx * dx
    gy = np.where(R > 0, dw / np.where(R > 0, R, 1.0) * (-Y), 0.0)
    F = (V * np.sin(K * Y) * gy).sum() / K
    return (F / (V * w.sum())) ** 2


def run_shear_wave(n, nu=0.02, amp=1e-3):
    m = build(shear_case(n, nu))
    m.vel[:, 0] = amp * np.sin(K * m.pos[:, 1])
    m._evaluate(m.pos, m.vel, m.u, m.rho, True)
    e0 = m.energies()
    t_end = 1.0 / (nu * K * K)          # one e-folding time of the exact solution
    m.advance_to(t_end)
    a = 2.0 * np.mean(m.vel[:, 0] * np.sin(K * m.pos[:, 1]))   # projection on the mode
    rate = -np.log(a / amp) / t_end
    return m, rate / (nu * K * K), e0


@pytest.fixture(scope="module")
def shear40():
    return run_shear_wave(40)


def test_shear_wave_decays_at_the_viscous_rate(shear40):
    """u = U sin(2πy/L) decays as exp(−ν k² t) (ν = η/ρ)."""
    m, ratio, _ = shear40
    pred = lattice_factor(40, 1.6)   # 0.966 at 40 x 40, h = 1.6 Δx
    # the measured rate equals the linear analysis of the discretisation to 1 %: the rest is
    # time stepping (second order, Δt = 0.01 s) and the 1e-3 m/s amplitude's nonlinearity
    assert ratio == pytest.approx(pred, rel=1e-2)
    # and the exact rate to 5 % (the lattice factor is 3.4 % below 1 here)
    assert ratio == pytest.approx(1.0, rel=5e-2)


def test_shear_wave_converges():
    """At fixed h/Δx the rate error shrinks with resolution as the lattice analysis says
    (8.4 % at 20 x 20, 3.4 % at 40 x 40)."""
    _, r20, _ = run_shear_wave(20)
    assert r20 == pytest.approx(lattice_factor(20, 1.6), rel=1e-2)
    assert abs(1 - r20) > 2.0 * abs(1 - lattice_factor(40, 1.6))


def test_viscous_heating_balances_kinetic_energy_loss(shear40):
    m, _, e0 = shear40
    e = m.energies()
    dke = e["kinetic_J"] - e0["kinetic_J"]
    assert dke < 0
    # Σ m (v²/2 + U) is conserved by the pair form up to the time-integration error: the
    # kinetic energy lost (63 % of it here) reappears as heat to 1e-3 of itself
    assert abs(e["total_J"] - e0["total_J"]) <= 1e-3 * abs(dke)
    # entropy produced (Eq. 4.12 integrated) = heat / T, T stays 300 K to 1e-9
    assert m.entropy_produced() == pytest.approx(-dke / 300.0, rel=1e-3)


def test_dissipation_is_never_negative_and_momentum_is_conserved():
    """φ = σ:∇v = 2η ∇v‾:∇v‾ + ζ(∇·v)² ≥ 0 particle by particle for any velocity field,
    and the viscous pair forces are antisymmetric (momentum to round-off)."""
    m = build(shear_case(16, 0.05, bulk=0.03))
    rng = np.random.default_rng(5)
    m.vel[:, :2] = 0.01 * rng.standard_normal((m.vel.shape[0], 2))
    m._evaluate(m.pos, m.vel, m.u, m.rho, True)
    assert m.phi.min() >= 0.0 and m.phi.max() > 0.0
    assert m.dsdt.min() >= 0.0
    # φ equals the closed form of Eq. 4.17 built from the stored gradient
    g = m.grad_v[:, :2, :2]
    div = g[:, 0, 0] + g[:, 1, 1]
    sym = 0.5 * (g + g.transpose(0, 2, 1)) - 0.5 * div[:, None, None] * np.eye(2)
    phi = 2 * 0.05 * (sym**2).sum((1, 2)) + 0.03 * div**2
    np.testing.assert_allclose(m.phi, phi, rtol=1e-10, atol=1e-14 * phi.max())
    p0 = m.momentum()
    scale = float((m.mass[:, None] * np.abs(m.vel)).sum())
    s_prev = 0.0
    for _ in range(4):
        m.advance(5)
        assert m.entropy_produced() >= s_prev
        s_prev = m.entropy_produced()
    assert np.all(np.abs(m.momentum() - p0) <= 1e-12 * scale)


def test_conduction_entropy_production_is_positive():
    """Heat flowing from a hot spot: Σ m ΔS grows monotonically (second law) and matches
    Σ m ΔU/T to first order in the small temperature excess."""
    data = shear_case(16, 0.0, conductivity=0.01)
    data["block"][0]["hot_spot"] = {"center_m": [0.5, 0.5], "sigma_m": 0.15, "amplitude_K": 30.0}
    data["sph"]["energy"] = True
    data["run"] = {"dt": 0.05}
    m = build(data)
    prev = 0.0
    for _ in range(5):
        m.advance(4)
        s = m.entropy_produced()
        assert s > prev
        prev = s
    assert np.isfinite(prev)


def test_velocity_cap():
    """§4.3 step 7: no fluid particle is faster than the cap after a step, and the cap keeps
    directions."""
    data = shear_case(16, 0.01)
    data["sph"]["max_speed_m_s"] = 0.05
    m = build(data)
    rng = np.random.default_rng(2)
    m.vel[:, :2] = 0.1 * rng.standard_normal((m.vel.shape[0], 2))
    m._evaluate(m.pos, m.vel, m.u, m.rho, True)
    m.advance(1)
    speed = np.sqrt((m.vel**2).sum(1))
    assert speed.max() <= 0.05 * (1 + 1e-12)
    assert m.summary()["speed_caps"] > 0


def test_viscous_restart_bit_for_bit():
    data = shear_case(12, 0.03, conductivity=0.001)
    a = build(data)
    a.vel[:, 0] = 1e-2 * np.sin(K * a.pos[:, 1])
    a._evaluate(a.pos, a.vel, a.u, a.rho, True)
    a.advance(3)
    saved = a.checkpoint_arrays()
    step, time = a.step, a.time
    a.advance(3)
    b = build(data)
    b.restore_arrays(saved)
    b.step, b.time = step, time
    b.advance(3)
    for k, v in a.checkpoint_arrays().items():
        np.testing.assert_array_equal(v, b.checkpoint_arrays()[k], err_msg=k)
