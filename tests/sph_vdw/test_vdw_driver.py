"""The vdW model through the driver: summary keys, CSV tables, restart bit for bit, and
the initial states (fluid counts, seeded mass fluctuations, the shear ramp)."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import mesosteel
from mesosteel.io.checkpoint import latest_checkpoint, read_checkpoint

from .conftest import vdw_model

SMALL = {"lattice.counts": [8, 8], "run.output_every": 20, "run.checkpoint_every": 20, "run.previews": "none",
         "equilibrium.min_steps": 10**6}


def test_driver_run_summary_tables_and_restart(tmp_path):
    a = mesosteel.run("vdw_drop_vacuum", out=tmp_path / "a", overrides=SMALL, steps=40, progress=False)
    for key in ("vdw_a", "vdw_b", "vdw_k", "mean_temperature", "total_entropy_change", "self_density_floor",
                "kernel", "h", "support", "xsph", "equilibrium_reached"):
        assert key in a, key
    assert (a["vdw_a"], a["vdw_b"], a["vdw_k"]) == (1.018226, 0.3, 1.0)
    js = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert js["total_entropy_change"] == pytest.approx(a["total_entropy_change"])
    for name in ("series", "profile_particles", "profile_grid", "line_x"):
        with open(tmp_path / "a" / f"{name}.csv") as fh:
            rows = list(csv.DictReader(fh))
        assert rows, name
    with open(tmp_path / "a" / "profile_particles.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 64
    from mesosteel.sph.vdw_plot import plot_profiles

    png = plot_profiles(tmp_path / "a")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    from mesosteel.cli import main  # the same through `mesosteel plot DIR --profiles`

    assert main(["plot", str(tmp_path / "a"), "--profiles", "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # 20 steps, then a restart to 40: bit for bit the uninterrupted run
    mesosteel.run("vdw_drop_vacuum", out=tmp_path / "b", overrides=SMALL, steps=20, progress=False)
    mesosteel.run(restart=tmp_path / "b", steps=40, progress=False)
    ra, _ = read_checkpoint(latest_checkpoint(tmp_path / "a" / "checkpoints"))
    rb, _ = read_checkpoint(latest_checkpoint(tmp_path / "b" / "checkpoints"))
    for k in ("pos", "vel", "u", "ds", "sprod"):
        assert np.array_equal(ra[k], rb[k]), k


def test_two_fluids_counts_and_seeded_fluctuations():
    kw = {"lattice.counts": [11, 11], "lattice.fluid_counts": {"A": 61, "B": 60}, "lattice.spacing": 0.75}
    m1 = vdw_model("vdw_two_fluids", **kw)
    m2 = vdw_model("vdw_two_fluids", **kw)
    m3 = vdw_model("vdw_two_fluids", **kw, **{"run.seed": 7})
    assert np.bincount(m1.ftype).tolist() == [61, 60]
    assert np.array_equal(m1.mass, m2.mass) and np.array_equal(m1.ftype, m2.ftype)  # seeded
    assert not np.array_equal(m1.mass, m3.mass)
    # uniform in ±5 % of 0.6: bounded, and the standard deviation 0.03/√3 to within the
    # sampling error of 121 draws (±20 % at 3 sigma)
    assert np.all(np.abs(m1.mass / 0.6 - 1) <= 0.05)
    assert np.std(m1.mass) == pytest.approx(0.03 / np.sqrt(3), rel=0.2)
    # the pair table: only B-B is cohesive
    assert m1.a_pair.tolist() == [[0.0, 0.0], [0.0, 1.018226]]
    with pytest.raises(mesosteel.errors.CaseError, match="fluid_counts"):
        vdw_model("vdw_two_fluids", **{"lattice.counts": [11, 11]})


def test_shear_ramp_against_forced_diffusion():
    """Without cohesion the forced flow is the forced diffusion problem
    ∂v_x/∂t = F cos(ky) + ν ∂²v_x/∂y², v_x(0) = 0, with the solution
    v_x = F (1 − exp(−νk²t))/(νk²) cos(ky), ν = η/ρ. The projection of the particle
    velocities on cos(ky) must follow it (2 %: SPH viscosity error at h/Δx = 2.7 is ~10 %,
    and it enters only through the small νk²t = 0.08 correction)."""
    kw = {"lattice.counts": [16, 16], "lattice.fluid_counts": {"A": 256, "B": 0}, "lattice.mass_fluctuation": 0.0,
          "shear.velocity": 0.05, "shear.ramp_time": 5.0, "run.dt": 0.01, "sph.av_alpha": 0.0, "sph.av_beta": 0.0}
    m = vdw_model("vdw_two_fluids_shear", **kw)
    m.advance(50)
    L = m.length[1]
    kk = 2 * np.pi / L
    amp = 2 * float((m.mass * m.vel[:, 0] * np.cos(kk * m.pos[:, 1])).sum() / m.mass.sum())
    nu = 1.0 / float(m.rho.mean())
    F = 0.05 / 5.0
    t = m.time
    exact = F * (1 - np.exp(-nu * kk**2 * t)) / (nu * kk**2)
    assert amp == pytest.approx(exact, rel=0.02)
    assert abs(float((m.mass * m.vel[:, 0]).sum())) < 1e-12  # the forcing has zero net momentum
    assert m.work_ext > 0
