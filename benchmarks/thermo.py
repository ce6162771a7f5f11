"""Speed of the Fe–C kernels against pycalphad.

Evaluates G, μ_C and d²G/dx² of BCC_A2 and FCC_A1 at N random (x, T) points with the
parallel Numba kernels, and G of both phases with ``pycalphad.calculate`` on a subset,
then prints points per second and the ratio. Not run by the tests.

    NUMBA_NUM_THREADS=2 PYTHONPATH=src python3 benchmarks/thermo.py [--n 10000000]
"""
from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from mesosteel.thermo import FeC
from mesosteel.thermo import kernels as K

TDB = Path(__file__).resolve().parents[1] / "tests" / "data" / "FeC_Gustafson1985.tdb"


@njit(parallel=True, cache=True)
def _all_props(Pa, Pg, x, T, out):
    """out[:, i] = G, μ_C, d²G/dx² of ferrite then austenite at (x[i], T[i])."""
    for i in prange(x.shape[0]):
        ga, _, mca, d2a, gg, _, mcg, d2g = K.g_mu_d2_pair(Pa, Pg, x[i], T[i])
        out[0, i] = ga
        out[1, i] = mca
        out[2, i] = d2a
        out[3, i] = gg
        out[4, i] = mcg
        out[5, i] = d2g


@njit(parallel=True, cache=True)
def _all_props_fixed_T(Qa, Pa, Qg, Pg, x, out):
    for i in prange(x.shape[0]):
        ga, _, mca, d2a = K.g_mu_d2_fixed_T(Qa, Pa, x[i])
        gg, _, mcg, d2g = K.g_mu_d2_fixed_T(Qg, Pg, x[i])
        out[0, i] = ga
        out[1, i] = mca
        out[2, i] = d2a
        out[3, i] = gg
        out[4, i] = mcg
        out[5, i] = d2g


def best_of(f, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000_000, help="points for Numba")
    ap.add_argument("--n-pycalphad", type=int, default=20_000, help="points for pycalphad")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()

    db = FeC()
    rng = np.random.default_rng(0)
    x = rng.uniform(1e-5, 0.05, args.n)
    T = rng.uniform(600.0, 1200.0, args.n)
    out = np.empty((6, args.n))

    t0 = time.perf_counter()
    _all_props(db.bcc, db.fcc, x[:10], T[:10], out[:, :10])
    t_compile = time.perf_counter() - t0
    t_nb = best_of(lambda: _all_props(db.bcc, db.fcc, x, T, out), args.repeats)

    Qa, Qg = K.fixed_T_coeffs(db.bcc, 900.0), K.fixed_T_coeffs(db.fcc, 900.0)
    _all_props_fixed_T(Qa, db.bcc, Qg, db.fcc, x[:10], out[:, :10])
    t_fix = best_of(lambda: _all_props_fixed_T(Qa, db.bcc, Qg, db.fcc, x, out), args.repeats)

    # pycalphad: G of both phases at the same kind of (x, T) pairs. calculate has no
    # per-point mu or d2G, so it does less work per point than the Numba kernels above.
    from pycalphad import Database, Model, calculate

    dbf = Database(str(TDB))
    comps = ["FE", "C", "VA"]
    models = {p: Model(dbf, comps, p) for p in ("BCC_A2", "FCC_A1")}
    m = args.n_pycalphad
    xs, Ts = x[:m], T[:m]
    sites = {"BCC_A2": (1.0, 3.0), "FCC_A1": (1.0, 1.0)}
    pts = {}
    for p, (a, b) in sites.items():
        y = a * xs / (b * (1.0 - xs))
        pts[p] = np.column_stack([np.ones_like(y), y, 1.0 - y])

    def pyc_paired():  # one vectorised call per phase, (T_i, point_i) paired
        res = []
        for p in sites:
            r = calculate(dbf, comps, p, T=Ts, P=np.full(m, 101325.0), N=np.ones(m),
                          broadcast=False, points=pts[p], model=models)
            res.append(r.GM.values)
        return res

    g_pyc = pyc_paired()  # builds the callables
    t_pyc = best_of(pyc_paired, args.repeats)
    dev = max(np.max(np.abs(g_pyc[0] - out_check(db, "BCC_A2", xs, Ts))),
              np.max(np.abs(g_pyc[1] - out_check(db, "FCC_A1", xs, Ts))))

    ncall = 50

    def pyc_per_call():  # what a per-cell caller would pay
        for i in range(ncall):
            for p in sites:
                calculate(dbf, comps, p, T=Ts[i], P=101325.0, N=1, points=pts[p][i:i + 1],
                          model=models)

    t_call = best_of(pyc_per_call, 1)

    rate_nb = args.n / t_nb          # (x, T) points / s: G, mu_C, d2G of both phases
    rate_fix = args.n / t_fix
    rate_pyc = m / t_pyc             # (x, T) points / s: G of both phases
    rate_call = ncall / t_call
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, numba threads "
          f"{numba.get_num_threads()}, numba {numba.__version__}, python {platform.python_version()}")
    print(f"numba compile/cache load (first call): {t_compile:.2f} s")
    print(f"numba     G, mu_C, d2G of BCC+FCC : {args.n:.3g} points in {t_nb:.3f} s "
          f"= {rate_nb:.3g} points/s ({6 * rate_nb:.3g} quantity evaluations/s)")
    print(f"numba     same, fixed-T kernels   : {args.n:.3g} points in {t_fix:.3f} s "
          f"= {rate_fix:.3g} points/s")
    print(f"pycalphad calculate, G of BCC+FCC, paired (broadcast=False): {m:.3g} points in "
          f"{t_pyc:.3f} s = {rate_pyc:.3g} points/s (max |dG| vs mesosteel {dev:.2g} J/mol)")
    print(f"pycalphad calculate, one call per point and phase: {rate_call:.3g} points/s")
    print(f"ratio numba/pycalphad per point: {rate_nb / rate_pyc:.3g}x (fixed-T {rate_fix / rate_pyc:.3g}x;"
          f" vs one call per point {rate_nb / rate_call:.3g}x)")


def out_check(db, phase, x, T):
    return db.gibbs(phase, x, T)


if __name__ == "__main__":
    main()
