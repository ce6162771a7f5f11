"""Benchmark: cost per cell of the coupled bainite update (φ with the local K(c, T) plus the
carbon equation with CALPHAD potentials) against the martensite φ update, in one run.

Both act on the same state: a single sub-unit grown for ``--grow`` steps at the centre of an
n³ crystal (400 °C, x = 0.0111, the thesis' §3.4 case). The martensite kernel
(:func:`mesosteel.pf.martensite_kernel.step_kernel`) is timed on that φ/ids with the
constant-K driving-force matrix of the sub-unit; the bainite step is
:func:`phi_step` + :func:`carbon_potential` + ghost fill + :func:`carbon_update`, i.e. what
``Bainite.advance`` does per step.

Usage::

    python benchmarks/bainite.py [--n 64] [--grow 300] [--steps 20] [--repeats 3] [--threads N]

Prints cell-updates/s of each and the ratio (target: bainite costs <= 3x martensite).
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))


def subunit_state(n: int, grow: int):
    """A Bainite model with one sub-unit grown for ``grow`` steps at the centre of an n³
    crystal (400 °C, x = 0.0111, the thesis' §3.4 case): the benchmark state."""
    from mesosteel.config import load_case
    from mesosteel.registry import get_model_class

    m = get_model_class("bainite")(load_case({
        "model": "bainite", "name": "bench", "grid": {"shape": [n, n, n]},
        "material": {"temperature_K": 673.15, "carbon_mole_fraction": 0.0111, "shear_modulus_Pa": 67e9,
                     "molar_volume_m3": 1e-6},
        "carbon": {"diffusivity_ferrite_m2_s": 2e-6, "diffusivity_austenite_m2_s": 2e-7},
        "microstructure": {"orientations": [[0.0, 0.0, 0.0]]},
        "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": 1}]},
    }))
    m.advance(grow)
    return m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--grow", type=int, default=300)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    import numba

    if a.threads:
        numba.set_num_threads(a.threads)
    from mesosteel.pf import martensite_theory as th
    from mesosteel.pf.bainite_kernel import carbon_potential, carbon_update, phi_step
    from mesosteel.pf.martensite import _sym6
    from mesosteel.pf.martensite_kernel import step_kernel

    n = a.n
    m = subunit_state(n, a.grow)
    case = m.case
    pf = case.phase_field
    mat = case.material
    # constant-K martensite matrix of the same sub-unit (K at the mean carbon)
    A = m.variant_operators(1)[m.plate_variant[0] - 1]
    Qm = m.Q.copy()
    Qm[m.n_grains + 1] = _sym6(th.quadratic_form(A, th.plate_coefficients(m.K, m.mu, m.plate_aspect[0],
                                                                          mat.poisson_ratio, mat.f1)))
    phi, ids = m.phi.copy(), m.ids.copy()
    phi2, ids2, df = phi.copy(), ids.copy(), m.dforce.copy()
    c, c2, mu, mob = m.c.copy(), m.c.copy(), m._mu.copy(), m._mob.copy()
    coef = m.dt / m.dx**2

    def mart():
        step_kernel(phi, ids, phi2, ids2, df, m.parent, Qm, m.n_grains, m.w, 0, m.a_lap, m.a_well, m.S,
                    pf.mobility, m.dt, pf.claim_threshold)

    def phi_only():
        phi_step(phi, ids, c, phi2, ids2, df, m.parent, m.Q, m.P, m.active, m.hit, m.centre_ids, 36.0,
                 m.n_grains, m.w, m.a_lap, m.a_well, m.S, pf.mobility, m.dt, pf.claim_threshold, m.Qa, m.db.bcc,
                 m.Qg, m.db.fcc, m.vm, m.E, m.xlo, m.xhi)

    def bain():
        phi_step(phi, ids, c, phi2, ids2, df, m.parent, m.Q, m.P, m.active, m.hit, m.centre_ids, 36.0,
                 m.n_grains, m.w, m.a_lap, m.a_well, m.S, pf.mobility, m.dt, pf.claim_threshold, m.Qa, m.db.bcc,
                 m.Qg, m.db.fcc, m.vm, m.E, m.xlo, m.xhi)
        carbon_potential(phi, c, mu, mob, m.Qa, m.db.bcc, m.Qg, m.db.fcc, 0, 0.0, m.D_a, m.D_g, m.RT, m.xlo, m.xhi, m.fast_mu)
        m.cgrid.fill(mu)
        m.cgrid.fill(mob)
        carbon_update(c, mu, mob, c2, coef)

    def carbon_only():
        carbon_potential(phi, c, mu, mob, m.Qa, m.db.bcc, m.Qg, m.db.fcc, 0, 0.0, m.D_a, m.D_g, m.RT, m.xlo, m.xhi, m.fast_mu)
        m.cgrid.fill(mu)
        m.cgrid.fill(mob)
        carbon_update(c, mu, mob, c2, coef)

    for f in (mart, bain, carbon_only, phi_only):
        f()  # compile / warm
    res = {}
    # interleave the repeats so that load changes hit both alike
    for r in range(a.repeats):
        for name, f in (("martensite", mart), ("bainite", bain), ("carbon", carbon_only), ("phi", phi_only)):
            t = time.perf_counter()
            for _ in range(a.steps):
                f()
            dt = time.perf_counter() - t
            res.setdefault(name, []).append(n**3 * a.steps / dt)
    load = os.getloadavg()[0]
    print(f"grid {n}^3, sub-unit fraction {m.bainite_fraction():.4f}, threads {numba.get_num_threads()}, "
          f"load {load:.1f}, {a.steps} steps x {a.repeats} repeats (best)")
    for k, v in res.items():
        print(f"  {k:11s} {max(v):.3e} cell-updates/s")
    ratio = max(res["martensite"]) / max(res["bainite"])
    print(f"  bainite costs {ratio:.2f}x the martensite update per cell (target <= 3)")


if __name__ == "__main__":
    main()
