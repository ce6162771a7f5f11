"""Full-size vacuum drop of App. G (30 x 30, Lucy, support 2, H = 2h, dt = 0.005) to the
equilibrium criterion: about 25 000 steps, 10 minutes on a shared 2-core machine."""
from __future__ import annotations

import csv

import numpy as np
import pytest

import mesosteel
from mesosteel.io.frames import list_outputs, load_frame


@pytest.mark.slow
def test_full_vacuum_drop(tmp_path):
    s = mesosteel.run("vdw_drop_vacuum", out=tmp_path / "drop", progress=False)
    assert s["equilibrium_reached"] and s["n_drops"] == 1
    # the issue: core liquid density of the clustered drop within 5 % of Maxwell's
    assert abs(s["core_density_rel_error"]) < 0.05
    # the issue: energy balance to 1 % (no heat crosses the vacuum boundary)
    assert abs(s["energy_balance_rel"]) < 0.01
    with open(tmp_path / "drop" / "diagnostics.csv") as fh:
        prod = [float(r["entropy_produced"]) for r in csv.DictReader(fh)]
    assert prod[0] == 0.0 and all(b >= a for a, b in zip(prod, prod[1:]))
    # entropy consistency: the accumulated total is the state-function difference
    fs = list_outputs(tmp_path / "drop")
    f0, _, _ = load_frame(fs[0])
    f1, _, _ = load_frame(fs[-1])

    def sfun(f):
        rho, T = f.attributes["density"], f.attributes["temperature"]
        return np.log((1 - 0.3 * rho) / rho) + np.log(T)

    thermo = float((f0.attributes["mass"] * (sfun(f1) - sfun(f0))).sum())
    assert s["total_entropy_change"] == pytest.approx(thermo, rel=1e-3)
