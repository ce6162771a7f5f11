"""Every shipped vdW case, at full size, through the driver for a few outputs: the total
entropy produced is never negative and never decreases from one output to the next, and
the mass is exactly the initial mass."""
from __future__ import annotations

import csv

import pytest

import mesosteel
from mesosteel.config import cases_dir, read_toml

VDW_CASES = sorted(p.stem for p in cases_dir().glob("vdw_*.toml") if read_toml(p).get("model") == "sph_vdw")


def test_the_thesis_cases_are_shipped():
    assert {"vdw_coalescence", "vdw_two_fluids", "vdw_two_fluids_shear", "vdw_drop_vacuum",
            "vdw_drop_vacuum_35"} <= set(VDW_CASES)


@pytest.mark.parametrize("name", VDW_CASES)
def test_entropy_production_never_negative_at_any_output(name, tmp_path):
    s = mesosteel.run(name, out=tmp_path / name, steps=12, progress=False,
                      overrides={"run.output_every": 2, "run.previews": "none", "run.checkpoint_every": 12})
    with open(tmp_path / name / "diagnostics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 7
    prod = [float(r["entropy_produced"]) for r in rows]
    assert prod[0] == 0.0
    assert all(b >= a for a, b in zip(prod, prod[1:])), prod
    assert float(rows[-1]["total_entropy_change"]) >= 0.0
    assert s["mass_change"] == 0.0
