"""Benchmark of the vdW SPH model: time per step of the 30 x 30 vacuum drop
(cases/vdw_drop_vacuum.toml) on the initial lattice and on the contracted drop (the
lattice scaled to the liquid density, where each particle has ~4x more neighbours).

Usage (from the repository root)::

    PYTHONPATH=src python3 benchmarks/sph_vdw.py [--steps 200] [--repeats 3] [--threads 1] [--h 2.0]

Prints ms/step (wall clock and process CPU time: on a shared machine the CPU time is the
steadier figure) and particle-steps/s (median of the repeats) for both states. The first
steps (compilation, cache load) are excluded.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numba


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--h", type=float, default=2.0, help="kernel support of the Lucy kernel [reduced]")
    ap.add_argument("--xsph", action="store_true")
    args = ap.parse_args()
    from mesosteel.config import load_case
    from mesosteel.sph.vdw import VdwSPH

    case = load_case("vdw_drop_vacuum", overrides={"sph.h": args.h, "sph.xsph": args.xsph,
                                                    "sph.threads": args.threads})
    for state in ("lattice", "drop"):
        m = VdwSPH(case)
        if state == "drop":
            m.pos *= 0.65  # density 1.07 -> 2.5 (the liquid)
            m._nl = None
            m._evaluate(m.pos, m.vel, m.u)
        m.advance(5)
        times, cpu = [], []
        for _ in range(args.repeats):
            t, c = time.perf_counter(), time.process_time()
            m.advance(args.steps)
            times.append((time.perf_counter() - t) / args.steps)
            cpu.append((time.process_time() - c) / args.steps)
        t = statistics.median(times)
        c = statistics.median(cpu)
        n = m.pos.shape[0]
        print(f"{state:8s} N = {n}, pairs in the list {m._nl.n_pairs}, threads {args.threads or numba.get_num_threads()}: "
              f"{1e3 * t:.2f} ms/step wall ({1e3 * c:.2f} ms CPU), {n / t:.3g} particle-steps/s")


if __name__ == "__main__":
    main()
