"""End to end through mesosteel.driver.run: outputs, summary.json, CSV tables, restart."""
import json

import numpy as np

from mesosteel.driver import run

OVR = {"grid.shape": [20, 20, 20], "run.output_every": 20, "run.checkpoint_every": 20, "run.previews": "none"}


def test_run_writes_summary_tables_and_restarts(tmp_path):
    a = run("bainite_single_subunit", tmp_path / "a", {**OVR, "run.steps": 40})
    for k in ("temperature_K", "x_mean", "bainite_fraction", "x_austenite_mean", "x_ferrite_mean"):
        assert k in a
    assert (tmp_path / "a" / "summary.json").is_file()
    for name in ("history", "subunits", "sheaves", "profiles"):
        assert (tmp_path / "a" / f"{name}.csv").is_file()
    run("bainite_single_subunit", tmp_path / "b", {**OVR, "run.steps": 20})
    b = run(restart=tmp_path / "b", overrides={"run.steps": 40})
    s_a = json.loads((tmp_path / "a" / "summary.json").read_text())
    for k in ("bainite_fraction", "x_austenite_mean", "x_ferrite_mean"):
        assert b[k] == s_a[k]        # bit-for-bit continuation
    assert np.isfinite(a["x_ferrite_mean"])
