"""The run's record: series that models report, saved in checkpoints by the driver and
restored on a restart, also from checkpoints written before the record existed (their series
were among the model's own arrays)."""
import numpy as np
import pytest

import mesosteel
from mesosteel.io.checkpoint import latest_checkpoint, read_checkpoint, write_checkpoint
from mesosteel.record import Record


def _rec():
    r = Record()
    r.declare("vf", ("step", "time_s", "fraction", "n"), ints=("step", "n"), legacy=("history", "columns"))
    r.declare("series", ("step", "time_s", "energy_J"), legacy=("series", "rows"))
    return r


def test_rows_round_trip_through_checkpoint_arrays():
    r = _rec()
    r.add("vf", (0, 0.0, 0.0, 0))
    r.add("vf", (10, 1e-9, 0.125, 3))
    r.add("series", (0, 0.0, 1 / 3))
    arrays = r.arrays()
    assert set(arrays) == {"record.vf", "record.series"}
    back = _rec()
    back.load(arrays)
    for name in ("vf", "series"):
        assert np.array_equal(back.array(name), r.array(name))
    t = back.table("vf")
    assert t["step"].dtype == np.int64 and t["n"].tolist() == [0, 3]
    assert t["fraction"].dtype == np.float64 and t["fraction"][1] == 0.125
    assert back.row("vf") == {"step": 10, "time_s": 1e-9, "fraction": 0.125, "n": 3}
    assert back.row("series", 0)["energy_J"] == 1 / 3  # bit for bit


def test_legacy_arrays_in_both_orientations():
    back = _rec()
    # one row per column (the phase-field histories) and one row per entry (the SPH series)
    back.load({"history": np.array([[0, 10], [0.0, 1e-9], [0.0, 0.5], [0, 2]], float),
               "series": np.array([[0, 0.0, 2.0], [1, 0.1, 2.5]])})
    assert back.table("vf")["fraction"].tolist() == [0.0, 0.5]
    assert back.array("series").shape == (2, 3) and back.row("series")["energy_J"] == 2.5
    empty = _rec()
    empty.load({"history": np.zeros((4, 0))})  # no series array at all: the series is empty
    assert empty.n_rows("vf") == 0 and empty.n_rows("series") == 0


def test_wrong_columns_and_wrong_rows_are_refused():
    r = _rec()
    with pytest.raises(ValueError, match="3 values for 4 columns"):
        r.add("vf", (0, 0.0, 0.0))
    with pytest.raises(ValueError, match="record vf"):
        r.load({"record.vf": np.zeros((2, 5))})


def test_parts_of_a_composed_model_are_saved_under_their_prefix():
    whole, part = Record(), _rec()
    whole.attach("sph", part)
    part.add("series", (0, 0.0, 1.0))
    arrays = whole.arrays()
    assert set(arrays) == {"record.sph.vf", "record.sph.series"}
    again, again_part = Record(), _rec()
    again.attach("sph", again_part)
    again.load(arrays)
    assert np.array_equal(again_part.array("series"), part.array("series"))
    # an older checkpoint of the composed model: the part's series among "sph.*"
    older, older_part = Record(), _rec()
    older.attach("sph", older_part)
    older.load({"sph.series": np.array([[0, 0.0, 7.0]])})
    assert older_part.row("series")["energy_J"] == 7.0


def _martensite():
    return {"model": "martensite", "name": "m_rec", "description": "two grains, boundary nuclei",
            "run": {"steps": 40, "output_every": 10, "checkpoint_every": 20, "previews": "none", "seed": 5},
            "grid": {"shape": [20, 20, 20]}, "microstructure": {"grains": 2},
            "nucleation": {"boundary_every": 5, "boundary_max": 4}, "analysis": {"record_every": 5}}


def _sph():
    """A periodic 2D gas with a density step (something moves), adaptive steps."""
    return {"model": "sph", "name": "sph_rec", "description": "periodic gas with a density step",
            "run": {"steps": 20, "output_every": 10, "checkpoint_every": 10, "previews": "none"},
            "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 1.3 / 16, "density": "summation",
                    "record_every": 3},
            "fluids": {"gas": {"eos": "ideal_gas", "gamma": 1.4}},
            "domain": {"lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "boundary": "periodic"},
            "block": [{"fluid": "gas", "lo_m": [0.0, 0.0], "hi_m": [0.5, 1.0], "spacing_m": 1 / 16,
                       "density_kg_m3": 1.0, "pressure_Pa": 1.0},
                      {"fluid": "gas", "lo_m": [0.5, 0.0], "hi_m": [1.0, 1.0], "spacing_m": 1 / 16,
                       "density_kg_m3": 0.5, "pressure_Pa": 0.5}]}


#: how the series of each model were stored before the record: (record array, old name, transposed)
_LEGACY = {"martensite": [("record.volume_fraction", "history", True)],
           "sph": [("record.series", "series", False), ("record.bodies", "body_series", False)]}


def _make_legacy(run_dir, model):
    """Rewrite the newest checkpoint of ``run_dir`` in the layout from before the record."""
    ckpt = latest_checkpoint(run_dir / "checkpoints")
    arrays, meta = read_checkpoint(ckpt)
    for new, old, transposed in _LEGACY[model]:
        a = arrays.pop(new)
        arrays[old] = a.T.copy() if transposed else a
    assert not any(k.startswith("record.") for k in arrays)
    write_checkpoint(run_dir / "checkpoints", meta["step"], arrays, meta)


@pytest.mark.parametrize("make,model,table", [(_martensite, "martensite", "volume_fraction"), (_sph, "sph", "series")])
def test_restart_from_a_checkpoint_with_and_without_the_record(tmp_path, make, model, table):
    case = make()
    steps = case["run"]["steps"]
    full = tmp_path / "full"
    mesosteel.run(case, out=full, progress=False)
    reference = (full / f"{table}.csv").read_text()
    assert len(reference.splitlines()) > 4  # header + the records of a few steps
    for layout in ("record", "legacy"):
        part = tmp_path / layout
        mesosteel.run(make(), out=part, steps=steps // 2, progress=False)
        if layout == "legacy":
            _make_legacy(part, model)
        mesosteel.run(restart=part, steps=steps, progress=False)
        assert (part / f"{table}.csv").read_text() == reference, layout
