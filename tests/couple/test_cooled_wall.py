"""The cooled wall in a falling melt (cases/cooled_wall_shell.toml, reduced): the shell is
attached to the wall (its particles freeze, none float), the melt flows past it, and a
flow parallel to a flat shell leaves the conduction across it unchanged: the shell grows
as with the melt at rest and as the Neumann solution."""
from __future__ import annotations

import copy

import pytest

from mesosteel import run
from mesosteel.config import read_toml, resolve_case_path


def _small(g=-0.0098, steps=1000):
    d = copy.deepcopy(read_toml(resolve_case_path("cooled_wall_shell")))
    d["run"].update(steps=steps, output_every=steps, previews="none")
    d["pf"]["grid"]["shape"] = [60, 20]              # 48 x 16 W0
    fl = d["flow"]
    fl["domain"]["hi_m"] = [48.0, 16.0]
    fl["gravity"]["g_m_s2"] = [0.0, g * (64.0 / 48.0) ** 2 * 0.5]  # peak ~0.5 in the narrower channel
    melt, mould, far = fl["block"]
    melt["hi_m"] = [48.0, 16.0]
    mould["hi_m"] = [0.0, 16.0]
    far["lo_m"], far["hi_m"] = [48.0, 0.0], [54.0, 16.0]
    return d


def test_shell_in_flow_grows_as_at_rest_and_as_neumann(tmp_path):
    flowing = run(_small(), out=tmp_path / "flow", progress=False)
    still = run(_small(g=0.0), out=tmp_path / "still", progress=False)
    assert flowing["liquid_max_speed"] > 0.2                 # the melt does flow past the shell
    assert still["liquid_max_speed"] < 1e-6
    assert flowing["frozen_particles"] > 0 and flowing["released_total"] == 0
    # ∇U ⟂ v for a flat shell: the advection term vanishes up to the SPH noise in v_x
    assert flowing["shell_thickness"] == pytest.approx(still["shell_thickness"], rel=0.01)
    # thin-interface limit = Stefan problem (see tests/solidification/test_wall.py); 3 %
    # for the coarser start-up at this size
    assert still["shell_thickness"] == pytest.approx(still["shell_thickness_estimate"], rel=0.03)
