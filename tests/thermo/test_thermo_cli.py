"""`mesosteel thermo` commands through the stand-alone main(argv) of mesosteel.thermo.cli."""
from __future__ import annotations

import csv
import json

import pytest

from mesosteel.thermo import FeC
from mesosteel.thermo.cli import main


@pytest.fixture(scope="module")
def db():
    return FeC()


def test_point_json_reports_the_api_values(capsys, db):
    assert main(["thermo", "point", "--T", "673.15", "--x", "0.0111", "--json",
                 "--molar-volume", "1e-6"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["BCC_A2"]["G_J_per_mol"] == db.gibbs("BCC_A2", 0.0111, 673.15)
    assert res["FCC_A1"]["mu_C_J_per_mol"] == db.chemical_potentials("FCC_A1", 0.0111, 673.15)[1]
    assert res["FCC_A1"]["d2G_dx2_J_per_mol"] == db.d2gibbs("FCC_A1", 0.0111, 673.15)
    assert res["K_J_per_m3"] == pytest.approx(-1780e6, abs=0.5e6)  # docs/thesis-notes.md §1.4, thesis -1.8e9
    # T0 at this x: G_a = G_g there
    assert db.delta_g(0.0111, res["T0_K"]) == pytest.approx(0.0, abs=1e-8)
    assert res["T0prime_K"] < res["T0_K"]


def test_point_text_and_bad_input(capsys):
    assert main(["thermo", "point", "--T", "993.15", "--x", "0.0111"]) == 0
    out = capsys.readouterr().out
    assert "ferrite" in out and "T0 =" in out
    assert main(["thermo", "point", "--T", "993.15", "--x", "0.7"]) == 2
    assert "--x" in capsys.readouterr().err


def test_diagram_writes_png_and_csv(tmp_path, db):
    out = tmp_path / "fe-c.png"
    assert main(["thermo", "diagram", "--out", str(out), "--points", "6"]) == 0
    assert out.stat().st_size > 10_000
    with open(out.with_suffix(".csv"), newline="") as fh:
        rows = list(csv.DictReader(fh))
    names = {r["line"] for r in rows}
    assert {"T0", "alpha/alpha+Fe3C", "gamma/gamma+Fe3C (Acm)", "eutectoid"} <= names
    # every alpha/gamma point in the CSV is a common tangent of the API
    for r in rows:
        if r["line"] == "gamma/alpha+gamma (metastable)":
            T, x = float(r["T_K"]), float(r["x_C"])
            assert x == pytest.approx(db.alpha_gamma_boundary(T)[1], rel=1e-9)


def test_tangent_writes_png(tmp_path, capsys):
    out = tmp_path / "t.png"
    assert main(["thermo", "tangent", "--T", "1000.15", "--out", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert "x_gamma" in capsys.readouterr().out
    assert main(["thermo", "tangent", "--T", "1300", "--out", str(out)]) == 2
