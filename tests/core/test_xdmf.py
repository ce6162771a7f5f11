"""The .xdmf time series opens in an independent reader (VTK's XDMF reader)."""
from __future__ import annotations

import copy

import numpy as np
import pytest

import mesosteel
from mesosteel.io.frames import read_frame, write_frame, write_xdmf
from mesosteel.model import ParticleFrame

vtkIOXdmf2 = pytest.importorskip("vtkmodules.vtkIOXdmf2")
from vtkmodules.util.numpy_support import vtk_to_numpy  # noqa: E402
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline  # noqa: E402


def _reader(path):
    r = vtkIOXdmf2.vtkXdmfReader()
    r.SetFileName(str(path))
    r.UpdateInformation()
    return r


def _times(r):
    return list(r.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS()))


def _at_time(r, t):
    r.UpdateTimeStep(t)
    return r.GetOutputDataObject(0)


@pytest.mark.parametrize("shape", [[6, 4, 3], [7, 5]])
def test_grid_series_read_by_vtk(tmp_path, small_ch, shape):
    case = copy.deepcopy(small_ch)
    case["grid"]["shape"] = shape
    case["grid"]["spacing"] = 0.5
    out = tmp_path / "run"
    s = mesosteel.run(case, out=out, progress=False)
    r = _reader(out / "fields.xdmf")
    times = _times(r)
    assert len(times) == 4 and times[-1] == pytest.approx(s["time"])
    files = sorted((out / "fields").glob("*.h5"))
    for t, f in zip(times, files):
        img = _at_time(r, t)
        dims = img.GetDimensions()
        assert dims[: len(shape)] == tuple(n + 1 for n in shape)  # node counts: one more than cells
        assert img.GetSpacing()[0] == pytest.approx(0.5)
        vtk_c = vtk_to_numpy(img.GetCellData().GetArray("c"))
        ours = read_frame(f)["fields"]["c"]
        assert np.array_equal(vtk_c, ours.ravel(order="F"))  # VTK: x fastest


def test_particle_series_read_by_vtk(tmp_path):
    rng = np.random.default_rng(0)
    entries = []
    for step in (0, 10):
        pos = rng.random((50, 2))
        vel = rng.random((50, 2))
        fr = ParticleFrame(positions=pos, attributes={"density": rng.random(50), "velocity": vel,
                                                      "fluid_type": np.arange(50, dtype=np.int32) % 3 - 1})
        rel = f"particles/particles_{step:08d}.h5"
        write_frame(tmp_path / rel, fr, step, step * 0.1)
        entries.append((step, step * 0.1, rel))
    write_xdmf(tmp_path / "particles.xdmf", entries)
    r = _reader(tmp_path / "particles.xdmf")
    assert _times(r) == pytest.approx([0.0, 1.0])
    pd = _at_time(r, 1.0)
    assert pd.GetNumberOfPoints() == 50
    pts = vtk_to_numpy(pd.GetPoints().GetData())
    ours = read_frame(tmp_path / entries[1][2])
    assert np.allclose(pts[:, :2], ours["positions"]) and np.all(pts[:, 2] == 0)
    v = vtk_to_numpy(pd.GetPointData().GetArray("velocity"))
    assert v.shape == (50, 3) and np.allclose(v[:, :2], ours["attributes"]["velocity"][:, :2])
    ft = vtk_to_numpy(pd.GetPointData().GetArray("fluid_type"))
    assert ft.min() == -1


def test_series_follows_a_rewritten_file(tmp_path):
    """Each file's block is read once and kept; a file written again (a restarted run
    replaces its later outputs) is described anew."""
    from mesosteel.model import GridFrame

    def frame(names):
        return GridFrame(fields={n: np.zeros((4, 3, 2)) for n in names}, spacing=(1.0,) * 3, length_unit="m",
                         units={n: "1" for n in names})

    entries = [(0, 0.0, "fields/fields_00000000.h5"), (5, 0.5, "fields/fields_00000005.h5")]
    for (step, t, rel), names in zip(entries, (["phi"], ["phi"])):
        write_frame(tmp_path / rel, frame(names), step, t)
    write_xdmf(tmp_path / "fields.xdmf", entries)
    assert "carbon" not in (tmp_path / "fields.xdmf").read_text()
    write_frame(tmp_path / entries[1][2], frame(["phi", "carbon"]), 5, 0.5)
    write_xdmf(tmp_path / "fields.xdmf", entries)
    text = (tmp_path / "fields.xdmf").read_text()
    assert text.count("fields_00000005.h5:/carbon") == 1 and text.count(":/phi") == 2
    r = _reader(tmp_path / "fields.xdmf")
    assert _times(r) == pytest.approx([0.0, 0.5])
