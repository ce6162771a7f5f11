"""Time the 2D square-column dam break (cases/sph_dambreak_square.toml, 19,600 fluid
particles + 3,400 wall particles) and print particle-steps per second.

Usage: PYTHONPATH=src python3 benchmarks/sph_dambreak.py [--steps 200] [--repeats 3] [--threads 0]

Counts fluid + fixed particles (the ones whose equations are evaluated) per step. The
first steps (compilation, cache load) are excluded.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numba as nb

from mesosteel.config import load_case
from mesosteel.registry import get_model_class


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=0, help="0 = the model's choice (all for 5000+ particles)")
    args = ap.parse_args()
    case = load_case("sph_dambreak_square", overrides={"sph.threads": args.threads})
    model = get_model_class("sph")(case)
    model.advance(5)  # warm-up: compilation / cache load
    n = model.n_updates
    rates = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        model.advance(args.steps)
        dt = time.perf_counter() - t0
        rates.append(n * args.steps / dt)
    best = max(rates)
    print(f"sph_dambreak: {n} particles ({int((model.kind == 0).sum())} fluid), {args.steps} steps x {args.repeats}")
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"numba threads {model._threads()}, neighbour pairs {model.n_pairs}")
    print(f"particle-steps/s: best {best:.3e}, all " + ", ".join(f"{r:.3e}" for r in rates))
    print(f"ms per step: {n / best * 1e3:.2f}")


if __name__ == "__main__":
    main()
