"""Random particle placement (``[[block]] placement = "random"``, thesis Fig. 4.15) and the
rising-bubble variants of §4.10.2: counts, reproducibility, restart, hydrostatic start, and
the virtual-particle walls (Eq. 4.58) holding the liquid."""
import numpy as np
import pytest

import mesosteel
from mesosteel.errors import CaseError
from mesosteel.io.frames import read_frame

from .conftest import build, case_dict


def gas_box(placement="random", seed=7):
    """A 2D periodic ideal gas in a unit box, 16 x 16 points, split by a disc into two
    blocks of the same region and spacing (they share one scatter)."""
    blk = {"fluid": "gas", "lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "spacing_m": 1 / 16, "density_kg_m3": 1.0,
           "pressure_Pa": 1.0, "placement": placement, "disc_center_m": [0.5, 0.5], "disc_radius_m": 0.3}
    return {"model": "sph", "name": "placement", "description": "random placement",
            "run": {"seed": seed, "steps": 20, "output_every": 10, "checkpoint_every": 10, "previews": "none"},
            "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 1.3 / 16, "av_alpha": 1.0, "av_beta": 2.0},
            "fluids": {"gas": {"eos": "ideal_gas", "gamma": 1.4}},
            "domain": {"lo_m": [0, 0], "hi_m": [1, 1], "boundary": "periodic"},
            "block": [dict(blk, disc="outside"), dict(blk, disc="inside", pressure_Pa=2.0)]}


def test_random_placement_splits_one_scatter_of_the_lattice_count():
    """The two blocks (disc outside / inside) of the same region share one draw of 16 x 16
    points: together they hold exactly the lattice's 256 particles, each with the lattice
    mass ρΔx², all inside the box and none on a lattice point."""
    m = build(gas_box())
    assert m.particles.n == 256
    assert np.all(m.mass == 1.0 / 256)
    xy = m.pos[:, :2]
    assert np.all((xy >= 0.0) & (xy < 1.0))
    assert np.unique(np.round(xy, 12), axis=0).shape[0] == 256        # no point drawn twice
    r = np.hypot(xy[:, 0] - 0.5, xy[:, 1] - 0.5)
    inner = m.u > m.u.min()                                            # the disc block has P = 2
    assert np.all(r[inner] < 0.3) and np.all(r[~inner] >= 0.3)
    lattice = build(gas_box("lattice"))
    d = np.abs(xy[:, None, :] - lattice.pos[None, :, :2]).sum(-1).min(1)
    assert np.all(d > 1e-9)


def test_random_placement_is_reproducible_from_the_seed():
    a, b, c = build(gas_box(seed=7)), build(gas_box(seed=7)), build(gas_box(seed=8))
    np.testing.assert_array_equal(a.pos, b.pos)
    assert not np.array_equal(a.pos, c.pos)


def test_random_placement_is_uniform():
    """A uniform draw: the number in each quarter of the box is binomial(256, 1/4), mean 64,
    sd 6.9; every quarter within 4 sd (a lattice-bound or one-corner draw would fail)."""
    m = build(gas_box(seed=3))
    q = (m.pos[:, 0] >= 0.5).astype(int) + 2 * (m.pos[:, 1] >= 0.5)
    counts = np.bincount(q, minlength=4)
    assert np.all(np.abs(counts - 64) < 4 * np.sqrt(256 * 0.25 * 0.75))


def test_bad_placement_is_a_one_line_error():
    d = gas_box()
    d["block"][0]["placement"] = "poisson"
    with pytest.raises(CaseError) as e:
        build(d)
    msg = str(e.value)
    assert "placement" in msg and "\n" not in msg.strip()


def test_random_placement_restarts_bit_for_bit(tmp_path):
    """The scatter is drawn again from run.seed at start-up and then overwritten by the
    checkpoint; the run continues exactly as without the stop."""
    full, part = tmp_path / "full", tmp_path / "part"
    mesosteel.run(gas_box(), out=full, progress=False)
    mesosteel.run(gas_box(), out=part, steps=10, progress=False)
    mesosteel.run(restart=part, steps=20, progress=False)
    fa = [p for p in sorted(full.rglob("*.h5")) if "checkpoint" not in str(p)][-1]
    fb = [p for p in sorted(part.rglob("*.h5")) if "checkpoint" not in str(p)][-1]
    ra, rb = read_frame(fa), read_frame(fb)
    assert ra["step"] == rb["step"] == 20
    np.testing.assert_array_equal(ra["positions"], rb["positions"])
    np.testing.assert_array_equal(ra["attributes"]["density"], rb["attributes"]["density"])


@pytest.mark.parametrize("name", ["sph_rising_bubble", "sph_rising_bubble_virtual", "sph_rising_bubble_random"])
def test_thesis_bubble_variants_start_hydrostatic(name):
    """Figs 4.13-4.15 have 10,000 fluid particles; each variant starts at rest in
    hydrostatic balance: dP/dy = −ρ_d g = −9810 Pa/m in the dense liquid above the bubble
    (masses follow from each particle's own number density, so ρ = m Σ W is the hydrostatic
    density even at the walls and for a random scatter). 2 %: the fit is over 5 cm of a
    0.5 % density change, the Tait law is not linearised."""
    m = build(case_dict(name))
    fl = m.kind == 0
    assert fl.sum() == 10000
    sel = fl & (m.ftype == 0) & (m.pos[:, 1] > 0.05) & (m.pos[:, 1] < 0.1)
    slope = np.polyfit(m.pos[sel, 1], m.p[sel], 1)[0]
    assert slope == pytest.approx(-1000 * 9.81, rel=0.02)
    # the random variant's light fluid is the disc of R = 15 mm: its count is binomial
    # around the disc's share of the box, π R² / (0.1 m)² x 10,000 = 707 (sd 26), 4 sd
    light = int((fl & (m.ftype == 1)).sum())
    assert abs(light - 707) < 4 * 26


def coarse_virtual_bubble():
    """sph_rising_bubble_virtual at 25 x 25 (spacing 4 mm, h, r0 and the wall rows scaled)."""
    d = case_dict("sph_rising_bubble_virtual")
    f = 4.0
    d["sph"]["h_m"] *= f
    d["sph"].pop("end_time_s")
    d["virtual"]["r0_m"] *= f
    for blk in d["block"]:
        blk["spacing_m"] *= f
    for ob in d["obstacle"]:
        ob["start_m"] = [(v + 0.0005) - f * 0.0005 if v < 0.05 else (v - 0.0005) + f * 0.0005 for v in ob["start_m"]]
        ob["end_m"] = [(v + 0.0005) - f * 0.0005 if v < 0.05 else (v - 0.0005) + f * 0.0005 for v in ob["end_m"]]
        ob["spacing_m"] *= f
    d["domain"]["lo_m"] = [-0.004, -0.004]
    d["domain"]["hi_m"] = [0.104, 0.104]
    return d


def test_virtual_walls_hold_the_liquid():
    """Eq. 4.58 alone holds the liquid in the box: over 0.05 s (the liquid settles onto the
    bottom wall) no fluid particle reaches the rows of virtual particles, so the reflective
    safety net behind them is never used, and none comes closer to a wall row than half the
    repulsion range r0 (the Lennard-Jones force grows as r^-13 inside r0)."""
    m = build(coarse_virtual_bubble())
    assert (m.kind == 2).sum() > 0
    m.advance_to(0.05)
    assert m.n_reflections == 0
    fl = m.kind == 0
    wall = 0.002 - 0.004            # wall rows at -2 mm and 102 mm
    gap = np.minimum(m.pos[fl, :2] - wall, (0.1 - wall) - m.pos[fl, :2]).min()
    assert gap > 0.5 * m.lj_r0
