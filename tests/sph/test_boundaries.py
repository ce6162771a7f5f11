"""Reflective walls and obstacle segments (§4.9), virtual particles with Lennard-Jones
repulsion (Eq. 4.58), periodic wrapping."""
import numpy as np
import pytest

from mesosteel.errors import CaseError

from .conftest import build


def lone_particles(blocks, obstacles=(), boundary="reflective", dt=1e-3, virtual=None, gravity=None):
    d = {
        "model": "sph",
        "run": {"dt": dt},
        "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 0.01, "energy": False},
        "fluids": {"f": {"eos": "ideal_gas"}},   # U = 0: no pressure, particles fly freely
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "boundary": boundary},
        "block": list(blocks),
        "obstacle": list(obstacles),
    }
    if virtual:
        d["virtual"] = virtual
    if gravity:
        d["gravity"] = {"g_m_s2": gravity}
    return d


def one(x, y, vx, vy):
    s = 0.02
    return {"fluid": "f", "lo_m": [x - s / 2, y - s / 2], "hi_m": [x + s / 2, y + s / 2], "spacing_m": s,
            "velocity_m_s": [vx, vy]}


def test_reflective_box_bounces_back_from_previous_position():
    m = build(lone_particles([one(0.95, 0.5, 10.0, 0.0)]))
    x_before = None
    for _ in range(10):
        x_before = m.pos[0].copy()
        m.advance(1)
        if m.vel[0, 0] < 0:
            break
    # the step that would cross x = 1 restores the previous position and mirrors v_x
    np.testing.assert_array_equal(m.pos[0], x_before)
    assert m.vel[0, 0] == -10.0 and m.vel[0, 1] == 0.0
    m.advance(200)
    assert 0.0 <= m.pos[0, 0] <= 1.0 and m.n_reflections >= 2
    assert np.hypot(*m.vel[0, :2]) == pytest.approx(10.0, rel=1e-14)   # no energy lost


def test_obstacle_with_gap():
    """A vertical wall at x = 0.5 from y = 0.2 up: a particle above the gap bounces, one at
    the gap's height passes (Fig. 4.11's second wall)."""
    wall = {"start_m": [0.5, 0.2], "end_m": [0.5, 1.0], "boundary": "reflective"}
    m = build(lone_particles([one(0.3, 0.6, 5.0, 0.0), one(0.3, 0.1, 5.0, 0.0)], [wall]))
    m.advance(60)  # 0.06 s: 0.3 m of travel
    hi, lo = np.argmax(m.pos[:, 1]), np.argmin(m.pos[:, 1])
    assert m.pos[hi, 0] < 0.5 and m.vel[hi, 0] == -5.0
    assert m.pos[lo, 0] > 0.5 and m.vel[lo, 0] == 5.0


def test_ramp_reflects_about_its_normal():
    """A 45° ramp turns a horizontal velocity into a vertical one (specular reflection)."""
    ramp = {"start_m": [0.4, 0.0], "end_m": [0.8, 0.4], "boundary": "reflective"}
    m = build(lone_particles([one(0.2, 0.2, 4.0, 0.0)], [ramp], dt=5e-4))
    m.advance(300)  # hits the ramp at x = 0.6 after 0.1 s, then rises 0.2 m
    np.testing.assert_allclose(m.vel[0, :2], [0.0, 4.0], atol=1e-12)


def test_virtual_wall_repels_without_crossing():
    """A particle running at a row of virtual particles is turned back by the LJ force
    (Eq. 4.58) before it crosses; the force is conservative, so it leaves with its speed."""
    wall = {"start_m": [0.6, 0.0], "end_m": [0.6, 1.0], "boundary": "virtual", "spacing_m": 0.002}
    v0 = 1.0
    d = lone_particles([one(0.5, 0.5, v0, 0.0)], [wall], boundary="none", dt=2e-5,
                       virtual={"D_m2_s2": 10 * v0**2, "r0_m": 0.01})
    m = build(d)
    fl = np.nonzero(m.kind == 0)[0][0]
    xmax = 0.0
    for _ in range(300):
        m.advance(25)
        xmax = max(xmax, m.pos[fl, 0])
    assert xmax < 0.6
    assert m.vel[fl, 0] < 0
    # leaves with its speed: LJ force is conservative, Verlet error at this dt ≪ 1 %
    assert np.hypot(*m.vel[fl, :2]) == pytest.approx(v0, rel=1e-2)
    assert (m.frame().attributes["fluid_type"] == -1).sum() == (m.kind == 2).sum() > 0


def test_periodic_wrap():
    m = build(lone_particles([one(0.95, 0.5, 10.0, 0.0)], boundary="periodic"))
    m.advance(10)
    assert m.pos[0, 0] == pytest.approx(0.05, abs=1e-12)


def test_case_errors_name_the_key():
    with pytest.raises(CaseError, match="block\\[0\\].fluid"):
        d = lone_particles([one(0.5, 0.5, 0, 0)])
        d["block"][0]["fluid"] = "nope"
        build(d)
    with pytest.raises(CaseError, match="kernel"):
        d = lone_particles([one(0.5, 0.5, 0, 0)])
        d["sph"]["kernel"] = "gauss"
        build(d)
    with pytest.raises(CaseError, match="outside the reflective box"):
        build(lone_particles([one(1.2, 0.5, 0, 0)]))
    with pytest.raises(CaseError, match="periodic axis"):
        d = lone_particles([one(0.5, 0.5, 0, 0)], boundary="periodic")
        d["sph"]["h_m"] = 0.3
        build(d)


def test_check_flags_nan_particle():
    from mesosteel.errors import ModelRangeError

    m = build(lone_particles([one(0.5, 0.5, 1.0, 0.0), one(0.2, 0.2, 0.0, 1.0)]))
    m.advance(2)
    m.check()  # zero pressure gives entropy −inf: not an error
    m.vel[1, 0] = np.nan
    with pytest.raises(ModelRangeError, match="velocity is not finite .*particle 1 at step 2"):
        m.check()


def test_particles_structure_of_arrays():
    from mesosteel.sph.particles import Particles, lattice

    m = build(lone_particles([one(0.5, 0.5, 1.0, 0.0)],
                             [{"start_m": [0.9, 0.0], "end_m": [0.9, 1.0], "boundary": "virtual"}]))
    P = m.particles
    assert isinstance(P, Particles) and P.dim == 2
    assert m.pos is P.position and m.rho is P.density        # the model works on the arrays in place
    for a in (P.position, P.velocity, P.mass, P.density, P.pressure, P.internal_energy, P.temperature, P.entropy):
        assert a.flags.c_contiguous and a.dtype == np.float64 and a.shape[0] == P.n
    assert P.virtual.sum() == (P.fluid_type == -1).sum() > 0 and not P.fixed.any()
    assert P.positions().shape == (P.n, 2)
    both = Particles.concatenate([P, P])
    assert both.n == 2 * P.n
    pts = lattice(np.zeros(3), np.array([1.0, 0.5, 0.0]), np.array([0.1, 0.1, 1.0]), 2)
    assert pts.shape == (50, 3) and pts[:, 0].min() == pytest.approx(0.05)


@pytest.mark.parametrize("where", ["box", "segment"])
def test_mirror_reflection(where):
    """``reflection = "mirror"``: the particle ends at the mirror image of where it would
    have gone, so after a bounce it is exactly where a specular ray would be."""
    obst = [] if where == "box" else [{"start_m": [0.5, 0.0], "end_m": [0.5, 1.0]}]
    x0 = 0.95 if where == "box" else 0.45
    d = lone_particles([one(x0, 0.5, 10.0, 0.0)], obst)
    d["domain"]["reflection"] = "mirror"
    m = build(d)
    m.advance(10)  # 0.1 m of travel from x0, bouncing at the wall 0.05 m away
    wall = 1.0 if where == "box" else 0.5
    assert m.pos[0, 0] == pytest.approx(wall - (0.1 - (wall - x0)), abs=1e-12)
    assert m.vel[0, 0] == -10.0 and m.n_reflections == 1
