"""The case options that test readings of App. G (docs/sph-vdw.md, "Options"): the initial
temperature, the cohesion counted twice, the integrator and the heat-conduction form.
Each is checked against something independent of the option's own code: an energy
balance, a brute-force kernel sum, a finite difference, the order of accuracy, or the
analytic Laplacian of a sine."""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.sph.kernels import KERNELS

from .conftest import SMALL_DROP, vdw_model

A_BAR = 1.018226


def _perturbed(m, seed=3, amp=0.1, speed=0.0):
    """Displace the lattice and give random velocities (reproducible), re-evaluate at
    T = T0 everywhere."""
    rng = np.random.default_rng(seed)
    d = m.dim
    m.pos[:, :d] += amp * rng.uniform(-1, 1, (m.pos.shape[0], d))
    m.vel[:, :d] = speed * rng.uniform(-1, 1, (m.pos.shape[0], d))
    m._evaluate(m.pos, m.vel, m.u)
    m.u = 0.5 * d * m.case.lattice.temperature - m._cohesive_energy()
    m._evaluate(m.pos, m.vel, m.u)
    return m


# --------------------------------------------------------------------------------------
# initial temperature (§4.11's 0.02 instead of App. G's 0.2): a case value


def test_initial_temperature_0_02_energy_balance():
    """From T0 = 0.02 the small drop still conserves energy, and its final mean temperature
    is what the energy balance of the isolated drop gives: in 2D with k̄ = 1, U = T − ρ^a,
    so Σm T_f = Σm T0 + Σm (ρ^a_f − ρ^a_0) − (KE_f − KE_0)."""
    m = vdw_model(**(SMALL_DROP | {"lattice.temperature": 0.02}))
    assert np.allclose(m.T, 0.02, rtol=1e-12)
    rho_a0, e0 = m.rho_a.copy(), m.energies()
    while not m.finished and m.step < 20000:
        m.advance(500)
    assert m.finished
    e = m.energies()
    # velocity Verlet at dt = 0.008 drifts more from the colder, stiffer start (~2e-3 of
    # |E0|); the issue asks 1 %
    assert abs(e["total_energy"] - e0["total_energy"]) < 1e-2 * abs(e0["total_energy"])
    M = m.mass.sum()
    expected = 0.02 + ((m.mass * (m.rho_a - rho_a0)).sum() - (e["kinetic"] - e0["kinetic"])) / M
    drift = (e["total_energy"] - e0["total_energy"]) / M
    assert m.mean_temperature() == pytest.approx(expected + drift, abs=1e-9)
    assert m.mean_temperature() > 0.3   # the released cohesive energy heats it far above T0


# --------------------------------------------------------------------------------------
# the cohesion counted twice


def _brute_cohesion_h(m):
    """2ā Σ_j m_j ∇_i W(r_ij, h), by an all-pairs numpy sum with the kernel's derivative."""
    kern = KERNELS[m.kernel.name]
    x = m.pos[:, :2]
    dx = x[:, None, :] - x[None, :, :]
    r = np.sqrt((dx**2).sum(-1))
    dwdr = np.vectorize(lambda q: kern.dwdr(q, m.h, 2))(r)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(r > 0, dwdr / r, 0.0)
    return 2 * A_BAR * (m.mass[None, :, None] * f[:, :, None] * dx).sum(1)


def test_double_count_short_range_cohesion_is_a_v_der_waals_density():
    m = _perturbed(vdw_model(**{"lattice.counts": [10, 10], "sph.h": 1.5, "cohesion.double_count": True}))
    assert np.allclose(m.rho_ah, A_BAR * m.rho, rtol=1e-12)   # one fluid: Σ ā m W(h) = ā ρ


def test_double_count_energy_and_momentum_adds_the_short_range_force():
    """The extra force is 2ā Σ m ∇W(h) (Eq. G 26 over h), at the same state and temperature."""
    ov = {"lattice.counts": [10, 10], "sph.h": 1.5}
    ref = _perturbed(vdw_model(**ov))
    dbl = _perturbed(vdw_model(**(ov | {"cohesion.double_count": "energy_and_momentum"})))
    assert np.allclose(dbl.T, ref.T, rtol=1e-12)
    extra = _brute_cohesion_h(ref)
    assert np.abs(dbl.acc[:, :2] - ref.acc[:, :2] - extra).max() < 1e-9 * np.abs(extra).max()


def test_double_count_energy_and_momentum_conserves_energy():
    m = vdw_model(**{"lattice.counts": [10, 10], "sph.h": 1.5, "run.dt": 0.008,
                     "cohesion.double_count": "energy_and_momentum"})
    e0 = m.energies()["total_energy"]
    m.advance(400)
    # Verlet at dt = 0.008: ~1e-5 of |E0| over this transient (the default's level)
    assert abs(m.energies()["total_energy"] - e0) < 1e-3 * abs(e0)
    assert m.mean_temperature() > 0.2


def test_double_count_energy_only_removes_a_drho_dt():
    """In the energy equation alone the extra work is −(P_coh/ρ²)·dρ/dt = −ā dρ_i/dt per
    particle; dρ_i/dt by a central finite difference of the summation density moved along
    the (random) velocities."""
    ov = {"lattice.counts": [10, 10], "sph.h": 1.5}
    ref = _perturbed(vdw_model(**ov), speed=0.05)
    dbl = _perturbed(vdw_model(**(ov | {"cohesion.double_count": "energy"})), speed=0.05)
    assert np.array_equal(dbl.acc, ref.acc)     # the momentum equation is untouched
    eps = 1e-5
    pos0 = ref.pos.copy()
    ref._densities(pos0 + eps * ref.vel)
    rp = ref.rho.copy()
    ref._densities(pos0 - eps * ref.vel)
    drho = (rp - ref.rho) / (2 * eps)
    assert np.abs(dbl.dudt - ref.dudt + A_BAR * drho).max() < 1e-6 * np.abs(A_BAR * drho).max()


# --------------------------------------------------------------------------------------
# the integrator


def _positions_at(integrator, dt, t_end=0.64):
    m = vdw_model(**{"lattice.counts": [8, 8], "sph.h": 1.5, "run.dt": dt, "sph.integrator": integrator})
    m.advance(int(round(t_end / dt)))
    return m.pos[:, :2].copy()


@pytest.mark.parametrize("integrator, order", [("verlet", 2), ("euler", 1), ("symplectic_euler", 1)])
def test_integrator_order_of_accuracy(integrator, order):
    """Global error of the positions at t = 0.64 against Verlet at dt = 0.0005: halving dt
    from 0.008 divides it by 2^order (1.6-2.5 for first order, 3.2-5 for second)."""
    ref = _positions_at("verlet", 0.0005)
    e1 = np.abs(_positions_at(integrator, 0.008) - ref).max()
    e2 = np.abs(_positions_at(integrator, 0.004) - ref).max()
    ratio = e1 / e2
    assert 0.8 * 2**order < ratio < 1.25 * 2**order, ratio


# --------------------------------------------------------------------------------------
# heat conduction: Eq. G 29 (single step) and Eq. 4.75 (two step)


@pytest.mark.parametrize("form, softening", [("single_step", 0.01), ("two_step", 0.01), ("single_step", 0.0)])
def test_heat_conduction_forms_give_the_laplacian_of_a_sine(form, softening):
    """At rest on a periodic lattice the only energy rate is conduction:
    dU/dt = (K/ρ)∇²T. For T = T0 + δ sin(kx) with kh = 0.17 (L = 72, h = 2) both SPH forms
    must give −(K/ρ)k²δ sin(kx). The kernel's smoothing error (k²⟨x²⟩/2 = 0.14 % for Lucy)
    is small beside the lattice sums of ∇W at Δx/h = 0.375 and, for the single step, the
    0.01h² regularisation (``vdw.conduction_softening``), which shift the result by a few %
    (−2.4 % single, +2.4 % two step); we allow 5 % (a wrong sign or a K counted twice is off
    by 200 % or more). All conserve the energy pairwise (Σ m dU/dt = 0 to round-off)."""
    m = vdw_model(**{"lattice.counts": [96, 12], "lattice.boundary": "periodic", "vdw.heat_conduction": form,
                     "vdw.conduction_softening": softening})
    L = m.length[0]
    k = 2 * np.pi / L
    x = m.pos[:, 0]
    dT = 0.05 * np.sin(k * x)
    m.u = m.u + dT          # 2D, k̄ = 1: δU = δT
    m._evaluate(m.pos, m.vel, m.u)
    assert np.allclose(m.T, 0.2 + dT, atol=1e-12)
    expected = -5.0 / m.rho * k**2 * dT
    amp = np.abs(expected).max()
    assert np.abs(m.dudt - expected).max() < 0.05 * amp
    assert abs((m.mass * m.dudt).sum()) < 1e-12 * (m.mass * np.abs(m.dudt)).sum()


def test_two_step_conduction_entropy_is_the_particles_heat_over_T():
    """Eq. 4.75 has no non-negative pair form: its entropy production is Σ m(−∇·q/ρ)/T,
    the same as Eq. G 4, and the run's two entropy sums agree."""
    m = vdw_model(**{"lattice.counts": [10, 10], "sph.h": 1.5, "run.dt": 0.008, "vdw.heat_conduction": "two_step"})
    m.advance(300)
    assert np.allclose(m.dsprod, m.dsdt, rtol=1e-12, atol=1e-15)
    assert m.sprod.sum() == pytest.approx(m.ds.sum(), rel=1e-12)


def test_a_run_that_leaves_the_valid_range_reports_that_error(tmp_path):
    """The hyperbolic spline at support 1.5 with the cohesion counted twice in the energy
    equation cools the 30 x 30 drop below T = 0 at step 203: the run stops with that error
    (field, particle, step) and its summary says so, even though the drop analysis of the
    final tables cannot be made for such a state."""
    import json

    import mesosteel
    from mesosteel.errors import ModelRangeError

    with pytest.raises(ModelRangeError, match="temperature is not positive.*at step"):
        mesosteel.run("vdw_drop_vacuum", out=tmp_path / "o", steps=400, progress=False,
                      overrides={"sph.kernel": "hyperbolic", "sph.h": 1.5, "cohesion.double_count": "energy",
                                 "run.previews": "none", "run.output_every": 100, "run.checkpoint_every": 100})
    status = json.loads((tmp_path / "o" / "summary.json").read_text())["status"]
    assert status.startswith("failed: temperature is not positive")
    kept = sorted(p.name for p in (tmp_path / "o" / "checkpoints").glob("ckpt_*.h5"))
    assert kept and kept[-1] == "ckpt_00000200.h5", kept  # the last good one, before step 203


# viscous heating: σ:∇v (default) and the pair form of Eq. G 25


@pytest.mark.parametrize("counts, factor", [([12, 96], lambda eta, zeta: 25 * eta / 24 + zeta / 8),
                                            ([8, 48, 8], lambda eta, zeta: eta)])
def test_pairwise_dissipation_of_a_shear_wave(counts, factor):
    """A shear wave v_x = V sin(ky) at rest otherwise, on a periodic lattice (kh = 0.17 in
    2D, 0.35 in 3D; Lucy, h = 2). The continuum limit of the pair sum of Eq. G 25 for a
    local shear rate γ follows from ∫W dV = 1 and the angular means of y² and x²y²/r²:
    in 3D φ = ηγ², the viscous heating σ:∇v of a Newtonian fluid (its bulk term drops out of
    a shear); in 2D φ = (25η/24 + ζ/8)γ², 4 % + ζ/8 above it (App. G applies the 3D form in
    2D). The lattice sums at Δx/h = 0.375 and the smoothing shift the result by a few %;
    we allow 5 % of the peak (a missing 1/r² or a wrong coefficient is off by 20 % or more).
    The default (σ:∇v) gives ηγ² in both, to the same tolerance."""
    eta, zeta, V = 1.0, 0.1, 0.02
    over = {"lattice.counts": counts, "lattice.boundary": "periodic", "sph.h": 2.0, "sph.H_over_h": 1.0}
    for form, f in (("pairwise", factor(eta, zeta)), ("stress", eta)):
        m = vdw_model(**over, **{"vdw.dissipation": form})
        k = 2 * np.pi / m.length[1]
        y = m.pos[:, 1]
        m.vel[:] = 0.0
        m.vel[:, 0] = V * np.sin(k * y)
        m._evaluate(m.pos, m.vel, m.u)
        expected = f * (V * k * np.cos(k * y)) ** 2
        assert np.abs(m.phi - expected).max() < 0.05 * expected.max(), form
        assert m.phi.min() >= -1e-12 * expected.max()


def test_pairwise_dissipation_needs_a_non_negative_form():
    from mesosteel.errors import CaseError

    with pytest.raises(CaseError, match="bulk_viscosity"):
        vdw_model(**{"vdw.dissipation": "pairwise", "vdw.bulk_viscosity": 2.0})
