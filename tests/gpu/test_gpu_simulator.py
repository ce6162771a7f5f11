"""Runs the CUDA kernel tests (tests/gpu/sim) in Numba's CUDA simulator, in a subprocess.

The simulator must be switched on (NUMBA_ENABLE_CUDASIM=1) before Numba is imported, and
it replaces ``numba.cuda`` for the whole process; a subprocess keeps the rest of the suite
on the real Numba. Skips, with the reason, when numba-cuda (or the CUDA runtime library
its simulator loads, wheel ``nvidia-cuda-runtime-cu12``) is missing.
"""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _sim_env():
    env = dict(os.environ)
    env["NUMBA_ENABLE_CUDASIM"] = "1"
    src = str(ROOT / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _simulator_problem() -> str | None:
    if importlib.util.find_spec("numba_cuda") is None:
        return "numba-cuda is not installed (pip install -e '.[test]' or '.[cuda]')"
    r = subprocess.run([sys.executable, "-c", "from numba import cuda; cuda.to_device([1.0])"],
                       env=_sim_env(), capture_output=True, text=True, timeout=120)
    if r.returncode:
        last = (r.stderr.strip().splitlines() or ["?"])[-1]
        return f"numba-cuda's simulator does not start ({last}); install nvidia-cuda-runtime-cu12"
    return None


def test_cuda_kernels_in_simulator():
    why = _simulator_problem()
    if why:
        pytest.skip(why)
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", str(ROOT / "tests" / "gpu" / "sim")],
                       cwd=ROOT, env=_sim_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-6000:] + r.stderr[-3000:]
    assert " passed" in r.stdout, r.stdout[-3000:]
