"""End to end through mesosteel.run: outputs, tables, summary and a bit-for-bit restart."""
import csv
import json

import numpy as np

import mesosteel
from mesosteel.io import read_frame


def _case():
    return {
        "model": "martensite", "name": "m_e2e", "description": "two grains, boundary nuclei",
        "run": {"steps": 40, "output_every": 20, "previews": "none", "seed": 5},
        "grid": {"shape": [24, 24, 24]},
        "microstructure": {"grains": 2},  # random Voronoi seeds and orientations (run.seed)
        "nucleation": {"boundary_every": 5, "boundary_max": 6},
    }


def _final(out):
    files = sorted((out / "fields").glob("fields_*.h5"))
    return read_frame(files[-1])["fields"]


def test_run_and_restart(tmp_path):
    full = tmp_path / "full"
    s = mesosteel.run(_case(), out=full, progress=False)
    assert s["status"] == "completed" and s["steps"] == 40
    assert s["n_plates"] == 6 and s["time_unit"] == "s"
    summ = json.loads((full / "summary.json").read_text())
    assert summ["driving_force_scale"] == 48.0
    rows = list(csv.DictReader((full / "plates.csv").read_text().splitlines()))
    assert len(rows) == 6 and {"variant", "normal_angle_deg", "predicted_normal_x"} <= set(rows[0])
    vf = list(csv.DictReader((full / "volume_fraction.csv").read_text().splitlines()))
    assert len(vf) >= 1
    part = tmp_path / "part"
    mesosteel.run(_case(), out=part, steps=20, progress=False)
    mesosteel.run(restart=part, steps=40, progress=False)
    a, b = _final(full), _final(part)
    for name in ("phi", "grain_id", "driving_force"):
        assert np.array_equal(a[name], b[name]), name
