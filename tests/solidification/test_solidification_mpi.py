"""The solidification model distributed over 2 ranks gives the serial bits (fields and
diagnostics, the tip crossing sitting on the rank boundary)."""
from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import mesosteel
from mesosteel.io.frames import read_frame

pytest.importorskip("mpi4py")
MPIEXEC = str(Path(sys.executable).parent / "mpiexec") if (Path(sys.executable).parent / "mpiexec").exists() \
    else shutil.which("mpiexec")
if MPIEXEC is None:
    pytest.skip("no mpiexec", allow_module_level=True)

# 24 planes split 12 + 12 at x = 9.6; the φ = 0 crossing (r = 9.4) lies between the last
# plane of rank 0 (x = 9.2) and the first of rank 1 (x = 10.0)
CASE = {
    "model": "solidification", "name": "sol_mpi", "description": "BM3 parameters, tip across ranks",
    "run": {"steps": 40, "output_every": 20, "previews": "none"},
    "grid": {"shape": [24, 16], "spacing": 0.8, "boundary": "noflux"},
    "seed": {"radius": 9.4},
}


def _last(out):
    return read_frame(sorted((Path(out) / "fields").glob("*.h5"))[-1])["fields"]


def _diag(out):
    with open(Path(out) / "diagnostics.csv") as fh:
        return list(csv.DictReader(fh))


def test_two_ranks_give_serial_bits(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(CASE))
    mesosteel.run(CASE, out=tmp_path / "serial", progress=False)
    src = str(Path(mesosteel.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]), NUMBA_NUM_THREADS="1")
    cmd = [MPIEXEC, "-n", "2", "--allow-run-as-root", "--oversubscribe", sys.executable, "-m", "mesosteel.cli",
           "run", str(path), "--out", str(tmp_path / "r2"), "--no-progress"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    a, b = _last(tmp_path / "serial"), _last(tmp_path / "r2")
    for name in ("phi", "U"):
        assert np.array_equal(a[name], b[name]), name
    da, db = _diag(tmp_path / "serial"), _diag(tmp_path / "r2")
    assert da == db  # every diagnostic, tip position included, as the same text
    # linear interpolation of φ = −tanh((x − 9.4)/√2) between centres 0.8 apart:
    # position error ≤ Δx² max|φ''| / (8 |φ'(0)|) = 0.64 · 0.385 / (8 · 0.707) ≈ 0.044
    assert abs(float(da[0]["tip_x"]) - 9.4) < 0.044
