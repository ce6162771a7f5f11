"""Time the Allen–Cahn update (7-point Laplacian + double well, explicit Euler) on a 128³
float64 grid: the Numba kernel of mesosteel, a plain NumPy version and a C/OpenMP loop
(gcc -O3 -fopenmp, built here) of the same arithmetic, in the same run.

    python benchmarks/pf_stencil.py [--n 128] [--repeat 20] [--threads 2]

Prints cell-updates/s of each and the ratios Numba/C and Numba/NumPy. Targets:
Numba >= 0.7x C and >= 20x NumPy on 2 cores.
"""
from __future__ import annotations

import argparse
import ctypes
import os
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

C_SOURCE = r"""
#include <stddef.h>
void ac_step(const double *phi, double *out, int nx, int ny, int nz,
             double L, double kappa, double W, double a, double b, double inv_dx2, double dt)
{
    const ptrdiff_t sy = nz + 2, sx = (ptrdiff_t)(ny + 2) * (nz + 2);
    #pragma omp parallel for schedule(static)
    for (int i = 1; i <= nx; i++)
        for (int j = 1; j <= ny; j++) {
            const ptrdiff_t row = i * sx + j * sy;
            for (int k = 1; k <= nz; k++) {
                const ptrdiff_t c = row + k;
                const double p = phi[c];
                const double lap = (phi[c - sx] + phi[c + sx] + phi[c - sy] + phi[c + sy]
                                    + phi[c - 1] + phi[c + 1] - 6.0 * p) * inv_dx2;
                const double fp = 2.0 * W * (p - a) * (b - p) * (a + b - 2.0 * p);
                out[c] = p + dt * (-L * (fp - kappa * lap));
            }
        }
}
"""

PARAMS = dict(L=1.0, kappa=0.5, W=1.0, a=0.0, b=1.0, inv_dx2=1.0, dt=0.05)


def numpy_step(phi, out, L, kappa, W, a, b, inv_dx2, dt):
    c = phi[1:-1, 1:-1, 1:-1]
    lap = (phi[:-2, 1:-1, 1:-1] + phi[2:, 1:-1, 1:-1] + phi[1:-1, :-2, 1:-1] + phi[1:-1, 2:, 1:-1]
           + phi[1:-1, 1:-1, :-2] + phi[1:-1, 1:-1, 2:] - 6.0 * c) * inv_dx2
    fp = 2.0 * W * (c - a) * (b - c) * (a + b - 2.0 * c)
    out[1:-1, 1:-1, 1:-1] = c + dt * (-L * (fp - kappa * lap))


def build_c(tmp: Path):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        return None, "no C compiler"
    src = tmp / "ac.c"
    src.write_text(C_SOURCE)
    lib = tmp / "libac.so"
    cmd = [cc, "-O3", "-fopenmp", "-shared", "-fPIC", str(src), "-o", str(lib)]
    subprocess.run(cmd, check=True)
    so = ctypes.CDLL(str(lib))
    d = ctypes.c_double
    so.ac_step.argtypes = [ctypes.c_void_p, ctypes.c_void_p] + [ctypes.c_int] * 3 + [d] * 7
    so.ac_step.restype = None
    return so, " ".join(cmd[:3])


def interleaved_times(fns: dict, repeat: int, every: dict | None = None) -> dict:
    """Time each kernel once per round, round after round, so that a load from other
    processes hits all of them alike; returns {name: (best, median)}. ``every[name] = k``
    times that kernel only every k-th round (the slow NumPy version)."""
    every = every or {}
    for fn in fns.values():
        fn()  # warm-up (and JIT compile)
    ts = {k: [] for k in fns}
    for r in range(repeat):
        for k, fn in fns.items():
            if r % every.get(k, 1):
                continue
            t0 = time.perf_counter()
            fn()
            ts[k].append(time.perf_counter() - t0)
    return {k: (min(v), float(np.median(v))) for k, v in ts.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=128)
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    args = ap.parse_args()
    os.environ["OMP_NUM_THREADS"] = str(args.threads)
    import numba

    numba.set_num_threads(args.threads)
    from mesosteel.pf.grid import Grid
    from mesosteel.pf.kernels import allen_cahn_step

    n = args.n
    g = Grid((n, n, n), 1.0, "periodic")
    rng = np.random.default_rng(0)
    phi = g.from_interior(rng.random((n, n, n)))
    cells = n**3
    p = PARAMS
    out_nb, out_np, src = g.zeros(), g.zeros(), np.zeros((1, 1, 1))
    fns = {
        "numba": lambda: allen_cahn_step(phi, out_nb, p["L"], p["kappa"], p["W"], p["a"], p["b"],
                                         p["inv_dx2"], p["dt"], src, False, 1, n + 1),
        "numpy": lambda: numpy_step(phi, out_np, **p),
    }
    tmp = Path(tempfile.mkdtemp(prefix="mesosteel-bench-"))
    so, how = build_c(tmp)
    if so is not None:
        out_c = g.zeros()
        fns["c"] = lambda: so.ac_step(phi.ctypes.data, out_c.ctypes.data, n, n, n, p["L"], p["kappa"],
                                      p["W"], p["a"], p["b"], p["inv_dx2"], p["dt"])
    results = interleaved_times(fns, args.repeat, every={"numpy": 4})
    if so is not None:
        assert np.allclose(out_c[1:-1, 1:-1, 1:-1], out_nb[1:-1, 1:-1, 1:-1], rtol=1e-14, atol=1e-14)
    assert np.allclose(out_np[1:-1, 1:-1, 1:-1], out_nb[1:-1, 1:-1, 1:-1], rtol=1e-14, atol=1e-14)
    shutil.rmtree(tmp, ignore_errors=True)

    print(f"Allen-Cahn step (kernels timed interleaved), {n}^3 float64 cells, {args.threads} threads, {platform.processor() or platform.machine()}, "
          f"numba {numba.__version__}, numpy {np.__version__}" + (f", C: {how}" if so else ""))
    print(f"{'kernel':<8} {'best [ms]':>10} {'median [ms]':>12} {'cell-updates/s (median)':>24}")
    for k, (best, med) in results.items():
        print(f"{k:<8} {best * 1e3:10.2f} {med * 1e3:12.2f} {cells / med:24.3e}")
    # ratios of medians: robust on a shared machine (best-of-N is shown for reference)
    nb_rate = cells / results["numba"][1]
    print(f"numba / numpy = {nb_rate / (cells / results['numpy'][1]):.1f}x  (target >= 20x, medians)")
    if "c" in results:
        print(f"numba / C     = {nb_rate / (cells / results['c'][1]):.2f}x  (target >= 0.7x, medians)")


if __name__ == "__main__":
    main()
