"""Benchmark: the plate-model CPU kernels of this tree against those of another checkout, in
one run, on the same state.

The Allen–Cahn step (:func:`mesosteel.pf.kernels.allen_cahn_step`), the martensite φ step (:func:`mesosteel.pf.martensite_kernel.step_kernel`, isotropic and
central stencils), the bainite φ step (:func:`mesosteel.pf.bainite_kernel.phi_step`), the
carbon potential and the carbon update of this tree are timed against the same functions
of the package ``--base`` (the ``src/mesosteel`` directory of an earlier revision, e.g. a
``git worktree add --detach /tmp/base main``), imported under another name from a copy.
The kernels of both act on the same grown state (a plate / a sub-unit at the centre of an
n³ crystal, as ``benchmarks/martensite.py`` and ``benchmarks/bainite.py`` set it up); the
outputs are compared first (all but the bainite φ must be equal bit for bit), then the runs
are interleaved (base, this tree, base, ...) so that load from other processes hits both
alike. Printed: the best cell-update rate of each, their ratio and the median of the paired
ratios (this tree / base: above 1 is faster), per second of wall-clock time and per second
of the process' CPU time (on a shared, overloaded machine the second is the steadier: it
does not count the time the kernel waits for a core).

Usage::

    python benchmarks/plate_kernels.py --base /tmp/base/src/mesosteel [--n 64] [--steps 10] [--repeats 5]
        [--threads N] [--only bainite carbon] [--demo 1500]

``--demo STEPS`` adds the bainite φ step on the active tiles of the default case (40³, 4³
tiles) after STEPS steps, the loop shape of ``make demo``.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib
import inspect
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))


def load_base(pkg: Path):
    """The kernel modules of the package directory ``pkg``, imported as ``mesosteel_base``
    from a copy in the temporary directory (kept, with its own Numba cache, for the next
    run: the copy keeps the files' times, so the cache stays valid)."""
    tmp = Path(tempfile.gettempdir()) / f"plate_kernels_base_{hashlib.sha1(str(pkg).encode()).hexdigest()[:10]}"
    shutil.copytree(pkg, tmp / "mesosteel_base", ignore=shutil.ignore_patterns("__pycache__"), dirs_exist_ok=True)
    sys.path.insert(0, str(tmp))
    return (importlib.import_module("mesosteel_base.pf.martensite_kernel"),
            importlib.import_module("mesosteel_base.pf.bainite_kernel"),
            importlib.import_module("mesosteel_base.pf.kernels"))


def martensite_state(n: int):
    from mesosteel.config import load_case
    from mesosteel.pf.martensite import Martensite

    m = Martensite(load_case({"model": "martensite", "grid": {"shape": [n, n, n]},
                              "microstructure": {"orientations": [[0.298854, 0.811461, 0.646287]]},
                              "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": 1}]}}))
    m.advance(n)  # a plate with claim, plate and austenite cells
    return m


def bainite_state(n: int, grow: int):
    from bainite import subunit_state

    return subunit_state(n, grow)


def demo_tiles(steps: int):
    """The bainite φ step's arguments on the default case (40³, 4³ tiles) after ``steps``
    steps: the active-tile loop of the demo, whose small tiles a dense benchmark state does
    not exercise."""
    from mesosteel import driver
    from mesosteel.config import load_case, read_toml
    from mesosteel.pf import bainite as B

    m = driver._build_model(load_case(read_toml(Path(__file__).resolve().parents[1] / "cases" / "default.toml")))
    seen = {}
    kernel = B.phi_tiles
    B.phi_tiles = lambda *args: seen.__setitem__("args", args) or kernel(*args)
    try:
        m.advance(steps)
    finally:
        B.phi_tiles = kernel
    args = seen["args"]
    # in the layout without the growing flags (argument 4), which older revisions lack
    return args[:4] + args[5:] if _takes_grow(kernel) else args


def _takes_grow(kernel) -> bool:
    """Whether a revision's bainite ``phi_tiles`` takes the per-tile growing flags."""
    return "grow" in inspect.signature(kernel.py_func).parameters


def problems(n: int, grow: int, demo: int = 0):
    """name -> (callable(kernel module pair) running one step into fresh buffers, outputs)."""
    from mesosteel.pf import tiles as PK_tiles

    mm = martensite_state(n)
    bm = bainite_state(n, grow)
    pf, bpf = mm.case.phase_field, bm.case.phase_field
    out = {}

    def mart(stencil):
        bufs = (mm.phi.copy(), mm.ids.copy(), mm.dforce.copy())

        def run(MK, BK, PK):
            MK.step_kernel(mm.phi, mm.ids, *bufs, mm.parent, mm.Q, mm.n_grains, mm.w, stencil, mm.a_lap,
                           mm.a_well, mm.S, pf.mobility, mm.dt, pf.claim_threshold)
            return bufs
        return run

    out["martensite isotropic"] = mart(0)
    out["martensite central"] = mart(1)
    # a filled grain: every austenite cell of the plate's grain holds the plate, φ near its
    # interior value (the dense relaxation that follows growth, where every tile is active)
    plate = int(mm.ids.max())
    fids = np.where(mm.ids == mm.parent[plate], plate, mm.ids)
    x = np.linspace(0.0, 6.0, fids.size).reshape(fids.shape)
    fphi = np.where(fids == plate, 0.99 + 0.005 * np.sin(x * 7.0), 0.0)
    fphi[0], fphi[-1], fphi[:, 0], fphi[:, -1], fphi[:, :, 0], fphi[:, :, -1] = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    fbufs = (fphi.copy(), fids.copy(), mm.dforce.copy())

    def filled(MK, BK, PK):
        MK.step_kernel(fphi, fids, *fbufs, mm.parent, mm.Q, mm.n_grains, mm.w, 0, mm.a_lap,
                       mm.a_well, mm.S, pf.mobility, mm.dt, pf.claim_threshold)
        return fbufs

    out["martensite filled"] = filled
    # the same state in 16³ tiles (phase_field.tile_cells = 16): rows of 16 cells
    ftiles, fchanged = PK_tiles.all_tiles(fphi.shape, 16)

    def filled16(MK, BK, PK):
        MK.step_tiles(ftiles, ftiles.size, 16, fchanged, fphi, fids, *fbufs, mm.parent, mm.Q,
                      mm.n_grains, mm.w, 0, mm.a_lap, mm.a_well, mm.S, pf.mobility, mm.dt, pf.claim_threshold)
        return fbufs

    out["martensite filled 16"] = filled16
    bbufs = (bm.phi.copy(), bm.ids.copy(), bm.dforce.copy())

    def bphi(MK, BK, PK):
        hit = np.zeros_like(bm.hit)
        BK.phi_step(bm.phi, bm.ids, bm.c, *bbufs, bm.parent, bm.Q, bm.P, bm.active, hit, bm.centre_ids, 36.0,
                    bm.n_grains, bm.w, bm.a_lap, bm.a_well, bm.S, bpf.mobility, bm.dt, bpf.claim_threshold, bm.Qa,
                    bm.db.bcc, bm.Qg, bm.db.fcc, bm.vm, bm.E, bm.xlo, bm.xhi)
        return bbufs + (hit,)

    out["bainite phi"] = bphi
    mu, mob = bm.grid.zeros(), bm.grid.zeros()

    def bpot(MK, BK, PK):
        BK.carbon_potential(bm.phi, bm.c, mu, mob, bm.Qa, bm.db.bcc, bm.Qg, bm.db.fcc, 0, 0.0, bm.D_a, bm.D_g,
                            bm.RT, bm.xlo, bm.xhi, bm.fast_mu)
        return mu, mob

    out["carbon potential"] = bpot
    mu2, mob2 = bm.grid.zeros(), bm.grid.zeros()
    BKnew = importlib.import_module("mesosteel.pf.bainite_kernel")
    BKnew.carbon_potential(bm.phi, bm.c, mu2, mob2, bm.Qa, bm.db.bcc, bm.Qg, bm.db.fcc, 0, 0.0, bm.D_a, bm.D_g,
                           bm.RT, bm.xlo, bm.xhi, bm.fast_mu)
    bm.cgrid.fill(mu2)
    bm.cgrid.fill(mob2)
    c2 = bm.grid.zeros()

    def bcar(MK, BK, PK):
        BK.carbon_update(bm.c, mu2, mob2, c2, bm.dt / bm.dx**2)
        return (c2,)

    out["carbon update"] = bcar
    # the Allen-Cahn step of the generic engine on the bainite φ (ghosts as they are)
    ac = bm.grid.zeros()

    def allen_cahn(MK, BK, PK):
        PK.allen_cahn_step(bm.phi, ac, 1.0, 1.5, 1.0, 0.0, 1.0, 1.0, 0.01, ac, False, 1, n + 1)
        return (ac,)

    out["allen-cahn step"] = allen_cahn
    cells = {name: n**3 for name in out}
    if demo:
        args = demo_tiles(demo)
        dbufs = tuple(args[i].copy() for i in (7, 8, 9))  # φ, ids, S·g of the new step

        def demo_phi(MK, BK, PK):
            hit = np.zeros_like(args[14])
            grow = (np.zeros_like(args[3]),) if _takes_grow(BK.phi_tiles) else ()
            BK.phi_tiles(*args[:4], *grow, *args[4:7], *dbufs, *args[10:14], hit, *args[15:])
            return dbufs + (hit,)

        out["bainite phi demo tiles"] = demo_phi
        cells["bainite phi demo tiles"] = int(args[1]) * int(args[2]) ** 3
    return out, cells, (mm.martensite_fraction(), bm.bainite_fraction())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--base", type=Path, required=True, help="src/mesosteel directory of the reference revision")
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--grow", type=int, default=100, help="bainite steps before timing")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--demo", type=int, default=0, metavar="STEPS",
                    help="also time the bainite φ step on the default case's active tiles after STEPS steps")
    ap.add_argument("--only", nargs="*", default=None, help="time only the kernels whose names contain these words")
    a = ap.parse_args(argv)
    import numba

    if a.threads:
        numba.set_num_threads(a.threads)
    from mesosteel.pf import bainite_kernel as BK
    from mesosteel.pf import kernels as PK
    from mesosteel.pf import martensite_kernel as MK

    old = load_base(a.base.resolve())
    new = (MK, BK, PK)
    probs, cells, fractions = problems(a.n, a.grow, a.demo)
    if a.only:
        probs = {k: v for k, v in probs.items() if any(o in k for o in a.only)}
    worst = 0
    for name, run in probs.items():
        ref = [np.array(x) for x in run(*old)]
        got = run(*new)
        diff = max(float(np.abs(r - np.asarray(g)).max() / max(1.0, np.abs(r).max())) for r, g in zip(ref, got))
        same = all(np.array_equal(r, g) for r, g in zip(ref, got))
        if not name.startswith("bainite") and not same:
            print(f"{name}: outputs differ (relative {diff:.2e}); only the bainite φ may differ (by round-off)")
            worst = 1
        print(f"{name:22s} outputs {'identical' if same else f'differ by {diff:.1e} (relative)'}")
    load0 = os.getloadavg()[0]
    rates: dict = {}
    cpu_rates: dict = {}  # per second of the process' CPU time: steadier on a loaded machine
    for _ in range(a.repeats):
        for name, run in probs.items():
            for tag, mods in (("base", old), ("this", new)):
                t, cpu = time.perf_counter(), time.process_time()
                for _ in range(a.steps):
                    run(*mods)
                rates.setdefault((name, tag), []).append(cells[name] * a.steps / (time.perf_counter() - t))
                cpu_rates.setdefault((name, tag), []).append(cells[name] * a.steps / (time.process_time() - cpu))
    load1 = os.getloadavg()[0]
    print(f"grid {a.n}^3, plate fraction {fractions[0]:.4f}, sub-unit fraction {fractions[1]:.4f}, threads "
          f"{numba.get_num_threads()}, load {load0:.1f} -> {load1:.1f}, {a.steps} steps x {a.repeats} repeats")
    for title, table in (("wall-clock", rates), ("process CPU time", cpu_rates)):
        print(f"per second of {title}:")
        print(f"  {'kernel':22s} {'base best [cells/s]':>20s} {'this best':>11s} {'best/best':>10s} "
              f"{'median of pairs':>16s}")
        for name in probs:
            b, t = table[(name, "base")], table[(name, "this")]
            ratio = statistics.median(x / y for x, y in zip(t, b))
            print(f"  {name:22s} {max(b):20.3e} {max(t):11.3e} {max(t) / max(b):10.3f} {ratio:16.3f}")
    return worst


if __name__ == "__main__":
    sys.exit(main())
