"""Every shipped case validates and runs a couple of steps (PySPH-style example smoke run)."""
from __future__ import annotations

import pytest

import mesosteel
from mesosteel.config import cases_dir, load_case

CASES = sorted(p.stem for p in cases_dir().glob("*.toml"))


@pytest.mark.parametrize("name", CASES)
def test_case_validates_and_runs_two_steps(name, tmp_path):
    cfg = load_case(name)
    assert cfg.description, "every shipped case describes itself in one line"
    s = mesosteel.run(name, out=tmp_path / name, steps=2,
                      overrides={"run.output_every": 2, "run.previews": "none", "run.checkpoint_every": 2},
                      progress=False)
    assert s["status"] == "completed" and s["steps"] == 2
