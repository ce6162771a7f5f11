"""Rigid bodies of SPH particles (floating solids): the liquid–body momentum exchange is
antisymmetric to round-off, contact conserves momentum between bodies, a restart continues
bit-for-bit, and a heavy cylinder settles between two walls at the speed of Faxén's
Stokes-flow solution."""
import numpy as np
import pytest

from mesosteel.sph.bodies import RIGID, faxen_settling_velocity

from .conftest import build


def periodic_melt_with_discs(discs, dx=0.1, L=2.0, rho_s=3.0):
    """Periodic box of Tait liquid with rigid discs (centre, radius, velocity); the rigid
    blocks displace the liquid block that fills the box."""
    blocks = [{"fluid": "melt", "lo_m": [0.0, 0.0], "hi_m": [L, L], "spacing_m": dx}]
    for k, (c, r, v) in enumerate(discs):
        blocks.append({"kind": "rigid", "fluid": "melt", "lo_m": [0.0, 0.0], "hi_m": [L, L], "spacing_m": dx,
                       "disc": "inside", "disc_center_m": c, "disc_radius_m": r, "body_density_kg_m3": rho_s,
                       "velocity_m_s": v, "body": f"d{k}"})
    return build({
        "model": "sph",
        "sph": {"dimension": 2, "kernel": "wendland_c2", "h_m": 1.3 * dx, "density": "continuity",
                "av_alpha": 0.05, "av_beta": 0.0},
        "fluids": {"melt": {"eos": "tait", "rho0_kg_m3": 1.0, "c0_m_s": 10.0, "gamma": 7.0, "viscosity_Pa_s": 0.05}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [L, L], "boundary": "periodic"},
        "block": blocks,
    })


def test_fluid_body_momentum_exchange_is_antisymmetric():
    m = periodic_melt_with_discs([([1.0, 1.0], 0.35, [0.2, -0.1])])
    rng = np.random.default_rng(3)
    fl = m.kind == 0
    m.vel[fl, :2] += 0.05 * rng.standard_normal((fl.sum(), 2))
    m._evaluate(m.pos, m.vel, m.u, m.rho, False)
    m.bodies.loads(m.pos, m.vel, m.mass, m.acc, m.kind)
    liquid = m.kind == 0
    f_on_liquid = (m.mass[liquid, None] * m.acc[liquid]).sum(0)   # liquid-liquid pairs cancel
    f_on_body = m.bodies.F_fluid[0]
    scale = float((m.mass[liquid, None] * np.abs(m.acc[liquid])).sum())
    assert np.linalg.norm(f_on_body[:2]) > 1e-3 * scale            # a real force is exchanged
    assert np.all(np.abs(f_on_liquid + f_on_body)[:2] <= 1e-12 * scale)


def test_total_momentum_with_bodies_and_contact():
    """Two discs driven into each other through the liquid: fluid + body momentum is
    conserved to round-off through the exchange and the contact."""
    m = periodic_melt_with_discs([([0.6, 1.0], 0.25, [0.8, 0.0]), ([1.4, 1.02], 0.25, [-0.8, 0.0])])
    p0 = m.momentum()
    scale = float(m.bodies.M.sum() * 0.8)
    touched = 0
    for _ in range(40):
        m.advance(10)
        touched = max(touched, m.bodies.n_touch)
        assert np.all(np.abs(m.momentum() - p0) <= 1e-11 * scale)
    assert touched > 0                                          # they did collide
    assert m.bodies.V[0, 0] < 0.8 and m.bodies.V[1, 0] > -0.8   # and were slowed


def test_restart_bit_for_bit_with_bodies():
    m = periodic_melt_with_discs([([1.0, 1.0], 0.3, [0.3, 0.1])])
    m.advance(5)
    state = {k: v.copy() for k, v in m.checkpoint_arrays().items()}
    step, time = m.step, m.time
    m.advance(10)
    m2 = periodic_melt_with_discs([([1.0, 1.0], 0.3, [0.3, 0.1])])
    m2.restore_arrays(state)
    m2.step, m2.time = step, time
    m2.advance(10)
    for k, v in m.checkpoint_arrays().items():
        np.testing.assert_array_equal(v, m2.checkpoint_arrays()[k], err_msg=k)


def settling_case(dx, a=12.0, W=80.0, H=200.0, g=0.03, nu=5.0, rho_s=2.0):
    """A disc released 40 below the lid of a W x H closed box of liquid between no-slip walls."""
    wall = 3 * dx
    c = [W / 2, H - 40.0]
    disc = {"disc_center_m": c, "disc_radius_m": a, "hydrostatic": True}
    return {
        "model": "sph",
        "sph": {"dimension": 2, "kernel": "wendland_c2", "h_m": 1.3 * dx, "density": "continuity",
                "av_alpha": 0.0, "av_beta": 0.0, "record_every": 50},
        "fluids": {"melt": {"eos": "tait", "rho0_kg_m3": 1.0, "c0_m_s": 20.0, "gamma": 7.0, "viscosity_Pa_s": nu}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [W, H], "boundary": "reflective"},
        "gravity": {"g_m_s2": [0.0, -g]},
        "block": [
            {"fluid": "melt", "lo_m": [0, 0], "hi_m": [W, H], "spacing_m": dx, "disc": "outside", **disc},
            {"kind": "rigid", "fluid": "melt", "lo_m": [0, 0], "hi_m": [W, H], "spacing_m": dx, "disc": "inside",
             "body_density_kg_m3": rho_s, **disc},
            {"kind": "fixed", "fluid": "melt", "lo_m": [-wall, -wall], "hi_m": [0, H + wall], "spacing_m": dx},
            {"kind": "fixed", "fluid": "melt", "lo_m": [W, -wall], "hi_m": [W + wall, H + wall], "spacing_m": dx},
            {"kind": "fixed", "fluid": "melt", "lo_m": [0, -wall], "hi_m": [W, 0], "spacing_m": dx},
            {"kind": "fixed", "fluid": "melt", "lo_m": [0, H], "hi_m": [W, H + wall], "spacing_m": dx},
        ],
    }


def test_faxen_formula_limits():
    """Faxén's drag for a cylinder midway between walls: the wall-free log law as a/l → 0."""
    a, l, mu, drho, g = 1.0, 1e4, 1.0, 1.0, 1.0
    U = faxen_settling_velocity(a, l, mu, drho, g)
    assert U == pytest.approx(drho * g * np.pi * a**2 * (np.log(l / a) - 0.9157) / (4 * np.pi * mu), rel=1e-8)


def test_cylinder_settles_at_faxen_speed():
    """a = 6 particle spacings, Re = 0.44: the mean speed over t = 60–140 within 20 % of
    Faxén's Stokes solution (the SPH no-slip surface sits within about half a spacing of
    the nominal radius, a ±8 % drag uncertainty at a/Δx = 6, and the Oseen correction at
    Re 0.4 is a few %; the finer runs in docs/validation.md converge towards it)."""
    dx = 2.0
    m = build(settling_case(dx, H=130.0))   # 6 radii below it at the end (the docs' runs: H = 200)
    n = int((m.kind == RIGID).sum())
    a_eff = np.sqrt(n * dx * dx / np.pi)
    U = faxen_settling_velocity(a_eff, 40.0, 5.0, 1.0, 0.03)
    m.advance_to(60.0)
    y0, t0 = m.bodies.X[0, 1], m.time
    m.advance_to(140.0)
    v = -(m.bodies.X[0, 1] - y0) / (m.time - t0)
    assert v == pytest.approx(U, rel=0.20)
    assert abs(m.bodies.X[0, 0] - 40.0) < 0.5      # falls straight down the middle


def test_3d_sphere_exchanges_momentum_and_spins():
    """3D: a rigid sphere in a periodic box of swirling liquid: liquid + body momentum to
    round-off, and the liquid's torque spins the sphere about the swirl's vorticity axis."""
    dx, L = 0.1, 1.2
    m = build({
        "model": "sph",
        "sph": {"dimension": 3, "kernel": "wendland_c2", "h_m": 1.3 * dx, "density": "continuity",
                "av_alpha": 0.05, "av_beta": 0.0},
        "fluids": {"melt": {"eos": "tait", "rho0_kg_m3": 1.0, "c0_m_s": 10.0, "gamma": 7.0, "viscosity_Pa_s": 0.05}},
        "domain": {"lo_m": [0.0] * 3, "hi_m": [L] * 3, "boundary": "periodic"},
        "block": [{"fluid": "melt", "lo_m": [0.0] * 3, "hi_m": [L] * 3, "spacing_m": dx},
                  {"kind": "rigid", "fluid": "melt", "lo_m": [0.0] * 3, "hi_m": [L] * 3, "spacing_m": dx,
                   "disc": "inside", "disc_center_m": [0.6] * 3, "disc_radius_m": 0.3, "body_density_kg_m3": 2.0,
                   "velocity_m_s": [0.1, 0.0, 0.0]}],
    })
    fl = m.kind == 0
    x = m.pos[fl] - 0.6
    m.vel[fl] = 0.3 * np.stack([-x[:, 1] + 0.5 * x[:, 2], x[:, 0], -0.5 * x[:, 0]], axis=1)  # a tilted swirl
    m._evaluate(m.pos, m.vel, m.u, m.rho, False)
    m.bodies.loads(m.pos, m.vel, m.mass, m.acc, m.kind)
    p0 = m.momentum()
    scale = float(np.abs(m.mass[fl, None] * m.vel[fl]).sum() + m.bodies.M[0] * 0.1)
    m.advance(20)
    assert np.all(np.abs(m.momentum() - p0) <= 1e-11 * scale)
    # the swirl's vorticity is 0.3 (0, 1, 2): the sphere spins up about that tilted axis
    w = m.bodies.W[0]
    axis = np.array([0.0, 1.0, 2.0]) / np.sqrt(5.0)
    assert np.linalg.norm(w) > 1e-3 and w @ axis / np.linalg.norm(w) > 0.99
    Q = m.bodies.Q[0]
    np.testing.assert_allclose(Q @ Q.T, np.eye(3), atol=1e-12)              # orientation stays a rotation
