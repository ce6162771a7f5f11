"""A small vdW drop in vacuum relaxed to equilibrium: coexistence with Maxwell's liquid
density, exact mass conservation, the second law and the energy balance."""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.sph.maxwell import maxwell


def test_drop_core_density_matches_maxwell(relaxed_drop):
    m, _, _ = relaxed_drop
    assert m.finished and m.delta_S < 1e-4
    d = m.drops()
    assert d["n_drops"] == 1 and d["drop_particles"] > 0.4 * m.pos.shape[0]
    mx = maxwell(d["drop_temperature"], 1.018226, 0.3, 1.0)
    # the criterion: within 5 % of Maxwell's liquid density at the drop's own
    # temperature (curvature, kernel truncation at h/Δx ≈ 3 and the residual motion at
    # ΔS < 1e-4 each shift the core density by of order 1 %)
    assert d["core_density"] == pytest.approx(mx.rho_liquid, rel=0.05)
    # evaporated particles are excluded: the mean over all particles is far lower
    assert m.rho.mean() < 0.9 * mx.rho_liquid
    # no particle can be less dense than its own self term m W(0, h)
    assert m.rho.min() >= d["self_density_floor"] * (1 - 1e-12)


def test_mass_is_conserved_exactly(relaxed_drop):
    m, _, _ = relaxed_drop
    assert m.mass.sum() == m.mass0  # masses never change: bit for bit
    # and the summation density carries exactly that mass: the kernel-interpolated
    # density Σ m_j W(x − x_j) integrates to Σ m_j (midpoint rule on a grid of spacing
    # 0.05, quadrature error ~1e-4 for Lucy's C2 kernel of support 1.5)
    lo = m.pos[:, :2].min(0) - m.support_h - 0.05
    hi = m.pos[:, :2].max(0) + m.support_h + 0.05
    gs = 0.05
    xs = [np.arange(lo[a], hi[a], gs) + 0.5 * gs for a in range(2)]
    X, Y = np.meshgrid(*xs, indexing="ij")
    pts = np.zeros((X.size, 3))
    pts[:, 0], pts[:, 1] = X.ravel(), Y.ravel()
    vals = m._interpolate(pts)
    assert vals[:, 0].sum() * gs * gs == pytest.approx(m.mass.sum(), rel=1e-3)


def test_entropy_never_decreases(relaxed_drop):
    m, entropy, _ = relaxed_drop
    s = np.array(entropy)
    assert s[0] == 0.0 and np.all(np.diff(s) >= 0.0)
    assert (m.dsprod >= 0).all()
    # Eq. G 4 per particle (heat received counts where it arrives) sums to the same total
    # as the non-negative pair form: the conduction terms cancel pairwise (round-off)
    assert m.ds.sum() == pytest.approx(m.sprod.sum(), rel=1e-9)


def test_energy_balance_closes(relaxed_drop):
    """Isolated drop: kinetic + internal (including the cohesive energy −ρ^a) is constant;
    no heat crosses the boundary in vacuum. Velocity Verlet at dt = 0.008 drifts by
    ~1e-5 of |E0|; the issue asks for 1 %, we allow 1e-3."""
    m, _, energy = relaxed_drop
    e = np.array(energy)
    assert np.abs(e - e[0]).max() < 1e-3 * abs(e[0])
    # the energy did move between its parts: the drop heated up from T0 = 0.2
    assert m.mean_temperature() > 0.4


def test_entropy_is_the_thermodynamic_state_function(relaxed_drop):
    """Entropy consistency: the entropy integrated from Eq. G 4 equals, particle by
    particle, the change of the vdW entropy s(ρ, T) = k̄ ln((1 − ρb̄)/ρ) + (d/2) k̄ ln T
    between the initial and the final state (a state function, computed independently of
    the rates). In continuous time the identity is exact per particle because the
    reversible work is (P/ρ²) dρ/dt of the summation density; the residual is the O(dt²)
    error of the integrator, far below 1e-3 of the total."""
    from .conftest import SMALL_DROP, vdw_model

    m, _, _ = relaxed_drop
    m0 = vdw_model(**SMALL_DROP)
    b, k = 0.3, 1.0

    def s(rho, T):
        return k * np.log((1 - b * rho) / rho) + k * np.log(T)  # d/2 = 1 in 2D

    thermo = m.mass * (s(m.rho, m.T) - s(m0.rho, m0.T))
    assert m.ds.sum() == pytest.approx(thermo.sum(), rel=1e-3)
    assert np.abs(m.ds - thermo).max() < 1e-3 * np.abs(thermo).max()
