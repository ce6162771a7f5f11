"""Time the particle → grid and grid → particle transfers of ``mesosteel.couple.Transfer``
against a SciPy reference in the same run: a ``scipy.spatial.cKDTree`` finds the
particle–cell pairs within the kernel support, the weights go into a ``scipy.sparse``
matrix, and each transfer is one sparse matrix–vector product (the textbook way to do it
in NumPy/SciPy).

    python benchmarks/transfer.py [--cells 256] [--ppc 0.25] [--repeat 5]

A 2D periodic grid of cells × cells (Δx = 1), particles at random with ``ppc`` particles
per cell, Wendland C2, h = 1.3 particle spacings. Prints transfers/s of each, the ratio,
and checks that both give the same numbers (1e-12). The reference's one-off cost (tree +
matrix) is shown apart: in a coupled run the particles move between exchanges, so it
must be paid at every exchange, like ``Transfer.bind``.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from mesosteel.couple import Transfer
from mesosteel.sph.kernels import get_kernel


def reference_matrix(pos, shape, dx, h, kernel):
    """W[c, p] for every cell–particle pair within the support (periodic box)."""
    k = get_kernel(kernel)
    L = np.array(shape) * dx
    centres = np.stack(np.meshgrid(*[(np.arange(n) + 0.5) * dx for n in shape], indexing="ij"), -1).reshape(-1, 2)
    tree_c = cKDTree(centres, boxsize=L)
    tree_p = cKDTree(np.mod(pos, L), boxsize=L)
    pairs = tree_c.sparse_distance_matrix(tree_p, k.support * h, output_type="coo_matrix")
    r = pairs.data
    # Wendland C2 in 2D (the kernel of mesosteel.sph.kernels, vectorised here)
    q = r / h
    w = 7.0 / (4.0 * np.pi * h * h) * (1 - q / 2) ** 4 * (2 * q + 1)
    w[q >= 2] = 0.0
    return sparse.csr_matrix((w, (pairs.row, pairs.col)), shape=(centres.shape[0], pos.shape[0]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cells", type=int, default=256)
    ap.add_argument("--ppc", type=float, default=0.25, help="particles per cell")
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    rng = np.random.default_rng(0)
    shape = (a.cells, a.cells)
    dx = 1.0
    n = int(a.ppc * a.cells * a.cells)
    pos = rng.random((n, 2)) * a.cells
    vol = np.full(n, a.cells * a.cells / n)
    h = 1.3 * np.sqrt(1.0 / a.ppc)
    f = rng.random(n)
    t = Transfer(shape, dx, h, "wendland_c2", periodic=[True, True])
    t.bind(pos, vol)
    t.interpolate_to_grid(f)  # compile

    def ours():
        t.bind(pos, vol)
        g, _ = t.interpolate_to_grid(f)
        return g

    def ref():
        W = reference_matrix(pos, shape, dx, h, "wendland_c2")
        num = W @ (vol * f)
        den = W @ vol
        return (num / den).reshape(shape)

    # same numbers
    assert np.allclose(ours(), ref(), rtol=1e-12, atol=0)
    t_ours, t_ref, t_build = [], [], []
    W = reference_matrix(pos, shape, dx, h, "wendland_c2")
    for _ in range(a.repeat):  # interleaved, medians
        s = time.perf_counter(); ours(); t_ours.append(time.perf_counter() - s)
        s = time.perf_counter(); ref(); t_ref.append(time.perf_counter() - s)
        s = time.perf_counter(); W @ (vol * f); W @ vol; t_build.append(time.perf_counter() - s)
    mo, mr, mm = (float(np.median(x)) for x in (t_ours, t_ref, t_build))
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
          f"load {os.getloadavg()[0]:.1f}; {a.cells}x{a.cells} cells, {n} particles, h = {h:.2f}")
    print(f"mesosteel Transfer (bind + interpolate_to_grid): {mo * 1e3:8.2f} ms  {1 / mo:8.1f} transfers/s")
    print(f"SciPy cKDTree + sparse (build + 2 matvec):        {mr * 1e3:8.2f} ms  {1 / mr:8.1f} transfers/s")
    print(f"   of which the 2 sparse matvecs alone:           {mm * 1e3:8.2f} ms")
    print(f"ratio mesosteel / SciPy (same work): {mr / mo:.2f}x")


if __name__ == "__main__":
    main()
