"""End to end through mesosteel.run: outputs, summary, bit-for-bit restart of an
adaptive-step run."""
import json

import numpy as np

import mesosteel
from mesosteel.io.frames import read_frame

from .test_conservation import periodic_gas


def small():
    d = periodic_gas(2)
    d["name"] = "sph_small"
    d["description"] = "small periodic gas"
    d["run"] = {"steps": 30, "output_every": 10, "checkpoint_every": 10, "previews": "none"}
    # a density bump so that something moves
    d["block"][0]["hi_m"] = [0.5, 1.0]
    d["block"].append({"fluid": "gas", "lo_m": [0.5, 0.0], "hi_m": [1.0, 1.0], "spacing_m": 1 / 16,
                       "density_kg_m3": 0.5, "pressure_Pa": 0.5})
    return d


def test_run_and_restart_bit_for_bit(tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    s = mesosteel.run(small(), out=full, progress=False)
    assert s["status"] == "completed" and s["particles"] == 256
    assert abs(s["energy_drift_rel"]) < 1e-3
    mesosteel.run(small(), out=part, steps=20, progress=False)
    mesosteel.run(restart=part, steps=30, progress=False)
    a = sorted(full.rglob("*.h5"))
    b = sorted(part.rglob("*.h5"))
    fa = [p for p in a if "checkpoint" not in str(p)][-1]
    fb = [p for p in b if "checkpoint" not in str(p)][-1]
    ra, rb = read_frame(fa), read_frame(fb)
    assert ra["step"] == rb["step"] == 30
    np.testing.assert_array_equal(ra["positions"], rb["positions"])
    for k in ("density", "velocity", "internal_energy"):
        np.testing.assert_array_equal(ra["attributes"][k], rb["attributes"][k])
    # the resolved case keeps the adaptive mode although the driver filled in run.dt
    cfg = mesosteel.load_case(part / "case.toml")
    assert cfg.sph.adaptive_dt is True and cfg.run.dt is not None
    summ = json.loads((part / "summary.json").read_text())
    assert summ["steps"] == 30
