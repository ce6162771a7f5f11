"""CPU vs CUDA (Numba's simulator) on small runs: the figure of docs/gpu.md (bainite) and
the numbers of docs/gpu.md and docs/validation.md. Not collected by pytest (about a minute).

    PYTHONPATH=src python3 tests/gpu/validation_runs.py [--n 16] [--steps 12]

Sets NUMBA_ENABLE_CUDASIM=1 itself (before Numba is imported) unless MESOSTEEL_GPU_TESTS=1
asks for a real GPU. Prints one JSON line per run; writes docs/img/gpu-bainite-cpu-vs-cuda.png.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if os.environ.get("MESOSTEEL_GPU_TESTS") != "1":
    os.environ["NUMBA_ENABLE_CUDASIM"] = "1"
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402

from mesosteel.config import load_case  # noqa: E402
from mesosteel.gpu.models import BainiteCuda, CahnHilliardCuda  # noqa: E402
from mesosteel.pf.bainite import Bainite  # noqa: E402
from mesosteel.pf.cahn_hilliard import CahnHilliard  # noqa: E402


def bainite_case(n: int) -> dict:
    """One sub-unit at the centre of an n^3 crystal, 400 °C, x = 0.0111 (the thesis'
    single sub-unit, tests/bainite/bainite_helpers.single_subunit)."""
    return {"model": "bainite", "name": "gpu_bainite", "run": {"seed": 1},
            "grid": {"shape": [n, n, n]},
            "material": {"temperature_K": 673.15, "carbon_mole_fraction": 0.0111, "shear_modulus_Pa": 67e9,
                         "molar_volume_m3": 1.0e-6},
            "carbon": {"diffusivity_ferrite_m2_s": 2e-6, "diffusivity_austenite_m2_s": 2e-7},
            "phase_field": {"gradient_bound": 0.1},
            "microstructure": {"orientations": [[0.0, 0.0, 0.0]]},
            "nucleation": {"seeds": [{"position": [(n - 1) / 2] * 3, "variant": 1}]}}


def run_bainite(n: int, steps: int) -> dict:
    cpu, gpu = Bainite(load_case(bainite_case(n))), BainiteCuda(load_case(bainite_case(n)))
    cpu.advance(steps)
    gpu.advance(steps)
    out = {"run": f"bainite {n}^3, {steps} steps", "claims": gpu.claims,
           "bainite_fraction": gpu.bainite_fraction(),
           "max_abs_diff_phi": float(np.abs(cpu.phi - gpu.phi).max()),
           "max_abs_diff_c": float(np.abs(cpu.c - gpu.c).max()),
           "max_rel_diff_driving_force": float(np.abs(cpu.dforce - gpu.dforce).max() / np.abs(cpu.dforce).max()),
           "ids_equal": bool(np.array_equal(cpu.ids, gpu.ids)),
           "carbon_rel_change_cpu": cpu.total_carbon() / cpu.carbon0 - 1.0,
           "carbon_rel_change_cuda": gpu.total_carbon() / gpu.carbon0 - 1.0,
           "x_austenite_mean": gpu.phase_compositions()[1], "x_ferrite_mean": gpu.phase_compositions()[2]}
    _figure(cpu, gpu, n, steps)
    return out


def run_cahn_hilliard(n: int, steps: int) -> dict:
    data = {"model": "cahn_hilliard", "name": "gpu_ch", "run": {"seed": 5},
            "grid": {"shape": [n, n, n], "spacing": 1.0, "boundary": "periodic"},
            "cahn_hilliard": {"mobility": 5.0, "kappa": 2.0, "well": {"height": 5.0, "a": 0.3, "b": 0.7}},
            "initial": {"type": "noise", "value": 0.5, "amplitude": 0.05}}
    cpu, gpu = CahnHilliard(load_case(data)), CahnHilliardCuda(load_case(data))
    cpu.advance(steps)
    gpu.advance(steps)
    d = gpu.diagnostics()
    return {"run": f"cahn_hilliard {n}^3 periodic, {steps} steps",
            "max_abs_diff_c": float(np.abs(cpu.fields["c"] - gpu.fields["c"]).max()),
            "free_energy_cpu": cpu.diagnostics()["free_energy"], "free_energy_cuda": d["free_energy"],
            "mass_rel_change_cuda": d["mass_rel_change"]}


def _figure(cpu, gpu, n, steps) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = n // 2
    pc, cc = cpu.frame().fields, gpu.frame().fields
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    im = ax[0].imshow(pc["phi"][:, :, k].T, origin="lower", cmap="viridis", vmin=0, vmax=1)
    ax[0].set_title("φ, CPU")
    fig.colorbar(im, ax=ax[0], shrink=0.8)
    im = ax[1].imshow(cc["c"][:, :, k].T, origin="lower", cmap="magma")
    ax[1].set_title("carbon c (mole fraction), CUDA")
    fig.colorbar(im, ax=ax[1], shrink=0.8)
    diff = np.abs(pc["c"] - cc["c"])[:, :, k].T
    im = ax[2].imshow(diff, origin="lower", cmap="Greys", vmin=0, vmax=max(float(diff.max()), 1e-16))
    ax[2].set_title(f"|c_CPU − c_CUDA| (max {diff.max():.1e})")
    fig.colorbar(im, ax=ax[2], shrink=0.8)
    for a in ax:
        a.set_xlabel("x [cells]")
    ax[0].set_ylabel("y [cells]")
    fig.suptitle(f"bainite sub-unit, {n}³, {steps} steps, mid z-slice: CPU and CUDA (simulator)")
    fig.savefig(ROOT / "docs" / "img" / "gpu-bainite-cpu-vs-cuda.png", dpi=80)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=16)
    ap.add_argument("--steps", type=int, default=12)
    a = ap.parse_args(argv)
    for r in (run_bainite(a.n, a.steps), run_cahn_hilliard(8, 20)):
        print(json.dumps(r, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
