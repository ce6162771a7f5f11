"""One vs two Numba threads on a machine where another process holds a core.

    python benchmarks/threads_under_load.py [--busy 1] [--repeat 2]

For a small grid case (Cahn–Hilliard 64², the size where parallel regions are short), a
3D grid case (martensite 48³) and the SPH dam break, each run in a fresh process: one
thread; two threads with each OpenMP wait policy (libgomp's default spin-then-sleep,
``OMP_WAIT_POLICY=passive``, ``active``); two threads on Numba's ``workqueue`` layer; and
mesosteel's default (``run.threads``/``sph.threads`` unset). ``--busy N`` starts N busy
processes (a pure-Python loop each) beside the runs, as another user's job would. Prints
updates/s of the stepping (``summary.json``: outputs excluded) and the ratio to one thread.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {
    "ch64": ("pfhub_bm1a", {"grid.shape": [64, 64], "run.steps": 6000, "run.output_every": 6000}),
    "martensite48": ("martensite_single_plate", {"grid.shape": [48, 48, 48], "run.steps": 200,
                                                 "run.output_every": 200}),
    "sph_dambreak": ("sph_dambreak_square", {"run.steps": 300, "run.output_every": 300}),
}

CONFIGS = {
    "1 thread": {"NUMBA_NUM_THREADS": "1"},
    "2 threads, omp default": {"NUMBA_NUM_THREADS": "2", "NUMBA_THREADING_LAYER": "omp"},
    "2 threads, omp passive": {"NUMBA_NUM_THREADS": "2", "NUMBA_THREADING_LAYER": "omp", "OMP_WAIT_POLICY": "passive"},
    "2 threads, omp active": {"NUMBA_NUM_THREADS": "2", "NUMBA_THREADING_LAYER": "omp", "OMP_WAIT_POLICY": "active"},
    "2 threads, workqueue": {"NUMBA_NUM_THREADS": "2", "NUMBA_THREADING_LAYER": "workqueue"},
    "mesosteel default": {},
}

_CHILD = r"""
import json, sys, mesosteel
case, over, out = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
over.update({"run.previews": "none", "run.checkpoint_every": 10**9})
s = mesosteel.run(case, out=out, overrides=over, force=True, progress=False)
print(json.dumps({"rate": s["updates_per_s"], "wall": s["wall_time_s"]}))
"""


def _env(extra: dict) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_NUM_THREADS", "NUMBA_THREADING_LAYER", "OMP_WAIT_POLICY", "MESOSTEEL_THREADS")}
    env.update(extra)
    return env


def _one(case, over, extra) -> dict:
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run([sys.executable, "-c", _CHILD, case, json.dumps(over), str(Path(d) / "run")],
                           env=_env(extra), capture_output=True, text=True, timeout=1800)
    if r.returncode:
        raise RuntimeError(r.stderr[-2000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--busy", type=int, default=1, help="busy processes started beside the runs")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--cases", default=",".join(CASES))
    args = ap.parse_args()
    for name in args.cases.split(","):  # compile once (the cache), not timed
        _one(*CASES[name], CONFIGS["2 threads, omp default"])
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(args.busy)]
    try:
        time.sleep(1.0)
        print(f"load average {os.getloadavg()[0]:.2f} with {args.busy} busy process(es); {os.cpu_count()} cores")
        for name in args.cases.split(","):
            case, over = CASES[name]
            rates = {}
            for label, extra in CONFIGS.items():
                rates[label] = max(_one(case, over, extra)["rate"] for _ in range(args.repeat))
            base = rates["1 thread"]
            for label, r in rates.items():
                print(f"{name:14s} {label:26s} {r:11.3g} updates/s  x{r / base:5.2f} vs 1 thread")
    finally:
        for h in hogs:
            h.kill()


if __name__ == "__main__":
    main()
