"""The driver: outputs, schedule, bit-for-bit restart, signals, failures, safety of DIR."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

import mesosteel
from mesosteel.errors import CheckpointError, ModelRangeError, OutputError
from mesosteel.io.frames import read_frame


def _final_c(out):
    files = sorted((out / "fields").glob("fields_*.h5"))
    return read_frame(files[-1])["fields"]["c"]


def test_run_writes_everything(tmp_path, small_ch):
    small_ch["run"]["previews"] = "final"
    out = tmp_path / "run"
    s = mesosteel.run(small_ch, out=out, progress=False)
    for key in ("model", "steps", "time", "wall_time_s", "updates_per_s"):
        assert key in s
    assert s["steps"] == 60 and s["status"] == "completed"
    assert json.loads((out / "summary.json").read_text())["steps"] == 60
    assert (out / "case.toml").is_file() and (out / "fields.xdmf").is_file() and (out / "run.log").is_file()
    assert len(list((out / "fields").glob("*.h5"))) == 4  # steps 0, 20, 40, 60
    assert (out / "previews" / "c_00000060.png").is_file()
    assert len(list((out / "checkpoints").glob("ckpt_*.h5"))) == 2  # keep_checkpoints = 2
    # the resolved case file runs again and records the dt that was used
    cfg = mesosteel.load_case(out / "case.toml")
    assert cfg.run.dt == pytest.approx(s["dt"], rel=0, abs=0)


def test_restart_is_bit_for_bit(tmp_path, small_ch):
    full = tmp_path / "full"
    mesosteel.run(small_ch, out=full, progress=False)
    part = tmp_path / "part"
    mesosteel.run(small_ch, out=part, steps=40, progress=False)
    s = mesosteel.run(restart=part, steps=60, progress=False)
    assert s["steps"] == 60
    a, b = _final_c(full), _final_c(part)
    assert np.array_equal(a, b)  # bitwise
    # the XDMF lists each output once, in order
    assert (part / "fields.xdmf").read_text().count("<Grid Name=\"step") == 4


def test_existing_output_needs_force(tmp_path, small_ch):
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, progress=False)
    before = (out / "summary.json").read_text()
    with pytest.raises(OutputError, match="--force"):
        mesosteel.run(small_ch, out=out, progress=False)
    assert (out / "summary.json").read_text() == before
    mesosteel.run(small_ch, out=out, force=True, progress=False)


def test_force_refuses_non_run_directory(tmp_path, small_ch):
    d = tmp_path / "precious"
    d.mkdir()
    (d / "thesis.tex").write_text("keep me")
    with pytest.raises(OutputError, match="not a mesosteel run directory"):
        mesosteel.run(small_ch, out=d, force=True, progress=False)
    assert (d / "thesis.tex").read_text() == "keep me"


def test_corrupt_checkpoint_is_reported(tmp_path, small_ch):
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, steps=40, progress=False)
    ck = sorted((out / "checkpoints").glob("*.h5"))[-1]
    with h5py.File(ck, "r+") as f:
        f["state/c"][3, 3] += 1.0  # silent bit rot
    with pytest.raises(CheckpointError, match="fails its checksum"):
        mesosteel.run(restart=out, steps=60, progress=False)
    ck.write_bytes(b"not an hdf5 file")
    with pytest.raises(CheckpointError, match="cannot read checkpoint"):
        mesosteel.run(restart=out, steps=60, progress=False)


def test_checkpoint_metadata_is_covered_by_the_checksum(tmp_path, small_ch):
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, steps=40, progress=False)
    ck = sorted((out / "checkpoints").glob("*.h5"))[-1]
    with h5py.File(ck, "r+") as f:
        meta = json.loads(f.attrs["meta"])
        t = repr(meta["time"])
        digit = next(i for i in range(len(t) - 1, -1, -1) if t[i].isdigit() and t[i] != "9")
        meta["time"] = float(t[:digit] + str(int(t[digit]) + 1) + t[digit + 1:])  # one digit changed
        f.attrs["meta"] = json.dumps(meta)
    with pytest.raises(CheckpointError, match="metadata .* fails its checksum"):
        mesosteel.run(restart=out, steps=60, progress=False)


def test_nan_stops_with_field_cell_step_and_keeps_checkpoint(tmp_path, small_ch):
    small_ch["initial"] = {"type": "constant", "value": 1e103}
    small_ch["run"].update(check_every=5)
    out = tmp_path / "run"
    with pytest.raises(ModelRangeError) as info:
        mesosteel.run(small_ch, out=out, progress=False)
    err = info.value
    assert err.field == "c" and err.step == 5 and len(err.index) == 2
    s = json.loads((out / "summary.json").read_text())
    assert s["status"].startswith("failed: c is not finite")
    assert not list((out / "checkpoints").glob("*.h5"))  # no bad state checkpointed


def test_sigint_checkpoints_and_restart_matches(tmp_path, small_ch):
    small_ch["grid"]["shape"] = [64, 64]
    small_ch["run"].update(steps=40000, output_every=10000, checkpoint_every=10000, check_every=50)
    case = tmp_path / "case.toml"
    import tomli_w

    case.write_text(tomli_w.dumps(small_ch))
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "mesosteel.cli", "run", str(case), "--out", str(out), "--no-progress"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.time() + 60
    while time.time() < deadline and not (out / "fields" / "fields_00000000.h5").exists():
        time.sleep(0.05)
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "continue with `mesosteel run --restart" in err
    ckpts = sorted((out / "checkpoints").glob("*.h5"))
    assert ckpts
    step = int(ckpts[-1].stem.split("_")[1])
    assert 0 < step < 40000
    # continue only a little past the interruption and compare with a straight run
    target = step + 100
    mesosteel.run(restart=out, steps=target, progress=False)
    straight = tmp_path / "straight"
    mesosteel.run(case, out=straight, steps=target, progress=False)
    assert np.array_equal(_final_c(out), _final_c(straight))


def test_cli_cases_and_info(tmp_path, small_ch):
    p = subprocess.run([sys.executable, "-m", "mesosteel.cli", "cases"], capture_output=True, text=True)
    assert p.returncode == 0 and "default" in p.stdout
    out = tmp_path / "run"
    mesosteel.run(small_ch, out=out, progress=False)
    p = subprocess.run([sys.executable, "-m", "mesosteel.cli", "info", str(out)], capture_output=True, text=True)
    assert p.returncode == 0 and "steps: 60" in p.stdout


def test_outputs_are_readable_by_others(tmp_path, small_ch):
    """Atomic writes go through mkstemp (mode 0600); the final files follow the umask."""
    import stat

    out = tmp_path / "run"
    old = os.umask(0o022)
    try:
        mesosteel.run(small_ch, out=out, progress=False)
    finally:
        os.umask(old)
    for f in (out / "summary.json", out / "fields.xdmf", next((out / "fields").glob("*.h5"))):
        assert stat.S_IMODE(f.stat().st_mode) == 0o644


def test_model_that_finishes_early_stops_the_loop(tmp_path):
    """A model reaching its own end (here SPH's end_time_s) ends the run there: no no-op
    steps are counted and the last output is at the step it finished."""
    from mesosteel.config import load_case

    case = load_case("sph_sod_1d").model_dump(mode="json", exclude_none=True)
    case["run"].update(steps=100000, output_every=50, checkpoint_every=50, previews="none")
    case["sph"]["end_time_s"] = 0.01
    s = mesosteel.run(case, out=tmp_path / "run", progress=False)
    assert s["time"] == pytest.approx(0.01, rel=1e-12) and s["steps"] < 100000
    last = sorted((tmp_path / "run" / "fields").glob("*.h5")) or sorted((tmp_path / "run" / "particles").glob("*.h5"))
    assert int(last[-1].stem.split("_")[1]) == s["steps"]


def test_end_time_sets_steps_and_ends_exactly_there(tmp_path, small_ch):
    """run.end_time: ceil(T/dt) steps of a dt shortened to T/steps; the run ends at T
    (to round-off of the sum of the steps), within the stability limit."""
    free = mesosteel.run(small_ch, out=tmp_path / "free", steps=1, progress=False)
    small_ch["run"]["end_time"] = 0.1
    s = mesosteel.run(small_ch, out=tmp_path / "timed", progress=False)
    n = int(np.ceil(0.1 / free["dt"]))
    assert s["steps"] == n and s["dt"] == pytest.approx(0.1 / n, rel=1e-15) and s["dt"] <= free["dt"]
    assert s["time"] == pytest.approx(0.1, rel=1e-12)


def test_progress_says_kernels_compile_until_the_first_steps_are_done():
    """A first run compiles for minutes: the bar says so, then shows the case and the rate
    counted from the end of the first chunk."""
    from mesosteel.driver import _Progress

    bar = _Progress(True, total=100, start=0, label="case")
    try:
        desc = bar._p.tasks[0].description
        assert "compiling kernels" in desc and "first run" in desc
        bar.update(10)
        assert bar._p.tasks[0].description == "case"
        bar.update(20)
        assert bar._p.tasks[0].fields["rate"] != "-"
    finally:
        bar.close()
