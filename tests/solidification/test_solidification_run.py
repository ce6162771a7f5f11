"""The small BM3 case end to end through mesosteel.run: outputs, diagnostics, restart."""
from __future__ import annotations

import csv

import numpy as np
import pytest

import mesosteel
from mesosteel.io.frames import read_frame

FAST = {"run.output_every": 100, "run.checkpoint_every": 100}


def _rows(out):
    with open(out / "diagnostics.csv") as fh:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def test_small_bm3_runs_and_grows(tmp_path):
    out = tmp_path / "bm3"
    s = mesosteel.run("solidification_bm3_small", out=out, steps=300, overrides=FAST, progress=False)
    assert s["status"] == "completed" and s["steps"] == 300
    rows = _rows(out)
    assert [r["step"] for r in rows] == [0, 100, 200, 300]
    tips = [r["tip_x"] for r in rows]
    assert tips[0] == pytest.approx(8.0, abs=2e-3)  # the seed radius (φ = 0 contour)
    assert all(b > a for a, b in zip(tips, tips[1:]))  # the tip advances into the undercooled melt
    assert all(b["solid_volume"] > a["solid_volume"] for a, b in zip(rows, rows[1:]))
    assert max(abs(r["enthalpy_drift"]) for r in rows) < 1e-12  # ∫(U − φ/2) conserved (no-flux)
    f = read_frame(sorted((out / "fields").glob("fields_*.h5"))[-1])["fields"]
    assert set(f) == {"phi", "U"} and f["phi"].shape == (64, 64)
    # latent heat: U rose above Δ = −0.3 near the solid, and φ stays in [−1, 1]
    assert f["U"].max() > -0.2 and f["U"].min() >= -0.3 - 1e-12
    assert np.abs(f["phi"]).max() <= 1.0 + 1e-9


def test_small_bm3_restart_is_bit_for_bit(tmp_path):
    full, part = tmp_path / "full", tmp_path / "part"
    mesosteel.run("solidification_bm3_small", out=full, steps=200, overrides=FAST, progress=False)
    mesosteel.run("solidification_bm3_small", out=part, steps=100, overrides=FAST, progress=False)
    mesosteel.run(restart=part, steps=200, progress=False)
    a = read_frame(sorted((full / "fields").glob("*.h5"))[-1])["fields"]
    b = read_frame(sorted((part / "fields").glob("*.h5"))[-1])["fields"]
    assert np.array_equal(a["phi"], b["phi"]) and np.array_equal(a["U"], b["U"])


def test_kelvin_temperature_in_frames(tmp_path):
    # Fe: T_m = 1811 K, L/c_p ≈ 2.47e5 J/kg / 820 J/(kg K) ≈ 301 K (illustrative values)
    out = tmp_path / "k"
    mesosteel.run("solidification_bm3_small", out=out, steps=10,
                  overrides={"run.output_every": 10, "solidification.melting_temperature_K": 1811.0,
                             "solidification.hyperconductive_K": 301.0}, progress=False)
    f = read_frame(sorted((out / "fields").glob("*.h5"))[-1])["fields"]
    assert np.allclose(f["T"], 1811.0 + 301.0 * f["U"], rtol=0, atol=1e-9)
    assert f["T"][-1, -1] == pytest.approx(1811.0 - 0.3 * 301.0, abs=1e-9)  # far melt still at Δ = −0.3
