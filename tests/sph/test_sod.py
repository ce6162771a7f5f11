"""Sod shock tube (thesis §4.10.3, docs/thesis-notes.md §4.4 initial state) against the exact Riemann solution."""
import numpy as np
import pytest

from .conftest import build, case_dict
from .exact_riemann import solve

T_END = 0.2
X0 = 0.75


@pytest.fixture(scope="module")
def sod():
    m = build(case_dict("sph_sod_1d"))
    e0, m0 = m.energies()["total_J"], m.mass.sum()
    m.advance(400)  # the case stops the physics at end_time_s = 0.2
    return m, e0, m0


def test_reaches_end_time(sod):
    m, _, _ = sod
    assert m.time == T_END and m.stopped
    # 640 + 160 moving particles of equal mass (Thesis: 640 high- and 160 low-density particles)
    fluid = m.kind == 0
    assert fluid.sum() == 800
    assert np.ptp(m.mass[fluid]) == 0.0


def l1_error(m):
    """Volume-weighted mean |ρ − ρ_exact| over 0.25 < x < 1.25, which holds the whole wave
    pattern at t = 0.2 (rarefaction head 0.51, shock 1.05)."""
    ex = solve((1.0, 0.0, 1.0), (0.25, 0.0, 0.1795), 1.4)
    fl = m.kind == 0
    x, rho, vol = m.pos[fl, 0], m.rho[fl], m.mass[fl] / m.rho[fl]
    sel = (x > 0.25) & (x < 1.25)
    rho_ex = ex.sample(x[sel], T_END, X0)[0]
    return np.sum(vol[sel] * np.abs(rho[sel] - rho_ex)) / np.sum(vol[sel])


def test_density_l1_error(sod):
    m, _, _ = sod
    l1 = l1_error(m)
    # issue-6 acceptance figure: volume-weighted mean |ρ − ρ_exact| ≤ 0.01 (measured 0.0062)
    assert l1 <= 0.01


def test_shock_position(sod):
    m, _, _ = sod
    ex = solve((1.0, 0.0, 1.0), (0.25, 0.0, 0.1795), 1.4)
    fl = m.kind == 0
    order = np.argsort(m.pos[fl, 0])
    x, rho = m.pos[fl, 0][order], m.rho[fl][order]
    mid = 0.5 * (ex.rho_star_right + 0.25)
    k = np.nonzero((x > 0.95) & (rho > mid))[0].max()      # last particle behind the shock
    x_shock = x[k] + (rho[k] - mid) / (rho[k] - rho[k + 1]) * (x[k + 1] - x[k])
    travelled = ex.speeds["right_shock"] * T_END
    tol = max(0.01 * travelled, 2 * 0.75 / 160)            # 1% of the path or two right-state spacings
    assert abs(x_shock - (X0 + travelled)) <= tol


def test_energy_and_mass_conserved(sod):
    m, e0, m0 = sod
    assert m.mass.sum() == m0                               # particle masses never change
    # total energy: the scheme conserves it exactly in continuous time; the time-integration
    # error over ~100 steps must stay below the 0.1% acceptance figure
    assert abs(m.energies()["total_J"] - e0) / abs(e0) <= 1e-3
    # the fixed buffer particles are untouched by t = 0.2 (waves have not reached them)
    fixed = m.kind == 1
    assert np.all(m.vel[fixed] == 0.0)


def test_summary_keys(sod):
    m, _, _ = sod
    s = m.summary()
    assert s["particles"] == 800 + int((m.kind == 1).sum())
    assert "gravity" not in s
    assert abs(s["energy_drift_rel"]) <= 1e-3
    f = m.frame()
    assert f.positions.shape == (s["particles"], 1)
    assert set(f.attributes) >= {"mass", "density", "pressure", "velocity", "internal_energy", "temperature",
                                 "entropy", "fluid_type"}


@pytest.mark.parametrize("kernel,h", [("lucy", 0.02), ("hyperbolic_spline", 0.01), ("wendland_c2", 0.01)])
def test_other_kernels(kernel, h, sod):
    """Fig. 4.18: Lucy (h = 0.02, same support) and the hyperbolic spline also reproduce the
    tube; the cubic spline is the closest (the thesis' finding). Measured L1: Lucy 0.011,
    hyperbolic 0.0084, Wendland 0.0068, cubic 0.0062."""
    data = case_dict("sph_sod_1d")
    data["sph"].update(kernel=kernel, h_m=h)
    m = build(data)
    e0 = m.energies()["total_J"]
    m.advance(400)
    l1 = l1_error(m)
    assert l1 <= 0.015               # 1.5x the cubic-spline acceptance figure
    assert l1 > l1_error(sod[0])     # worse than the cubic spline, as the thesis reports
    assert abs(m.energies()["total_J"] - e0) <= 5e-3 * abs(e0)


@pytest.mark.slow
def test_sod_2d_strip():
    """The 2D tube reduced (`sph_sod_2d_strip`: a strip periodic in y, 6,240 particles,
    ~20 s): same acceptance as 1D;
    the transverse velocity stays ≪ u* (lattice symmetry) and y-momentum at round-off."""
    m = build(case_dict("sph_sod_2d_strip"))
    e0 = m.energies()["total_J"]
    m.advance(400)
    assert m.time == T_END
    assert l1_error(m) <= 0.01                                   # measured 0.0060
    assert abs(m.energies()["total_J"] - e0) <= 1e-3 * abs(e0)   # measured 2e-6
    fl = m.kind == 0
    assert np.abs(m.vel[fl, 1]).max() < 0.01 * 0.6731            # measured 0.004 m/s
    assert abs(m.momentum()[1]) < 1e-14


@pytest.mark.slow
def test_sod_2d_full_size():
    """Thesis Fig. 4.19 at its size: 200 x 200 particles (Δx = 0.00375) left and 100 x 100
    (Δx = 0.0075) right of equal mass 1.40625e-5 kg/m on 1.5 x 0.75 m, h = 0.01 (support
    0.02), periodic in y (~25 s of CPU time). Same acceptance as 1D: L1(ρ) ≤ 0.01 (measured
    0.0059), the shock of the y-averaged profile within 1 % of its path or two right-state
    spacings (measured 1.0464 vs 1.0469), energy to 0.1 % (measured 1.5e-6)."""
    m = build(case_dict("sph_sod_2d"))
    fl = m.kind == 0
    assert int((fl & (m.pos[:, 0] < X0)).sum()) == 40000 and int((fl & (m.pos[:, 0] > X0)).sum()) == 10000
    assert np.ptp(m.mass[fl]) == 0.0 and m.mass[0] == pytest.approx(1.40625e-5, rel=1e-12)
    e0 = m.energies()["total_J"]
    m.advance(400)
    assert m.time == T_END
    assert l1_error(m) <= 0.01
    ex = solve((1.0, 0.0, 1.0), (0.25, 0.0, 0.1795), 1.4)
    bins = np.arange(0.95, 1.15 + 1e-9, 0.0075)           # right-state spacing bins
    c = 0.5 * (bins[1:] + bins[:-1])
    k_of = np.digitize(m.pos[fl, 0], bins) - 1
    prof = np.array([m.rho[fl][k_of == k].mean() for k in range(c.size)])
    mid = 0.5 * (ex.rho_star_right + 0.25)
    k = np.nonzero(prof > mid)[0].max()
    x_shock = c[k] + (prof[k] - mid) / (prof[k] - prof[k + 1]) * (c[k + 1] - c[k])
    travelled = ex.speeds["right_shock"] * T_END
    assert abs(x_shock - (X0 + travelled)) <= max(0.01 * travelled, 2 * 0.0075)
    assert abs(m.energies()["total_J"] - e0) <= 1e-3 * abs(e0)
    assert np.abs(m.vel[fl, 1]).max() < 0.01 * 0.6731            # measured 0.0013 m/s
