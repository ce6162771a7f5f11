"""Benchmark: whole runs (``mesosteel run``, outputs, checkpoints and tables included) of
the martensite and bainite cases with this checkout's code against an older commit's
code, timed side by side in the same session and printed as a ratio.

The older code is ``git archive``-d into a temporary folder (cached by commit). Each case
runs first with a few steps under each code (the Numba caches of both trees compiled), then
``--repeats`` rounds of (old, new) in alternation; every run is a fresh process, so the
figures include the start-up (imports, Numba cache loading). Reported per run: the
driver's own wall time (``summary.json``: model set-up, stepping, outputs, checkpoints,
tables) and the process' wall time; the ratio is of the medians.

Usage::

    python benchmarks/speedup.py [--base e9af60f] [--repeats 1] [--cases a,b] [--size CASE=N ...]
                                 [--steps CASE=N ...] [--dense]

``--dense`` times this checkout with ``phase_field.active_tiles = false`` as well (the
tiles' share of the speed-up).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: case -> (grid edge, steps) timed by default: 1-2 minutes of the old code on the 2-core VM
DEFAULTS = {
    "martensite_single_plate": (100, 1000),
    "martensite_two_grains": (100, 600),
    "bainite_two_grains": (64, 1000),
    "bainite_two_sheaves": (64, 1000),
    "bainite_appendix_e": (64, 1000),
}


def base_tree(commit: str) -> Path:
    """``src`` and ``cases`` of ``commit`` in a cached temporary folder."""
    dest = Path(tempfile.gettempdir()) / f"mesosteel-base-{commit}"
    if not (dest / "src" / "mesosteel").is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        arch = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "src", "cases"], check=True,
                              capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(dest)], input=arch, check=True)
    return dest


def run_once(src: Path, case: Path, out: Path, sets: list[str]) -> tuple[float, float]:
    """(driver wall time, process wall time) [s] of one ``mesosteel run``."""
    env = dict(os.environ, PYTHONPATH=str(src))
    cmd = [sys.executable, "-m", "mesosteel.cli", "run", str(case), "--out", str(out), "--force", "--no-progress"]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-2000:])
    return json.loads((out / "summary.json").read_text())["wall_time_s"], wall


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="e9af60f", help="commit of the reference code")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--cases", default=",".join(DEFAULTS))
    ap.add_argument("--size", action="append", default=[], help="CASE=N: grid N^3")
    ap.add_argument("--steps", action="append", default=[], help="CASE=N steps")
    ap.add_argument("--dense", action="store_true", help="also time this code without active tiles")
    a = ap.parse_args()
    sizes = {k: int(v) for k, v in (s.split("=") for s in a.size)}
    steps = {k: int(v) for k, v in (s.split("=") for s in a.steps)}
    old = base_tree(a.base)
    work = Path(tempfile.mkdtemp(prefix="speedup-"))
    print(f"reference {a.base} ({old}), new {ROOT}; {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}")
    rows = []
    for name in a.cases.split(","):
        n, st = sizes.get(name, DEFAULTS[name][0]), steps.get(name, DEFAULTS[name][1])
        sets = [f"grid.shape=[{n},{n},{n}]", f"run.steps={st}"]
        codes = {"old": (old / "src", old / "cases" / f"{name}.toml", []),
                 "new": (ROOT / "src", ROOT / "cases" / f"{name}.toml", [])}
        if a.dense:
            codes["new dense"] = (ROOT / "src", ROOT / "cases" / f"{name}.toml", ["phase_field.active_tiles=false"])
        for label, (src, case, extra) in codes.items():  # compile / load the Numba caches
            # one folder per code: an older code's run folder has no run marker, which --force requires
            run_once(src, case, work / f"warm_{label.replace(' ', '_')}", [*sets[:1], "run.steps=2", *extra])
        times: dict[str, list] = {k: [] for k in codes}
        load0 = os.getloadavg()[0]
        for _ in range(a.repeats):
            for label, (src, case, extra) in codes.items():
                times[label].append(run_once(src, case, work / label.replace(" ", "_"), [*sets, *extra]))
        load1 = os.getloadavg()[0]
        med = {k: (statistics.median(t[0] for t in v), statistics.median(t[1] for t in v)) for k, v in times.items()}
        ratio = med["old"][0] / med["new"][0]
        line = (f"{name} {n}^3 x {st}: old {med['old'][0]:.1f} s (process {med['old'][1]:.1f}), "
                f"new {med['new'][0]:.1f} s (process {med['new'][1]:.1f})")
        if a.dense:
            line += f", new dense {med['new dense'][0]:.1f} s"
        line += f"; speed-up {ratio:.2f}x (process {med['old'][1] / med['new'][1]:.2f}x); load {load0:.1f}-{load1:.1f}"
        print(line, flush=True)
        rows.append((name, n, st, med, ratio, load0, load1))
    print("\n| case | grid x steps | old [s] | new [s] | speed-up | load |\n| --- | --- | --- | --- | --- | --- |")
    for name, n, st, med, ratio, l0, l1 in rows:
        print(f"| {name} | {n}³ × {st} | {med['old'][0]:.1f} | {med['new'][0]:.1f} | {ratio:.2f}× | {l0:.1f}–{l1:.1f} |")


if __name__ == "__main__":
    main()
