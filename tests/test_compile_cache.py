"""A second start compiles nothing: every Numba kernel a grid run and an SPH run use comes
from the on-disk cache in a new process (``cache=True``; see docs/performance.md for the
first- and second-start times)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

_PROBE = r"""
import json, sys, tempfile
import mesosteel
from numba.core.registry import CPUDispatcher
with tempfile.TemporaryDirectory() as d:
    mesosteel.run("sph_dambreak_square", out=d + "/a", steps=2, overrides={"run.previews": "none"}, progress=False)
    mesosteel.run("martensite_single_plate", out=d + "/b", steps=2,
                  overrides={"run.previews": "none", "grid.shape": [16, 16, 16]}, progress=False)
fresh = set()
for name, mod in list(sys.modules.items()):
    if name.startswith("mesosteel"):
        for attr, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and len(obj.overloads) > sum(obj._cache_hits.values()):
                fresh.add(f"{name}.{attr}")
print(json.dumps(sorted(fresh)))
"""


def _compiled_in_a_new_process() -> list[str]:
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[1] / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    r = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_second_start_compiles_nothing():
    _compiled_in_a_new_process()  # fills the cache if this tree has none yet
    assert _compiled_in_a_new_process() == []
