"""Helpers shared by the MPI tests (a unique module name, unlike conftest): the launcher,
the children's environment and the last written fields of a run."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import mesosteel
from mesosteel.io.frames import read_frame

_LOCAL = Path(sys.executable).parent / "mpiexec"
MPIEXEC = str(_LOCAL) if _LOCAL.exists() else shutil.which("mpiexec")


def mpi_env() -> dict:
    """The children import the same mesosteel as the tests, one Numba thread per rank."""
    src = str(Path(mesosteel.__file__).resolve().parents[1])
    return dict(os.environ, PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]), NUMBA_NUM_THREADS="1")


def mpirun(n: int, *args: str, cwd) -> subprocess.CompletedProcess:
    """``mesosteel run ARGS`` on ``n`` ranks; asserts that it succeeded."""
    cmd = [MPIEXEC, "-n", str(n), "--allow-run-as-root", "--oversubscribe",
           sys.executable, "-m", "mesosteel.cli", "run", *args, "--no-progress"]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, env=mpi_env(), timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return p


def last_fields(out) -> dict:
    """The fields of the newest frame of run directory ``out``."""
    f = sorted((Path(out) / "fields").glob("*.h5"))[-1]
    return read_frame(f)["fields"]
