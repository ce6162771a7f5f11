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
    python benchmarks/speedup.py --base COMMIT --restart RUN_DIR --from-step N --to-step M [--repeats 1]

``--dense`` times this checkout with ``phase_field.active_tiles = false`` as well (the
tiles' share of the speed-up). ``--restart`` times a stretch of a long run instead: each
code continues a copy of ``RUN_DIR`` (its outputs hard-linked, only the checkpoint of step
N) from step N to M, with ``mesosteel run --restart``; the figure is the process' wall
time, start-up and the final outputs included. The reference must read this checkpoint
format (a recent commit), and both codes' final fields are compared bit for bit.
"""
from __future__ import annotations

import argparse
import filecmp
import json
import os
import shutil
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


def restart_copy(run: Path, dest: Path, step: int) -> None:
    """``dest``: a run folder like ``run`` whose newest checkpoint is that of ``step``
    (outputs hard-linked: the writers replace files by renaming, so ``run`` is not touched)."""
    shutil.rmtree(dest, ignore_errors=True)
    dest.mkdir(parents=True)
    for f in run.iterdir():
        if f.is_file():
            shutil.copy2(f, dest / f.name)
        elif f.name != "checkpoints":
            shutil.copytree(f, dest / f.name, copy_function=os.link)
    ck = run / "checkpoints" / f"ckpt_{step:08d}.h5"
    if not ck.is_file():
        raise SystemExit(f"--from-step: {ck} does not exist")
    (dest / "checkpoints").mkdir()
    shutil.copy2(ck, dest / "checkpoints" / ck.name)


def time_restarts(a, old: Path, work: Path) -> None:
    """The ``--restart`` mode: (old, new) alternately ``--repeats`` times."""
    run = Path(a.restart).resolve()
    times: dict[str, list[float]] = {"old": [], "new": []}
    codes = (("old", old / "src"), ("new", ROOT / "src"))

    def restart(label, src, to_step) -> float:
        dest = work / label
        restart_copy(run, dest, a.from_step)
        env = dict(os.environ, PYTHONPATH=str(src))
        cmd = [sys.executable, "-m", "mesosteel.cli", "run", "--restart", str(dest), "--steps", str(to_step),
               "--no-progress"]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if p.returncode != 0:
            raise RuntimeError(p.stderr[-2000:])
        return time.perf_counter() - t0

    for label, src in codes:  # compile / load the Numba caches
        restart(label, src, a.from_step + 2)
    for r in range(a.repeats):
        for label, src in codes:
            times[label].append(restart(label, src, a.to_step))
            print(f"round {r + 1} {label}: {times[label][-1]:.1f} s, load {os.getloadavg()[0]:.1f}", flush=True)
    frames = [sorted((work / label / "fields").glob(f"*_{a.to_step:08d}.h5")) for label in ("old", "new")]
    same = bool(frames[0]) and all(
        filecmp.cmp(x, y, shallow=False) or _same_fields(x, y) for x, y in zip(*frames))
    mo, mn = statistics.median(times["old"]), statistics.median(times["new"])
    print(f"{run.name} steps {a.from_step}-{a.to_step}: old {mo:.1f} s, new {mn:.1f} s; speed-up {mo / mn:.2f}x; "
          f"final fields identical: {same}")


def _same_fields(x: Path, y: Path) -> bool:
    import h5py
    import numpy as np

    with h5py.File(x) as fx, h5py.File(y) as fy:
        names = []
        fx.visit(lambda n: names.append(n) if isinstance(fx[n], h5py.Dataset) else None)
        return all(n in fy and np.array_equal(fx[n][()], fy[n][()]) for n in names)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", default="e9af60f", help="commit of the reference code")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--cases", default=",".join(DEFAULTS))
    ap.add_argument("--size", action="append", default=[], help="CASE=N: grid N^3")
    ap.add_argument("--steps", action="append", default=[], help="CASE=N steps")
    ap.add_argument("--dense", action="store_true", help="also time this code without active tiles")
    ap.add_argument("--restart", metavar="RUN_DIR", help="time a stretch of a run's restart instead")
    ap.add_argument("--from-step", type=int, help="with --restart: the checkpoint's step")
    ap.add_argument("--to-step", type=int, help="with --restart: the last step")
    a = ap.parse_args()
    sizes = {k: int(v) for k, v in (s.split("=") for s in a.size)}
    steps = {k: int(v) for k, v in (s.split("=") for s in a.steps)}
    old = base_tree(a.base)
    work = Path(tempfile.mkdtemp(prefix="speedup-"))
    print(f"reference {a.base} ({old}), new {ROOT}; {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}")
    if a.restart:
        if a.from_step is None or a.to_step is None:
            raise SystemExit("--restart needs --from-step and --to-step")
        time_restarts(a, old, work)
        return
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
