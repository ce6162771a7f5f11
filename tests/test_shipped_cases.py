"""Every shipped case validates and runs a couple of steps (PySPH-style example smoke run),
and its XDMF time series opens in VTK's XDMF reader (the one ParaView uses) with every
output time."""
from __future__ import annotations

import csv

import pytest

import mesosteel
from mesosteel.config import cases_dir, load_case

CASES = sorted(p.stem for p in cases_dir().glob("*.toml"))


def _vtk_times(path):
    """The time steps VTK's XDMF reader finds in ``path`` (None without VTK)."""
    try:
        from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
        from vtkmodules.vtkIOXdmf2 import vtkXdmfReader
    except ImportError:
        return None
    r = vtkXdmfReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    info = r.GetOutputInformation(0)
    key = vtkStreamingDemandDrivenPipeline.TIME_STEPS()
    return list(info.Get(key)) if info.Has(key) else []


@pytest.mark.parametrize("name", CASES)
def test_case_validates_and_runs_two_steps(name, tmp_path):
    cfg = load_case(name)
    assert cfg.description, "every shipped case describes itself in one line"
    out = tmp_path / name
    s = mesosteel.run(name, out=out, steps=2,
                      overrides={"run.output_every": 1, "run.previews": "none", "run.checkpoint_every": 2},
                      progress=False)
    assert s["status"] == "completed" and s["steps"] == 2
    # outputs at steps 0, 1, 2: ParaView must see three distinct times, those of the run
    with open(out / "diagnostics.csv") as fh:
        times = [float(r["time"]) for r in csv.DictReader(fh)]
    assert len(times) == 3
    xdmfs = sorted(out.glob("*.xdmf"))
    assert xdmfs, "every run writes an XDMF time series"
    for x in xdmfs:
        vt = _vtk_times(x)
        if vt is None:
            pytest.skip("VTK not installed")
        assert vt == pytest.approx(times, rel=1e-12, abs=0.0), x.name
