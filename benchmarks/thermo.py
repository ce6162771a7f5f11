"""Speed of the thermodynamics kernels against pycalphad.

Evaluates G, μ_C and d²G/dx² of BCC_A2 and FCC_A1 at N random (x, T) points with the
parallel Numba kernels, and G of both phases with ``pycalphad.calculate`` on a subset,
then prints points per second and the ratio. Two parts: binary Fe–C (closed form), and a
multicomponent steel at para-equilibrium (``mesosteel.thermo.Steel``, MF Steel subset;
x_C in [1e-5, 0.08], T in [400, 1200] K). Not run by the tests.

    NUMBA_NUM_THREADS=2 PYTHONPATH=src python3 benchmarks/thermo.py [--n 10000000] [--part steel]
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
from mesosteel.thermo import paraeq as PE

TDB = Path(__file__).resolve().parents[1] / "tests" / "data" / "FeC_Gustafson1985.tdb"


@njit(parallel=True)
def _pair_props(pair, Pa, Pg, x, T, out):
    """out[:, i] = G, μ_C, d²G/dx² of ferrite then austenite at (x[i], T[i]); ``pair`` is a
    kernel (Pa, Pg, x, T) -> (G, μ_M, μ_C, d²G) of both phases."""
    for i in prange(x.shape[0]):
        r = pair(Pa, Pg, x[i], T[i])
        out[0, i] = r[0]
        out[1, i] = r[2]
        out[2, i] = r[3]
        out[3, i] = r[4]
        out[4, i] = r[6]
        out[5, i] = r[7]


def _all_props(Pa, Pg, x, T, out):
    _pair_props(K.g_mu_d2_pair, Pa, Pg, x, T, out)


def _steel_props(Pa, Pg, x, T, out):
    """The same six quantities from the para-equilibrium kernels of a steel."""
    _pair_props(PE.g_mu_d2_pair, Pa, Pg, x, T, out)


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


def steel_part(args) -> None:
    """Para-equilibrium kernels of a real steel vs Fe–C kernels and pycalphad, same run."""
    from pycalphad import Model, calculate

    from mesosteel.thermo import tdb
    from mesosteel.thermo.steel import Steel

    t0 = time.perf_counter()
    steel = Steel(args.steel, unit="wt%")
    t_build = time.perf_counter() - t0
    rng = np.random.default_rng(1)
    x = rng.uniform(1e-5, 0.08, args.n)
    T = rng.uniform(400.0, 1200.0, args.n)
    out = np.empty((6, args.n))
    t0 = time.perf_counter()
    _steel_props(steel.alpha, steel.gamma, x[:10], T[:10], out[:, :10])
    t_compile = time.perf_counter() - t0
    t_pe = best_of(lambda: _steel_props(steel.alpha, steel.gamma, x, T, out), args.repeats)
    Qa, Qg = PE.at_temperature(steel.alpha, 600.0), PE.at_temperature(steel.gamma, 600.0)
    T600 = np.full(args.n, 600.0)
    t_pe_fix = best_of(lambda: _steel_props(Qa, Qg, x, T600, out), args.repeats)
    db = FeC()
    _all_props(db.bcc, db.fcc, x[:10], T[:10], out[:, :10])
    xf = np.minimum(x, 0.05)
    t_fec = best_of(lambda: _all_props(db.bcc, db.fcc, xf, T, out), args.repeats)
    # CPU time of the process (all threads): on a shared VM a rate that waiting does not
    # lower; n / (CPU time / threads) is what the threads would do with their cores to
    # themselves (a proxy: spin-waiting and steal time still count)
    nt = numba.get_num_threads()
    c_pe = best_of(lambda: _steel_props(steel.alpha, steel.gamma, x, T, out), args.repeats, time.process_time)
    c_fec = best_of(lambda: _all_props(db.bcc, db.fcc, xf, T, out), args.repeats, time.process_time)
    # pycalphad: G of both phases at the steel's site fractions, paired (x_i, T_i)
    dbf = tdb.load_database(steel.tdb_path)
    subs = sorted(e for e in steel.x if e != "C")
    comps = subs + ["C", "VA"]
    tot = sum(steel.x[e] for e in subs)
    m = args.n_pycalphad
    rate_pyc = []
    dev = 0.0
    for phase, P in (("BCC_A2", steel.alpha), ("FCC_A1", steel.gamma)):
        a, b = P[PE.H_A], P[PE.H_B]
        order = [sorted(str(sp.name) for sp in sub if str(sp.name) in comps)
                 for sub in dbf.phases[phase].constituents]
        y = a * x[:m] / (b * (1.0 - x[:m]))
        pts = np.column_stack([np.full(m, steel.x[e] / tot) for e in order[0]]
                              + [y if e == "C" else 1.0 - y for e in order[1]])
        model = {phase: Model(dbf, comps, phase)}
        run = lambda: calculate(dbf, comps, phase, T=T[:m], P=np.full(m, 101325.0), N=np.ones(m),
                                broadcast=False, points=pts, model=model)
        g = run().GM.values.ravel()
        rate_pyc.append(m / best_of(run, args.repeats))
        dev = max(dev, float(np.max(np.abs(g - steel.gibbs(phase, x[:m], T[:m])))))
    rate_pe = args.n / t_pe
    rate_pyc_pair = 1.0 / (1.0 / rate_pyc[0] + 1.0 / rate_pyc[1])
    print(f"steel {args.steel} (wt%): {len(steel.x)} components; Steel() {t_build:.2f} s, "
          f"kernel compile/cache load {t_compile:.2f} s")
    print(f"numba PE  G, mu_C, d2G of BCC+FCC : {args.n:.3g} points in {t_pe:.3f} s = {rate_pe:.3g} points/s")
    print(f"numba PE  same at fixed T (at_temperature vectors): {args.n / t_pe_fix:.3g} points/s")
    print(f"CPU-time rates (n / (CPU s / {nt} threads)): PE {nt * args.n / c_pe:.3g}, Fe-C "
          f"{nt * args.n / c_fec:.3g} points/s; PE/Fe-C {c_fec / c_pe:.3g}")
    print(f"numba Fe-C (same points, x<=0.05) : {args.n / t_fec:.3g} points/s; PE/Fe-C {rate_pe * t_fec / args.n:.3g}")
    print(f"pycalphad calculate G of BCC+FCC, paired: {rate_pyc_pair:.3g} points/s "
          f"(max |dG| vs mesosteel {dev:.2g} J/mol); ratio numba PE/pycalphad {rate_pe / rate_pyc_pair:.3g}x")


def best_of(f, repeats, clock=time.perf_counter):
    times = []
    for _ in range(repeats):
        t0 = clock()
        f()
        times.append(clock() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10_000_000, help="points for Numba")
    ap.add_argument("--n-pycalphad", type=int, default=20_000, help="points for pycalphad")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--part", choices=["all", "fec", "steel"], default="all")
    ap.add_argument("--steel", default="C=0.79,Si=1.59,Mn=1.94,Cr=1.33,Mo=0.30,V=0.02",
                    help="steel of the para-equilibrium part, wt%% (default: superbainite)")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, numba threads "
          f"{numba.get_num_threads()}, numba {numba.__version__}, python {platform.python_version()}; "
          f"load average {os.getloadavg()[0]:.2f}")
    if args.part in ("all", "steel"):
        steel_part(args)
    if args.part == "steel":
        return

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
