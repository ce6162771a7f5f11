"""CPU vs GPU: martensite update on 256³, bainite update (φ and carbon) on 128³ and an SPH
dam break with 10⁶ particles.

    python3 benchmarks/gpu.py                       # on a machine with an NVIDIA GPU (< 10 min)
    python3 benchmarks/gpu.py --tiny                # tiny sizes, e.g. under NUMBA_ENABLE_CUDASIM=1
    python3 benchmarks/gpu.py --tiny --cpu-only     # the CPU half only: no CUDA needed

For each problem: builds the CPU model, copies its initial state to the device, runs
``--check-steps`` steps on both and reports the largest difference (they must agree to
``--tol`` relative to each field's scale), then times ``--cpu-steps`` CPU steps and
``--gpu-steps`` GPU steps (after one warm-up step that compiles the kernels) and prints
cell-updates/s or particle-steps/s, the speed-up, and the achieved fraction of the GPU's
peak memory bandwidth: ideal bytes moved per step (each array a kernel touches read or
written once; see ``bytes_per_step`` below) / time per step / peak, peak = 2 x memory
clock x bus width from the device attributes.

Without a usable CUDA device it says why and exits with status 2 (``--cpu-only`` runs and
times the CPU models alone, anywhere). ``--json FILE`` also writes the figures as JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
# the small launches (cell-list scans, --tiny sizes) are deliberate: no occupancy warnings
os.environ.setdefault("NUMBA_CUDA_LOW_OCCUPANCY_WARNINGS", "0")

from mesosteel.gpu.device import cuda_status, simulator_enabled  # noqa: E402


def _sync():
    from numba import cuda

    cuda.synchronize()


def _rel_diff(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    fin = np.isfinite(a) & np.isfinite(b)
    if not np.array_equal(np.isfinite(a), np.isfinite(b)):
        return float("inf")
    if not fin.any():
        return 0.0
    return float(np.abs(a[fin] - b[fin]).max() / max(1.0, np.abs(a[fin]).max()))


# --------------------------------------------------------------------------------------
# martensite


def martensite_case(n: int, seeds: int, rng_seed: int = 1) -> dict:
    rng = np.random.default_rng(rng_seed)
    pos = 0.2 + 0.6 * rng.random((seeds, 3))
    return {
        "model": "martensite", "name": f"bench_martensite_{n}", "run": {"seed": rng_seed},
        "grid": {"shape": [n, n, n]}, "material": {"shear_modulus_Pa": 72e9},
        "microstructure": {"grains": 1, "orientations": [[0.3, 0.5, 0.7]], "coordinates": "fraction"},
        "nucleation": {"seeds": [{"position": list(p), "variant": int(v)}
                                 for p, v in zip(pos, rng.integers(1, 25, seeds))]},
        "analysis": {"record_every": 10**9},
    }


def bainite_case(n: int, seeds: int, rng_seed: int = 1) -> dict:
    """Sub-units at random points of one grain, 400 °C, x = 0.0111 (as
    cases/bainite_single_subunit.toml), no nucleation during the run."""
    rng = np.random.default_rng(rng_seed)
    pos = 0.2 + 0.6 * rng.random((seeds, 3))
    return {
        "model": "bainite", "name": f"bench_bainite_{n}", "run": {"seed": rng_seed},
        "grid": {"shape": [n, n, n]},
        "material": {"temperature_K": 673.15, "carbon_mole_fraction": 0.0111, "shear_modulus_Pa": 67e9,
                     "molar_volume_m3": 1.0e-6},
        "carbon": {"diffusivity_ferrite_m2_s": 2e-6, "diffusivity_austenite_m2_s": 2e-7},
        "phase_field": {"gradient_bound": 0.1},
        "microstructure": {"grains": 1, "orientations": [[0.3, 0.5, 0.7]], "coordinates": "fraction"},
        "nucleation": {"seeds": [{"position": list(p), "variant": int(v)}
                                 for p, v in zip(pos, rng.integers(1, 25, seeds))]},
        "subunits": {"max_subunits": max(seeds, 1)},
        "analysis": {"record_every": 10**9},
    }


def _bench_pf(label, cpu_cls, gpu_name, data, fields, bytes_fn, check_steps, cpu_steps, gpu_steps, tol,
              cpu_only):
    """Agreement after ``check_steps`` on both, then timed steps. ``gpu_name``: the class in
    mesosteel.gpu.models; ``fields``: label → attribute compared (relative to its scale),
    the ids exactly; ``bytes_fn``: (module of mesosteel.gpu, function) giving the ideal
    bytes per cell. With ``cpu_only`` nothing of mesosteel.gpu (numba.cuda) is imported."""
    import importlib

    from mesosteel.config import load_case

    cpu = cpu_cls(load_case(data))
    cpu.advance(check_steps)  # also compiles (or loads) the CPU kernels before timing
    cells = cpu.grid.n_cells
    res = {"problem": label, "cells": cells, "rate_unit": "cell-updates/s"}
    if not cpu_only:
        per_cell = getattr(importlib.import_module(f"mesosteel.gpu.{bytes_fn[0]}"), bytes_fn[1])()
        gpu = getattr(importlib.import_module("mesosteel.gpu.models"), gpu_name)(load_case(data))
        gpu.advance(check_steps)
        diff = {k: _rel_diff(getattr(cpu, a), getattr(gpu, a)) for k, a in fields.items()}
        diff["ids_mismatch"] = int(np.count_nonzero(cpu.ids != gpu.ids))
        ok = all(v <= tol for k, v in diff.items() if k != "ids_mismatch") and diff["ids_mismatch"] == 0
        res.update(agree=ok, diff=diff, bytes_per_step=per_cell * cells)
    t = time.perf_counter()
    cpu.advance(cpu_steps)
    t_cpu = (time.perf_counter() - t) / cpu_steps
    res.update(cpu_s_per_step=t_cpu, cpu_rate=cells / t_cpu)
    if cpu_only:
        return res
    gpu.advance(1)  # compiled already; one more step before timing
    _sync()
    t = time.perf_counter()
    gpu.advance(gpu_steps)
    _sync()
    t_gpu = (time.perf_counter() - t) / gpu_steps
    res.update(gpu_s_per_step=t_gpu, gpu_rate=cells / t_gpu, transformed_fraction=gpu.martensite_fraction())
    return res


def bench_martensite(n, seeds, check_steps, cpu_steps, gpu_steps, tol, cpu_only=False):
    from mesosteel.pf.martensite import Martensite

    return _bench_pf(f"martensite {n}^3, {seeds} plates", Martensite, "MartensiteCuda", martensite_case(n, seeds),
                     {"phi": "phi", "driving_force": "dforce"}, ("pf_cuda", "bytes_per_cell_martensite"),
                     check_steps, cpu_steps, gpu_steps, tol, cpu_only)


def bench_bainite(n, seeds, check_steps, cpu_steps, gpu_steps, tol, cpu_only=False):
    from mesosteel.pf.bainite import Bainite

    return _bench_pf(f"bainite {n}^3, {seeds} sub-units (phi + carbon)", Bainite, "BainiteCuda",
                     bainite_case(n, seeds), {"phi": "phi", "c": "c", "driving_force": "dforce"},
                     ("bainite_cuda", "bytes_per_cell_bainite"), check_steps, cpu_steps, gpu_steps, tol, cpu_only)


# --------------------------------------------------------------------------------------
# SPH dam break


def dambreak_case(n_side: int) -> dict:
    """Square water column a = 1 m of n_side² particles with three layers of fixed wall
    particles, Tait water, continuity density, Verlet (as cases/sph_dambreak_square.toml)."""
    a, dx = 1.0, 1.0 / n_side
    w = 3 * dx
    blocks = [{"fluid": "water", "lo_m": [0.0, 0.0], "hi_m": [a, a], "spacing_m": dx, "density_kg_m3": 1000.0,
               "hydrostatic": True}]
    for lo, hi in (([-w, -w], [4 * a + w, 0.0]), ([-w, 0.0], [0.0, 2 * a]), ([4 * a, 0.0], [4 * a + w, 2 * a])):
        blocks.append({"kind": "fixed", "fluid": "water", "lo_m": lo, "hi_m": hi, "spacing_m": dx,
                       "density_kg_m3": 1000.0})
    return {
        "model": "sph", "name": f"bench_dambreak_{n_side}", "run": {"seed": 0},
        "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 1.3 * dx, "density": "continuity",
                "av_alpha": 0.1, "av_beta": 0.0, "record_every": 10**9},
        "fluids": {"water": {"eos": "tait", "rho0_kg_m3": 1000.0, "gamma": 7.0, "c0_m_s": 44.3}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [4 * a, 2 * a], "boundary": "reflective"},
        "gravity": {"g_m_s2": [0.0, -9.81]},
        "block": blocks,
    }


def bench_sph(n_side, check_steps, cpu_steps, gpu_steps, tol, cpu_only=False):
    from mesosteel.config import load_case
    from mesosteel.registry import get_model_class

    case = load_case(dambreak_case(n_side))
    cpu = get_model_class("sph")(case)
    if cpu_only:
        cpu.advance(check_steps)
        t = time.perf_counter()
        cpu.advance(cpu_steps)
        t_cpu = (time.perf_counter() - t) / cpu_steps
        return {"problem": f"SPH dam break, {cpu.pos.shape[0]} particles", "particles": cpu.n_updates,
                "cpu_s_per_step": t_cpu, "cpu_rate": cpu.n_updates / t_cpu, "rate_unit": "particle-steps/s"}
    from mesosteel.gpu.sph_cuda import SPHDevice

    dev = SPHDevice(cpu)
    cpu.advance(check_steps)
    dev.advance(check_steps)
    st = dev.to_host()
    diff = {k: _rel_diff(getattr(cpu, k), st[k]) for k in ("pos", "vel", "rho", "u", "p")}
    ok = all(v <= tol for v in diff.values())
    t = time.perf_counter()
    cpu.advance(cpu_steps)
    t_cpu = (time.perf_counter() - t) / cpu_steps
    dev.advance(1)
    _sync()
    t = time.perf_counter()
    dev.advance(gpu_steps)
    _sync()
    t_gpu = (time.perf_counter() - t) / gpu_steps
    n = cpu.n_updates  # fluid + fixed particles
    return {"problem": f"SPH dam break, {cpu.pos.shape[0]} particles", "particles": n, "agree": ok, "diff": diff,
            "cpu_s_per_step": t_cpu, "gpu_s_per_step": t_gpu,
            "cpu_rate": n / t_cpu, "gpu_rate": n / t_gpu, "rate_unit": "particle-steps/s",
            "bytes_per_step": dev.bytes_per_step()}


# --------------------------------------------------------------------------------------


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tiny", action="store_true", help="10^3 grids and ~150 particles, one step each (tests, simulator)")
    ap.add_argument("--cpu-only", action="store_true", help="run and time the CPU models only (no CUDA needed)")
    ap.add_argument("--pf-size", type=int, default=256, help="martensite grid cells per axis (default 256)")
    ap.add_argument("--plates", type=int, default=8, help="martensite nuclei (default 8)")
    ap.add_argument("--bainite-size", type=int, default=128, help="bainite grid cells per axis (default 128)")
    ap.add_argument("--subunits", type=int, default=8, help="bainite sub-units (default 8)")
    ap.add_argument("--sph-side", type=int, default=1000, help="water column particles per side (default 1000: 10^6)")
    ap.add_argument("--check-steps", type=int, default=3, help="steps run on both and compared (default 3)")
    ap.add_argument("--cpu-steps", type=int, default=3, help="timed CPU steps (default 3)")
    ap.add_argument("--gpu-steps", type=int, default=30, help="timed GPU steps (default 30)")
    ap.add_argument("--tol", type=float, default=1e-10, help="largest relative CPU/GPU difference accepted")
    ap.add_argument("--skip", choices=["pf", "martensite", "bainite", "sph"], action="append", default=[],
                    help="leave a problem out (pf: martensite and bainite)")
    ap.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    a = ap.parse_args(argv)
    if a.tiny:
        a.pf_size, a.plates, a.sph_side, a.check_steps, a.cpu_steps, a.gpu_steps = 10, 1, 5, 1, 1, 1
        a.bainite_size, a.subunits = 10, 1
    if "pf" in a.skip:
        a.skip += ["martensite", "bainite"]
    ok, why = (True, "none (--cpu-only)") if a.cpu_only else cuda_status()
    if not ok:
        print(f"benchmarks/gpu.py: cannot run: {why}. Needs an NVIDIA GPU with a CUDA 12 driver and "
              "pip install 'mesosteel[cuda]' (or NUMBA_ENABLE_CUDASIM=1 with --tiny to exercise the code, "
              "or --cpu-only).", file=sys.stderr)
        return 2
    import numba

    peak, dev_name = None, why
    if not (simulator_enabled() or a.cpu_only):
        from mesosteel.gpu.device import device_info

        try:
            info = device_info()
        except Exception as exc:  # an attribute the driver no longer reports
            dev_name = f"{why} (memory clock / bus width not readable: {exc}; bandwidth fraction n/a)"
        else:
            cc = info.compute_capability
            peak = info.peak_bandwidth_Bps
            dev_name = (f"{info.name} (cc {cc[0]}.{cc[1]}, {info.multiprocessors} SMs, "
                        f"{info.memory_clock_khz / 1e3:.0f} MHz x {info.bus_width_bit} bit)")
    print(f"device: {dev_name}; peak bandwidth: {'n/a' if peak is None else f'{peak / 1e9:.0f} GB/s'}; "
          f"CPU: {numba.get_num_threads()} Numba threads")
    steps = (a.check_steps, a.cpu_steps, a.gpu_steps, a.tol, a.cpu_only)
    results = []
    if "martensite" not in a.skip:
        results.append(bench_martensite(a.pf_size, a.plates, *steps))
    if "bainite" not in a.skip:
        results.append(bench_bainite(a.bainite_size, a.subunits, *steps))
    if "sph" not in a.skip:
        try:
            import mesosteel.sph  # noqa: F401
        except ImportError:
            print("SPH: skipped (mesosteel.sph is not installed in this tree)")
        else:
            results.append(bench_sph(a.sph_side, *steps))
    for r in results:
        print(f"{r['problem']}:\n  CPU {r['cpu_rate']:.3e} {r['rate_unit']} ({r['cpu_s_per_step'] * 1e3:.1f} ms/step)")
        if a.cpu_only:
            continue
        r["speedup"] = r["cpu_s_per_step"] / r["gpu_s_per_step"]
        r["bandwidth_fraction"] = None if peak is None else r["bytes_per_step"] / r["gpu_s_per_step"] / peak
        bw = "n/a" if peak is None else f"{100 * r['bandwidth_fraction']:.1f} % of peak"
        print(f"  GPU {r['gpu_rate']:.3e} {r['rate_unit']} ({r['gpu_s_per_step'] * 1e3:.2f} ms/step), "
              f"speed-up {r['speedup']:.1f}x, memory bandwidth {bw} "
              f"({r['bytes_per_step'] / r['gpu_s_per_step'] / 1e9:.1f} GB/s achieved)\n"
              f"  agree={r['agree']} (max rel. diff {max(v for v in r['diff'].values()):.2e})")
    if a.json:
        a.json.write_text(json.dumps({"device": dev_name, "peak_bandwidth_Bps": peak, "results": results},
                                     indent=2, default=float))
    return 0 if all(r.get("agree", True) for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
