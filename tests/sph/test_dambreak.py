"""Dam break with gravity, Tait EOS, fixed wall particles and reflective walls (small sizes).

The full cases (cases/sph_dambreak_square.toml, sph_dam_collapse.toml) are run in
docs/validation.md (SPH); here the same set-up at 20 x 20 particles is checked against
conservation of energy, containment, and Ritter's shallow-water bound on the front speed."""
import numpy as np
import pytest

from .conftest import build


def dambreak(n=20, a=1.0, walls="particles", t_scale=None):
    dx = a / n
    c0 = 10 * np.sqrt(2 * 9.81 * a)
    blocks = [{"fluid": "water", "lo_m": [0.0, 0.0], "hi_m": [a, a], "spacing_m": dx,
               "density_kg_m3": 1000.0, "hydrostatic": True}]
    if walls == "particles":
        w = 3 * dx
        for lo, hi in (([-w, -w], [4 * a + w, 0.0]), ([-w, 0.0], [0.0, 2 * a]), ([4 * a, 0.0], [4 * a + w, 2 * a])):
            blocks.append({"kind": "fixed", "fluid": "water", "lo_m": lo, "hi_m": hi, "spacing_m": dx,
                           "density_kg_m3": 1000.0})
    return {
        "model": "sph",
        "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 1.3 * dx, "density": "continuity",
                "av_alpha": 0.1, "av_beta": 0.0, "record_every": 5},
        "fluids": {"water": {"eos": "tait", "rho0_kg_m3": 1000.0, "gamma": 7.0, "c0_m_s": c0}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [4 * a, 2 * a], "boundary": "reflective"},
        "gravity": {"g_m_s2": [0.0, -9.81]},
        "report": {"column_width_m": a, "front_wall_m": 0.0},
        "block": blocks,
    }


@pytest.fixture(scope="module", params=["particles", "reflective"])
def run(request):
    m = build(dambreak(walls=request.param))
    e0 = m.energies()
    t_end = 1.0 * np.sqrt(1.0 / (2 * 9.81))  # T = t sqrt(2g/a) = 1
    m.advance_to(t_end)
    return m, e0, request.param


def test_contained(run):
    m, _, _ = run
    fl = m.kind == 0
    x, y = m.pos[fl, 0], m.pos[fl, 1]
    assert np.all((x >= 0) & (x <= 4.0) & (y >= 0) & (y <= 2.0))
    assert np.all(np.isfinite(m.vel))


def test_energy_budget(run):
    """KE + Σ m U + PE is conserved by the equations (walls do no work: fixed particles do
    not move, reflections keep |v|); the residual is the time-integration error."""
    m, e0, walls = run
    if walls == "reflective":
        # §4.9's bounce-back moves a particle discontinuously (back to its previous position,
        # or to its mirror image), changing its potential and compression energy without
        # the forces doing that work; measured +4.0 % (+4.7 % mirrored) of the released
        # energy at T = 1, documented in docs/validation.md (SPH)
        pytest.skip("bounce-back walls do not conserve energy by construction")
    e = m.energies()
    released = e0["potential_J"] - e["potential_J"]
    assert released > 0.05 * abs(e0["potential_J"])  # the column has collapsed
    # 1 % of the potential energy released so far (Verlet error over ~400 steps, plus the
    # reflections, which restart a particle from its previous position)
    assert abs(e["total_J"] - e0["total_J"]) <= 0.01 * released


def test_front_between_start_and_ritter(run):
    """Ritter's dam-break solution (inviscid shallow water, infinite reservoir) gives the
    fastest front, x = a + 2 sqrt(g a) t, i.e. Z = 1 + sqrt(2) T; any real collapse of a
    finite column is slower, and the front must have moved."""
    m, _, _ = run
    s = m.summary()
    Z, T = s["surge_front"]["Z"][-1], s["surge_front"]["T"][-1]
    assert T == pytest.approx(1.0, rel=1e-9)
    assert 1.2 < Z < 1.0 + np.sqrt(2.0) * T
    assert s["gravity"] == pytest.approx(9.81)


def test_hydrostatic_column_at_rest():
    """A column between two walls (no dam to break) stays nearly at rest under gravity:
    velocities stay ≪ the free-fall speed sqrt(2 g a)."""
    d = dambreak(walls="particles")
    d["domain"]["hi_m"] = [1.0, 2.0]
    w = 3 * 0.05
    d["block"] = [d["block"][0],
                  {"kind": "fixed", "fluid": "water", "lo_m": [-w, -w], "hi_m": [1.0 + w, 0.0], "spacing_m": 0.05},
                  {"kind": "fixed", "fluid": "water", "lo_m": [-w, 0.0], "hi_m": [0.0, 2.0], "spacing_m": 0.05},
                  {"kind": "fixed", "fluid": "water", "lo_m": [1.0, 0.0], "hi_m": [1.0 + w, 2.0], "spacing_m": 0.05}]
    for b in d["block"][1:]:
        b["density_kg_m3"] = 1000.0
    m = build(d)
    m.advance_to(0.15)
    vmax = np.abs(m.vel[m.kind == 0]).max()
    # initial settling against the walls (which start at ρ0) only: below 10 % of sqrt(2ga) = 4.4 m/s
    assert vmax < 0.1 * np.sqrt(2 * 9.81)


def test_dam_raise_virtual_walls_hold():
    """The dam-raise set-up of Fig. 4.12 at 25 x 25 particles: virtual-particle walls
    (Eq. 4.58) hold the water, which leaves only through the gap under the gate."""
    from .conftest import case_dict

    d = case_dict("sph_dam_raise")
    dx = 0.04
    d["sph"]["h_m"] = 1.3 * dx
    d["block"][0]["spacing_m"] = dx
    d["virtual"]["r0_m"] = dx
    half = dx / 2
    d["obstacle"] = [
        {"start_m": [-half, -half], "end_m": [3.99, -half], "boundary": "virtual", "spacing_m": half},
        {"start_m": [-half, 0.0], "end_m": [-half, 1.99], "boundary": "virtual", "spacing_m": half},
        {"start_m": [1 + half, 0.15], "end_m": [1 + half, 1.99], "boundary": "virtual", "spacing_m": half},
        {"start_m": [1.8, -half], "end_m": [2.4, 0.3], "boundary": "virtual", "spacing_m": half},
    ]
    m = build(d)
    fl = m.kind == 0
    gate = 1 + half
    while m.time < 0.2:
        before = m.pos[fl].copy()
        m.advance(5)
        after = m.pos[fl]
        crossed = (before[:, 0] < gate) & (after[:, 0] >= gate)
        # particles pass the gate line only through the gap (0.15 m, plus r0 of reach)
        assert np.all(after[crossed, 1] < 0.15 + dx) and np.all(before[crossed, 1] < 0.15 + dx)
        assert after[:, 1].min() > -half and after[:, 0].min() > -half
    assert m.front_position() > gate + 0.2   # water has run out under the gate
    assert m.summary()["virtual_particles"] == (m.kind == 2).sum() > 0
