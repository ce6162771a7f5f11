"""The two-way coupled dendrite in an SPH melt (``model = "solidification_flow"``).

Checks: with the melt at rest the coupled solver gives the stand-alone phase-field dendrite
(tip within 2 %; at rest the liquid exerts no force and the interpolated velocity
is exactly zero, so the tips agree to round-off); in a flow the arm facing it grows faster
(the effect reproduced with the prescribed flow, here with the velocity computed by SPH);
frozen particles sit in the solid and are at rest; restart is bit-for-bit; the SPH box must
be the grid's box.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

from mesosteel import run
from mesosteel.config import read_toml, resolve_case_path
from mesosteel.errors import CaseError
from mesosteel.io.frames import read_frame


def _small(v=1.0, steps=600):
    d = read_toml(resolve_case_path("dendrite_in_flow"))
    d = copy.deepcopy(d)
    d["run"].update(steps=steps, output_every=steps // 2, previews="none")
    d["pf"]["grid"]["shape"] = [100, 60]  # 80 x 48 W0
    d["pf"]["seed"]["centre"] = [40.0, 24.0]
    d["flow"]["domain"]["hi_m"] = [80.0, 48.0]
    fluid, bottom, top = d["flow"]["block"]
    fluid["hi_m"] = [80.0, 48.0]
    fluid["velocity_m_s"] = [v, 0.0]
    bottom["hi_m"] = [80.0, 0.0]
    top["lo_m"], top["hi_m"] = [0.0, 48.0], [80.0, 52.8]
    return d


def test_melt_at_rest_reproduces_the_standalone_dendrite(tmp_path):
    case = _small(v=0.0)
    s = run(case, out=tmp_path / "coupled", progress=False)
    alone = {"model": "solidification", "name": "alone", "run": dict(case["run"]), "grid": case["pf"]["grid"],
             "solidification": case["pf"]["solidification"], "seed": case["pf"]["seed"],
             "flow": {"velocity": [0.0, 0.0]}}  # zero flow: the arm lengths in summary.json, nothing advected
    alone["run"]["dt"] = s["dt"]
    a = run(alone, out=tmp_path / "alone", progress=False)
    for arm in ("tip_upstream", "tip_downstream"):  # the criterion: tip within 2 %
        assert s[arm] == pytest.approx(a[arm], rel=0.02)
    assert s["solid_fraction"] == pytest.approx(a["solid_fraction"], rel=0.02)
    assert s["liquid_max_speed"] < 1e-9  # a lattice at rest between particle walls stays at rest
    assert s["frozen_particles"] > 0


def test_sph_flow_makes_the_upstream_arm_grow_faster(tmp_path):
    s = run(_small(v=1.0), out=tmp_path / "flow", progress=False)
    # a difference of more than one cell (0.8) after 600 steps (the prescribed-flow case
    # of the same size gives several cells, tests/solidification/test_flow.py)
    assert s["tip_upstream"] - s["tip_downstream"] > 0.8
    assert 0.5 < s["liquid_mean_vx"] <= 1.0 + 1e-9  # the crystal slows the melt, nothing drives it


def test_frozen_particles_are_in_the_solid_and_at_rest(tmp_path):
    out = tmp_path / "f"
    run(_small(v=1.0, steps=300), out=out, progress=False)
    fields = read_frame(sorted((out / "fields").glob("*.h5"))[-1])["fields"]
    parts = read_frame(sorted((out / "particles").glob("*.h5"))[-1])
    frozen = parts["attributes"]["frozen"].astype(bool)
    assert frozen.sum() > 10
    vel = parts["attributes"]["velocity"]
    assert np.all(vel[frozen] == 0.0)
    # the grid cell under each frozen particle is solid or in the interface (φ > −0.5)
    pos = parts["positions"][frozen, :2]
    i = np.minimum((pos[:, 0] / 0.8).astype(int), 99)
    j = np.minimum((pos[:, 1] / 0.8).astype(int), 59)
    assert np.all(fields["phi"][i, j] > -0.5)
    # the liquid velocity on the grid vanishes deep in the solid
    solid = fields["phi"] > 0.9
    assert np.abs(fields["velocity_x"][solid]).max() < 0.25


def test_restart_is_bit_for_bit(tmp_path):
    full = tmp_path / "full"
    run(_small(v=1.0, steps=200), out=full, progress=False)
    half = tmp_path / "half"
    run(_small(v=1.0, steps=200), out=half, overrides={"run.steps": 100, "run.output_every": 100}, progress=False)
    run(restart=half, steps=200, progress=False)
    a = read_frame(sorted((full / "fields").glob("*.h5"))[-1])
    b = read_frame(sorted((half / "fields").glob("*.h5"))[-1])
    assert a["step"] == b["step"] == 200
    for k in ("phi", "U", "velocity_x"):
        assert np.array_equal(a["fields"][k], b["fields"][k])
    pa = read_frame(sorted((full / "particles").glob("*.h5"))[-1])
    pb = read_frame(sorted((half / "particles").glob("*.h5"))[-1])
    assert np.array_equal(pa["positions"], pb["positions"])


def test_sph_box_must_be_the_grid_box(tmp_path):
    case = _small()
    case["flow"]["domain"]["hi_m"] = [70.0, 48.0]
    with pytest.raises(CaseError, match="flow.domain"):
        run(case, out=tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()


def test_alloy_dendrite_grows_into_the_flow(tmp_path):
    """The solute model in the coupled run: the liquid carries the rejected solute
    downstream, so the arm facing the flow grows faster (measured 17.8 against 13.8
    W0, 15.8 for both without flow, after 600 steps)."""
    d = _small(v=1.0, steps=600)
    d["pf"]["solidification"] = {"model": "alloy", "partition": 0.15, "diffusivity": 2.0, "eps4": 0.05,
                                 "undercooling": -0.55}
    s = run(d, out=tmp_path / "alloy", progress=False)
    assert s["tip_upstream"] > s["tip_downstream"] + 2.0 * 0.8   # more than two cells
    assert s["solute"] > 0
