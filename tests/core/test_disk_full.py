"""A full disk during a run: one line, exit 5, the last good checkpoint kept, the failure
recorded in summary.json and run.log where they can still be written."""
from __future__ import annotations

import errno
import json
import subprocess
import sys

import pytest
import tomli_w

import mesosteel
from mesosteel.errors import WriteError
from mesosteel.io.checkpoint import latest_checkpoint, read_checkpoint


def _case(small_ch, n=64, steps=400):
    small_ch["grid"]["shape"] = [n, n]
    small_ch["run"].update({"steps": steps, "output_every": 10, "checkpoint_every": 20})
    return small_ch


def test_enospc_from_a_writer_is_one_error_and_recorded(tmp_path, small_ch, monkeypatch):
    import mesosteel.driver as drv

    calls = {"n": 0}
    real = drv.write_frame

    def failing(path, *a, **k):
        calls["n"] += 1
        if calls["n"] == 4:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, *a, **k)

    monkeypatch.setattr(drv, "write_frame", failing)
    out = tmp_path / "run"
    with pytest.raises(WriteError, match="no space left") as info:
        mesosteel.run(_case(small_ch, 16, 60), out=out, progress=False)
    assert "--restart" in str(info.value)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"].startswith("failed") and "no space left" in s["status"]
    assert "no space left" in (out / "run.log").read_text()
    read_checkpoint(latest_checkpoint(out / "checkpoints"))  # the last good checkpoint is intact
    # and the run continues from it once there is space again
    monkeypatch.setattr(drv, "write_frame", real)
    assert mesosteel.run(restart=out, progress=False)["status"] == "completed"


@pytest.fixture
def tiny_fs(tmp_path):
    mnt = tmp_path / "tiny"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_full_filesystem_through_the_cli(tiny_fs, tmp_path, small_ch):
    case = tmp_path / "case.toml"
    case.write_text(tomli_w.dumps(_case(small_ch)))
    out = tiny_fs / "run"
    r = subprocess.run([sys.executable, "-m", "mesosteel.cli", "run", str(case), "--out", str(out), "--no-progress"],
                       capture_output=True, text=True, timeout=300)
    err = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.returncode == 5, r.stderr
    assert err[-1].startswith("error: ") and "no space left" in err[-1]
    assert "Traceback" not in r.stderr
    arrays, meta = read_checkpoint(latest_checkpoint(out / "checkpoints"))  # kept, and whole
    assert meta["step"] > 0
