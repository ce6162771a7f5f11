"""Benchmark: the martensite update kernel (Numba) against a hand-written C/OpenMP kernel of
the same equation, timed in the same run.

The C kernel is compiled by this script (gcc -O3 -march=native -fopenmp) into a temporary
folder and loaded with ctypes; both kernels update the same padded arrays (one plate growing
in a single crystal) and must agree to round-off before they are timed.

Usage::

    python benchmarks/martensite.py [--n 96] [--steps 20] [--repeats 3] [--threads N]

Prints cell-updates/s of each and the ratio Numba/C (target >= 0.5).
"""
from __future__ import annotations

import argparse
import ctypes
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

C_SOURCE = r"""
#include <stdint.h>
#include <omp.h>
/* Same update as mesosteel.pf.martensite_kernel.step_kernel (isotropic 27-point stencils). */
long step_c(const double *phi, const int64_t *ids, double *phi_new, int64_t *ids_new, double *dforce,
            const int64_t *parent, const double *Q, int64_t n_grains, const double *w,
            int64_t nx, int64_t ny, int64_t nz, double a_lap, double a_well, double scale,
            double mobility, double dt, double claim)
{
    const int64_t sy = nz + 2, sx = (ny + 2) * (nz + 2);
    long nclaim = 0;
    #pragma omp parallel for schedule(static) reduction(+:nclaim)
    for (int64_t i = 1; i <= nx; i++) {
        for (int64_t j = 1; j <= ny; j++) {
            for (int64_t k = 1; k <= nz; k++) {
                const int64_t c = i * sx + j * sy + k;
                int64_t a = ids[c];
                double p0 = phi[c];
                if (a >= 1 && a <= n_grains) {
                    int64_t best = -1; double bphi = claim;
                    for (int di = -1; di <= 1; di++) for (int dj = -1; dj <= 1; dj++) for (int dk = -1; dk <= 1; dk++) {
                        int64_t q = c + di * sx + dj * sy + dk, b = ids[q];
                        if (b > n_grains && parent[b] == a && phi[q] > bphi) { bphi = phi[q]; best = b; }
                    }
                    if (best < 0) { phi_new[c] = p0; ids_new[c] = a; dforce[c] = 0.0; continue; }
                    a = best; nclaim++;
                }
                ids_new[c] = a;
                if (a <= n_grains) { phi_new[c] = p0; dforce[c] = 0.0; continue; }
                double pc = (ids[c] == a) ? p0 : 0.0, gx = 0, gy = 0, gz = 0, sw = 0;
                int m = 0;
                for (int di = -1; di <= 1; di++) for (int dj = -1; dj <= 1; dj++) for (int dk = -1; dk <= 1; dk++, m++) {
                    int64_t q = c + di * sx + dj * sy + dk;
                    if (ids[q] == a) {
                        double wv = w[m] * phi[q];
                        sw += wv; gx += di * wv; gy += dj * wv; gz += dk * wv;
                    }
                }
                gx *= 3.0; gy *= 3.0; gz *= 3.0;
                double lap = 6.0 * (sw - pc);
                const double *q6 = Q + 6 * a;
                double g = scale * (q6[0]*gx*gx + q6[1]*gy*gy + q6[2]*gz*gz + 2.0*(q6[3]*gx*gy + q6[4]*gx*gz + q6[5]*gy*gz));
                double hp = 30.0 * pc * pc * (1.0 - pc) * (1.0 - pc);
                double rate = mobility * (a_lap * lap - a_well * pc * (1.0 - pc) * (1.0 - 2.0 * pc) - hp * g);
                phi_new[c] = pc + dt * rate;
                dforce[c] = g;
            }
        }
    }
    return nclaim;
}
"""


def build_c(tmp: Path):
    src = tmp / "mart.c"
    lib = tmp / "libmart.so"
    src.write_text(C_SOURCE)
    cmd = ["gcc", "-O3", "-march=native", "-fopenmp", "-shared", "-fPIC", str(src), "-o", str(lib)]
    subprocess.run(cmd, check=True)
    so = ctypes.CDLL(str(lib))
    f = so.step_c
    P = ctypes.c_void_p
    D = ctypes.c_double
    L = ctypes.c_int64
    f.argtypes = [P, P, P, P, P, P, P, L, P, L, L, L, D, D, D, D, D, D]
    f.restype = ctypes.c_long
    return f, " ".join(cmd[:5])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=96)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    args = ap.parse_args()
    if args.threads:
        os.environ["OMP_NUM_THREADS"] = str(args.threads)
        import numba
        numba.set_num_threads(args.threads)
    import numba

    from mesosteel.config import load_case
    from mesosteel.pf.martensite import Martensite
    from mesosteel.pf.martensite_kernel import step_kernel

    n = args.n
    case = load_case({"model": "martensite", "grid": {"shape": [n, n, n]},
                      "microstructure": {"orientations": [[0.298854, 0.811461, 0.646287]]},
                      "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": 1}]}})
    m = Martensite(case)
    m.advance(n)  # grow a plate so that the kernel has plate, claim and austenite cells
    pf = case.phase_field
    args_common = (m.parent, m.Q, m.n_grains, m.w)

    def run_numba(phi, ids, steps):
        p2, i2, df = phi.copy(), ids.copy(), np.zeros_like(phi)
        for _ in range(steps):
            step_kernel(phi, ids, p2, i2, df, *args_common, 0, m.a_lap, m.a_well, m.S, pf.mobility, m.dt,
                        pf.claim_threshold)
            phi, p2 = p2, phi
            ids, i2 = i2, ids
        return phi, ids

    with tempfile.TemporaryDirectory() as tmp:
        fc, how = build_c(Path(tmp))
        wflat = np.ascontiguousarray(m.w.ravel())

        def run_c(phi, ids, steps):
            p2, i2, df = phi.copy(), ids.copy(), np.zeros_like(phi)
            for _ in range(steps):
                fc(phi.ctypes.data, ids.ctypes.data, p2.ctypes.data, i2.ctypes.data, df.ctypes.data,
                   m.parent.ctypes.data, m.Q.ctypes.data, m.n_grains, wflat.ctypes.data, n, n, n,
                   m.a_lap, m.a_well, m.S, pf.mobility, m.dt, pf.claim_threshold)
                phi, p2 = p2, phi
                ids, i2 = i2, ids
            return phi, ids

        phi0, ids0 = m.phi.copy(), m.ids.copy()
        a, ia = run_numba(phi0.copy(), ids0.copy(), 5)
        b, ib = run_c(phi0.copy(), ids0.copy(), 5)
        err = float(np.abs(a - b).max())
        assert np.array_equal(ia, ib) and err < 1e-12, f"kernels disagree: {err}"
        cells = n ** 3 * args.steps
        # interleave the two kernels so that load from other processes on a shared machine
        # hits both alike; report the best rate of each and the median of the paired ratios
        times = {"numba": [], "c_openmp": []}
        for _ in range(args.repeats):
            for name, fn in (("numba", run_numba), ("c_openmp", run_c)):
                p, i = phi0.copy(), ids0.copy()
                t = time.perf_counter()
                fn(p, i, args.steps)
                times[name].append(time.perf_counter() - t)
        res = {k: cells / min(v) for k, v in times.items()}
        paired = float(np.median(np.array(times["c_openmp"]) / np.array(times["numba"])))
        plate_cells = int(np.count_nonzero(m.grid.interior(m.ids) > m.n_grains))
        threads = numba.get_num_threads()
        print(f"grid {n}^3, {args.steps} steps, best of {args.repeats}, numba threads {threads}, "
              f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'default')}, C: {how}")
        print(f"plate cells {plate_cells} of {n ** 3} ({plate_cells / n ** 3:.1%}); "
              f"max |phi_numba - phi_c| after 5 steps: {err:.2e}")
        print(f"numba    {res['numba']:.3e} cell-updates/s")
        print(f"C/OpenMP {res['c_openmp']:.3e} cell-updates/s")
        print(f"ratio numba/C = {res['numba'] / res['c_openmp']:.2f} (best rates), "
              f"{paired:.2f} (median of {args.repeats} interleaved pairs)")


if __name__ == "__main__":
    main()
