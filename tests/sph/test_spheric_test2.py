"""SPHERIC Test 2 (Kleefsman et al. 2005; Issa & Violeau 2006): the shipped case builds the
test's geometry (particle counts from the tank, column and box dimensions, walls without
gaps or overlaps, gauges and pressure sensors where the test description puts them), the
probes read a still tank's depth and hydrostatic pressure, and a coarse ``--set`` version
runs a few steps. The measured series it is compared with are in validation.md."""
from __future__ import annotations

import json

import numpy as np
import pytest

import mesosteel
from mesosteel.errors import CaseError
from mesosteel.registry import get_model_class

DX = 0.0322  # the case's spacing
# Test 2 dimensions [m] (Issa & Violeau 2006, Figs 6-7)
TANK = (3.22, 1.0, 1.0)
COLUMN = (1.228, 1.0, 0.55)
BOX_LO, BOX_HI = (0.6635, 0.295, 0.0), (0.8245, 0.698, 0.161)
GAUGES_X = {"H1": 0.496, "H2": 0.992, "H3": 1.488, "H4": 2.638}
SENSOR_Y = 0.295 + 0.176
SENSOR_OFFSETS = (0.021, 0.061, 0.101, 0.141)


@pytest.fixture(scope="module")
def model():
    case = mesosteel.load_case("sph_spheric_test2")
    return get_model_class("sph")(case)


def _lattice_count(extent):
    return int(np.prod([round(e / DX) for e in extent]))


def test_case_builds_the_test2_geometry(model):
    pos, kind = model.pos, model.kind
    fl = kind == 0
    # the column on the lattice: round(1.228/dx) x round(1/dx) x round(0.55/dx)
    assert fl.sum() == _lattice_count(COLUMN) == 38 * 31 * 17
    assert pos[fl, 0].min() > TANK[0] - COLUMN[0] and pos[fl, 0].max() < TANK[0]
    assert pos[fl, 2].max() < COLUMN[2]
    fixed = pos[kind == 1]
    in_box = np.all((fixed >= BOX_LO) & (fixed < np.add(BOX_HI, 0.5 * DX)), axis=1)
    # the box: 5 x 13 x 5 particles from its corner (0.403/dx = 12.5 rounds up)
    assert in_box.sum() == round(0.161 / DX) * round(0.403 / DX) * round(0.161 / DX) == 325
    assert np.allclose(fixed[in_box].min(0), np.add(BOX_LO, 0.5 * DX))
    walls = fixed[~in_box]
    inside = np.all((walls > 0) & (walls < TANK), axis=1)
    assert not inside.any()  # every other fixed particle is outside the tank
    # three layers outside the floor and the four side walls, none above the tank
    assert walls.min(0) == pytest.approx([-2.5 * DX] * 3)
    assert walls[:, 0].max() == pytest.approx(TANK[0] + 2.5 * DX)
    assert walls[:, 1].max() == pytest.approx(TANK[1] + 2.5 * DX)
    assert walls[:, 2].max() < TANK[2]
    floor = (TANK[0] / DX + 6) * (round(TANK[1] / DX) + 6) * 3
    sides = 2 * 3 * round(TANK[1] / DX) * round(TANK[2] / DX) + 2 * 3 * (TANK[0] / DX + 6) * round(TANK[2] / DX)
    assert walls.shape[0] == round(floor + sides)
    # no two particles closer than the spacing: the blocks neither overlap nor leave a layer out
    from scipy.spatial import cKDTree

    d, _ = cKDTree(pos).query(pos, k=2)
    assert d[:, 1].min() == pytest.approx(DX, rel=1e-9)


def test_gauges_and_sensors_where_the_test_puts_them(model):
    cfg = model.case.probes
    assert {g.name: g.x_m for g in cfg.height} == GAUGES_X
    assert all(g.y_m == 0.5 for g in cfg.height)
    pts = {p.name: p.point_m for p in cfg.pressure}
    for k, dz in enumerate(SENSOR_OFFSETS):
        # P1-P4 on the front face (x = 0.8245), P5-P8 on the top, one spacing out into the liquid
        assert pts[f"P{k + 1}"] == pytest.approx([BOX_HI[0] + DX, SENSOR_Y, dz], abs=1e-4)
        assert pts[f"P{k + 5}"] == pytest.approx([BOX_HI[0] - dz, SENSOR_Y, BOX_HI[2] + DX], abs=1e-4)
    row = model.record.row("probes", 0)
    # at t = 0: the reservoir gauge reads the column (17 layers), the tank is dry
    assert row["H4_m"] == pytest.approx(17 * DX, abs=0.5 * DX)
    assert row["H1_m"] == row["H2_m"] == row["H3_m"] == 0.0
    assert all(row[f"P{k}_Pa"] == 0.0 for k in range(1, 9))
    assert row["x_min_m"] == pytest.approx(TANK[0] - COLUMN[0] + 0.5 * DX)  # the column's front


STILL = {
    "model": "sph", "name": "still_tank",
    "run": {"steps": 1, "output_every": 1, "previews": "none"},
    "sph": {"dimension": 3, "kernel": "wendland_c2", "h_m": 1.3 * 0.025, "density": "continuity",
            "av_alpha": 0.1, "av_beta": 0.0},
    "fluids": {"water": {"eos": "tait", "rho0_kg_m3": 1000.0, "c0_m_s": 20.0, "gamma": 7.0, "min_pressure_Pa": 0.0}},
    "domain": {"lo_m": [0.0, 0.0, 0.0], "hi_m": [0.4, 0.3, 0.5], "boundary": "reflective"},
    "gravity": {"g_m_s2": [0.0, 0.0, -9.81]},
    "block": [{"fluid": "water", "lo_m": [0.0, 0.0, 0.0], "hi_m": [0.4, 0.3, 0.3], "spacing_m": 0.025,
               "density_kg_m3": 1000.0, "hydrostatic": True}],
    "walls": {"fluid": "water", "spacing_m": 0.025, "layers": 3},
    "probes": {"height": [{"name": "H", "x_m": 0.2, "y_m": 0.15}],
               "pressure": [{"name": "P", "point_m": [0.2, 0.15, 0.15]}, {"name": "Pair", "point_m": [0.2, 0.15, 0.4]},
                            {"name": "Pcorner", "point_m": [0.025, 0.15, 0.021]}]},
}


def test_probes_read_depth_and_hydrostatic_pressure_of_a_still_tank():
    model = get_model_class("sph")(mesosteel.load_case(STILL))
    row = model.record.row("probes", 0)
    # the c = 0.5 level of a planar surface lies within half a spacing of it
    assert row["H_m"] == pytest.approx(0.3, abs=0.5 * 0.025)
    # Shepard interpolation of the hydrostatic pressure ρ g (H − z), a linear field, at a
    # point whose kernel support (0.065 m) stays in the liquid: exact up to the lattice's
    # asymmetry, well under 1 %
    assert row["P_Pa"] == pytest.approx(1000.0 * 9.81 * 0.15, rel=0.01)
    assert row["Pair_Pa"] == 0.0  # in the air
    # a sensor in the corner of wall and floor (like P1) is wet although the walls take most
    # of its kernel support; the one-sided average of the particles around it is biased by
    # the lowest layer's offset (half a spacing: 0.0125 m of the 0.279 m head, 4.5 %) at most
    assert row["Pcorner_Pa"] == pytest.approx(1000.0 * 9.81 * (0.3 - 0.021), rel=0.045)


def test_walls_need_a_known_fluid():
    bad = dict(STILL, walls={"fluid": "oil", "spacing_m": 0.025})
    with pytest.raises(CaseError, match="walls.fluid = 'oil'"):
        get_model_class("sph")(mesosteel.load_case(bad))


# the case at 0.1 m spacing (a few thousand particles), a few steps
TINY = ["block.0.spacing_m=0.1", "walls.spacing_m=0.1", "sph.h_m=0.13", "run.steps=4", "run.output_every=2",
        "sph.record_every=2", "run.previews=none"]


def test_tiny_set_version_runs(tmp_path):
    summary = mesosteel.run("sph_spheric_test2", out=tmp_path / "o", overrides=TINY, progress=False)
    assert summary["steps"] == 4
    assert summary["fluid_particles"] == 12 * 10 * 6
    probes = np.genfromtxt(tmp_path / "o" / "probes.csv", delimiter=",", names=True)
    assert list(probes["step"]) == [0, 2, 4]
    assert set(summary["probes"]) >= {"H4_m", "P1_Pa", "front_arrival_s"}
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["probes"]["H4_m"]["max"] > 0.5
