"""On a shared machine the default must not stall: mesosteel picks Numba's workqueue
threading layer (threads sleep when idle) unless the user chose a layer
(docs/performance.md, "Threads on a shared machine")."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

_PROBE = """
import tempfile, numba, mesosteel
with tempfile.TemporaryDirectory() as d:
    mesosteel.run("pfhub_bm1a", out=d + "/r", steps=2, overrides={"grid.shape": [16, 16], "run.previews": "none"},
                  progress=False)
print(numba.threading_layer())
"""


@pytest.mark.parametrize("chosen, expected", [(None, "workqueue"), ("omp", "omp")])
def test_threading_layer_default_and_user_choice(chosen, expected):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    if chosen:
        env["NUMBA_THREADING_LAYER"] = chosen
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-1500:]
    assert r.stdout.strip().splitlines()[-1] == expected
