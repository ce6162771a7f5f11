"""SPH benchmarks: the 2D dam break (mesosteel alone, or side by side with PySPH) and the
O(N) check of the neighbour search + one step.

Usage (from the repository root)::

    PYTHONPATH=src python3 benchmarks/sph_dambreak.py [--steps 200] [--repeats 3] [--threads 0]
    PYTHONPATH=src python3 benchmarks/sph_dambreak.py --pysph /tmp/pysph-venv/bin/python [--steps 200]
    PYTHONPATH=src python3 benchmarks/sph_dambreak.py --scaling [--sizes 1e4,1e5,1e6]

Default: cases/sph_dambreak_square.toml (19,600 fluid + 3,400 wall particles); prints
particle-steps/s (fluid + fixed particles per step). The first steps (compilation, cache
load) are excluded.

``--pysph PYTHON``: PySPH's own example ``pysph.examples.dam_break_2d`` (its module-level
dx, h, m set to the requested spacing; WCSPH, PEC
integrator: two force evaluations per step, Wendland C2 = PySPH's ``WendlandQuintic`` in
2D, h = 1.3 Δx, 1 x 2 m column in a 4 x 4 m tank, four wall layers) at Δx = 0.01 m
(20,000 fluid particles), run by the given interpreter with OpenMP, and the same geometry
and resolution in mesosteel (Wendland C2, h = 1.3 Δx, continuity density, three layers of
fixed wall particles), with the verlet (one evaluation per step) and predictor_corrector
(two) integrators. Both are timed by wall clock over ``--steps`` steps after a warm-up;
PySPH's start-up (code generation, compilation, particle set-up) is removed by timing a
run of 5 steps and one of 5 + ``--steps`` steps and subtracting. The two codes are
interleaved: each of ``--repeats`` rounds times mesosteel and then PySPH and prints the
ratio of that round with the load average, so that a ratio never compares runs made under
different loads of a shared machine. Reported: fluid particle-steps/s and the ratios. PySPH is not a dependency of mesosteel; install it apart,
e.g. ``python3 -m venv /tmp/pysph-venv && /tmp/pysph-venv/bin/pip install pysph`` (needs a
C compiler; builds Cython extensions). OMP_WAIT_POLICY=PASSIVE and OMP_NUM_THREADS = the
Numba thread count are set for both.

``--scaling``: a periodic 2D ideal-gas lattice (random velocities) of N particles; time per
step of neighbour search + rates + update (verlet, one evaluation), per particle.
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import time

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba as nb  # noqa: E402
import numpy as np  # noqa: E402

from mesosteel.config import load_case  # noqa: E402
from mesosteel.registry import get_model_class  # noqa: E402


def machine(threads: int) -> str:
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, numba threads {threads}"


def time_model(model, steps: int, repeats: int) -> list[float]:
    model.advance(5)  # warm-up: compilation / cache load
    n = model.n_updates
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        model.advance(steps)
        rates.append(n * steps / (time.perf_counter() - t0))
    return rates


def square(args):
    case = load_case("sph_dambreak_square", overrides={"sph.threads": args.threads})
    model = get_model_class("sph")(case)
    rates = time_model(model, args.steps, args.repeats)
    best = max(rates)
    n = model.n_updates
    print(f"sph_dambreak: {n} particles ({int((model.kind == 0).sum())} fluid), {args.steps} steps x {args.repeats}")
    print(f"machine: {machine(model._threads())}, neighbour pairs {model.n_pairs}")
    print(f"particle-steps/s: best {best:.3e}, all " + ", ".join(f"{r:.3e}" for r in rates))
    print(f"ms per step: {n / best * 1e3:.2f}; load average {os.getloadavg()[0]:.1f}")


def pysph_geometry_case(dx: float, integrator: str, threads: int) -> dict:
    """PySPH's dam_break_2d in mesosteel terms: 1 x 2 m column at (dx, dx) in a 4 x 4 m
    tank, c0 = 10 sqrt(2 g H), α = 0.1, γ = 7, ρ0 = 1000."""
    c0 = 10.0 * np.sqrt(2 * 9.81 * 2.0)
    layers = 3 * dx
    wall = {"kind": "fixed", "fluid": "water", "spacing_m": dx, "density_kg_m3": 1000.0}
    return {
        "model": "sph", "name": "dambreak_pysph_geometry",
        "sph": {"dimension": 2, "kernel": "wendland_c2", "h_m": 1.3 * dx, "density": "continuity",
                "integrator": integrator, "av_alpha": 0.1, "av_beta": 0.0, "threads": threads},
        "fluids": {"water": {"eos": "tait", "rho0_kg_m3": 1000.0, "gamma": 7.0, "c0_m_s": c0}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [4.0, 4.0], "boundary": "reflective"},
        "gravity": {"g_m_s2": [0.0, -9.81]},
        "block": [
            {"fluid": "water", "lo_m": [dx / 2, dx / 2], "hi_m": [1.0 + dx / 2, 2.0 + dx / 2], "spacing_m": dx,
             "density_kg_m3": 1000.0},
            dict(wall, lo_m=[-layers, -layers], hi_m=[4.0 + layers, 0.0]),
            dict(wall, lo_m=[-layers, 0.0], hi_m=[0.0, 4.0]),
            dict(wall, lo_m=[4.0, 0.0], hi_m=[4.0 + layers, 4.0]),
        ],
    }


def run_pysph(python: str, dx: float, steps: int, threads: int, warm: bool = False) -> float:
    """Wall time of ``steps`` PySPH steps [s] (start-up removed by difference; ``warm``:
    its code is already compiled and cached, skip the compiling run)."""
    env = dict(os.environ, OMP_WAIT_POLICY="PASSIVE", OMP_NUM_THREADS=str(threads))
    # the example builds its particles with module-level dx, h and m (for its default
    # dx = 0.03); set them to the requested spacing, or the masses are 9x too large at 0.01
    code = ("import sys; import pysph.examples.dam_break_2d as db; dx = float(sys.argv[1]); db.dx = dx; "
            "db.h = db.hdx * dx; db.m = dx * dx * db.ro; db.DamBreak2D().run(sys.argv[2:])")
    cmd = [python, "-c", code, str(dx), "--dx", str(dx), "--openmp", "--disable-output",
           "--pfreq", "1000000", "-q", "-d", "/tmp/pysph_dambreak_out"]
    walls = []
    for k in ((5,) if warm else (5, 5)) + (5 + steps,):   # the first run compiles (cached afterwards)
        t0 = time.perf_counter()
        subprocess.run(cmd + ["--max-steps", str(k)], env=env, check=True, stdout=subprocess.DEVNULL)
        walls.append(time.perf_counter() - t0)
    return walls[-1] - walls[-2]


def versus_pysph(args):
    """mesosteel and PySPH interleaved: each round times the mesosteel integrators and
    then PySPH, so that every ratio compares runs made under the same machine load."""
    dx = 0.01
    threads = args.threads or nb.config.NUMBA_NUM_THREADS
    print(f"2D dam break, PySPH geometry, dx = {dx} m, 20,000 fluid particles; machine: {machine(threads)}")
    integrators = (("verlet", 1), ("predictor_corrector", 2))
    models = {}
    for integ, _ in integrators:
        model = get_model_class("sph")(load_case(pysph_geometry_case(dx, integ, threads)))
        model.advance(5)  # warm-up: compilation / cache load
        models[integ] = model
    best = {integ: 0.0 for integ, _ in integrators}
    best_pysph = 0.0
    for rnd in range(args.repeats):
        load = os.getloadavg()[0]
        line = []
        for integ, evals in integrators:
            model = models[integ]
            nfluid = int((model.kind == 0).sum())
            t0 = time.perf_counter()
            model.advance(args.steps)
            r = nfluid * args.steps / (time.perf_counter() - t0)   # fluid particle-steps/s
            best[integ] = max(best[integ], r)
            line.append((integ, evals, nfluid, model.n_updates - nfluid, r))
        try:
            wall = run_pysph(args.pysph, dx, args.steps, threads, warm=rnd > 0)
        except (OSError, subprocess.CalledProcessError) as exc:
            print(f"PySPH did not run ({exc}); install it as the docstring says")
            return
        rate = 20301 * args.steps / wall   # PySPH's block has 203 x 100 fluid particles
        best_pysph = max(best_pysph, rate)
        print(f"round {rnd + 1} (load average {load:.1f} -> {os.getloadavg()[0]:.1f}):")
        for integ, evals, nfluid, nwall, r in line:
            print(f"  mesosteel {integ:20s} ({evals} evaluation/step): {nfluid} fluid + {nwall} wall, "
                  f"{r:.3e} fluid particle-steps/s, {nfluid / r * 1e3:.2f} ms/step, ratio to PySPH {r / rate:.2f}")
        print(f"  PySPH wcsph (PEC, 2 evaluations/step): 20301 fluid + 4852 wall, {rate:.3e} fluid particle-steps/s, "
              f"{20301 / rate * 1e3:.2f} ms/step")
    print("best of the rounds:")
    for integ, r in best.items():
        print(f"  ratio mesosteel {integ} / PySPH: {r / best_pysph:.2f} ({r:.3e} vs {best_pysph:.3e})")


def scaling(args):
    threads = args.threads or nb.config.NUMBA_NUM_THREADS
    print(f"O(N) check, 2D periodic ideal gas, cubic spline h = 1.3 dx, verlet; machine: {machine(threads)}")
    print(f"{'N':>9s} {'s/step':>10s} {'us/particle/step':>18s}")
    for nn in [int(float(s)) for s in args.sizes.split(",")]:
        side = int(round(np.sqrt(nn)))
        dx = 1.0 / side
        case = load_case({
            "model": "sph",
            "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 1.3 * dx, "threads": threads},
            "fluids": {"gas": {"eos": "ideal_gas", "gamma": 1.4}},
            "domain": {"lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "boundary": "periodic"},
            "block": [{"fluid": "gas", "lo_m": [0.0, 0.0], "hi_m": [1.0, 1.0], "spacing_m": dx,
                       "density_kg_m3": 1.0, "pressure_Pa": 1.0}],
        })
        model = get_model_class("sph")(case)
        rng = np.random.default_rng(0)
        model.vel[:, :2] = 0.1 * rng.standard_normal((model.vel.shape[0], 2))
        model.advance(2)
        steps = max(4, int(4e6 // model.n_updates))
        t0 = time.perf_counter()
        model.advance(steps)
        per = (time.perf_counter() - t0) / steps
        print(f"{model.n_updates:9d} {per:10.4f} {per / model.n_updates * 1e6:18.3f}", flush=True)
        del model


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=0, help="0 = the model's choice (all for 5000+ particles)")
    ap.add_argument("--pysph", metavar="PYTHON", help="interpreter with PySPH installed: compare with it")
    ap.add_argument("--scaling", action="store_true", help="O(N) check from 1e4 to 1e6 particles")
    ap.add_argument("--sizes", default="1e4,3e4,1e5,3e5,1e6")
    args = ap.parse_args()
    if args.scaling:
        scaling(args)
    elif args.pysph:
        versus_pysph(args)
    else:
        square(args)


if __name__ == "__main__":
    main()
