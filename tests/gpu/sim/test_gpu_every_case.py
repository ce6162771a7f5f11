"""Every shipped case with ``run.backend = "cuda"``, in the CUDA simulator at a tiny size: it
is refused before step 1 (the table of docs/gpu.md) or it runs the CPU's physics — two steps
on both backends give the same fields (grids) or particles (SPH) to 1e-12 relative.

Tiny sizes: grid cases on 10³ cells (3D) or 16² (2D); SPH cases on a lattice coarsened by a
factor k (spacing, smoothing length and wall range times k, so the case's geometry is kept
and neighbours per particle stay the same), which takes them from 10⁴ to 10²–10³ particles.
"""
from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

import mesosteel
from mesosteel.config import cases_dir, load_case
from mesosteel.gpu import CUDA_MODELS
from mesosteel.gpu.support import unsupported
from mesosteel.io.frames import list_outputs, read_frame

CASES = sorted(p.stem for p in cases_dir().glob("*.toml"))
#: lattice coarsening of the SPH cases (default 8); the square dam break's walls are three
#: spacings thick (one layer left at k = 3)
SPH_COARSEN = {"sph_dambreak_square": 3.0}
#: lengths that scale with the lattice
_SCALED = ("spacing_m", "h_m", "r0_m")
RTOL = 1e-12


def _coarsen(d, k):
    if isinstance(d, dict):
        return {key: v * k if key in _SCALED and isinstance(v, (int, float)) else _coarsen(v, k)
                for key, v in d.items()}
    if isinstance(d, list):
        return [_coarsen(v, k) for v in d]
    return d


def _shorten_tube(case, half_m, wall_m):
    """A Sod tube (blocks left, right, left wall, right wall) cut to ``half_m`` either side
    of its diaphragm at x = 0.75 m, with end walls ``wall_m`` thick."""
    lo, hi = 0.75 - half_m, 0.75 + half_m
    for key, b in zip(("left", "right", "wall_l", "wall_r"), case["block"]):
        b["lo_m"][0], b["hi_m"][0] = {"left": (lo, 0.75), "right": (0.75, hi), "wall_l": (lo - wall_m, lo),
                                      "wall_r": (hi, hi + wall_m)}[key]
    case["domain"]["lo_m"][0], case["domain"]["hi_m"][0] = lo - wall_m, hi + wall_m


def _tiny(name, cfg):
    case = tomllib.loads((cases_dir() / f"{name}.toml").read_text())
    case.setdefault("run", {})["previews"] = "none"
    if cfg.model == "sph":
        if name == "sph_sod_2d_strip":
            # periodic in y over 0.04 m = 2 supports: the lattice cannot coarsen; the tube is
            # shortened instead, to 2 cm either side of the diaphragm
            _shorten_tube(case, 0.02, 0.02)
            return case
        if name == "sph_dambreak_square":
            # a 0.3 m column in a 1.2 x 0.6 m box (the walls' three layers become one at k = 3)
            case["block"][0]["hi_m"] = [0.3, 0.3]
            case["domain"]["hi_m"] = [1.2, 0.6]
            case["block"][1]["hi_m"][0] = 1.2214285714285714
            case["block"][2]["hi_m"][1] = 0.6
            case["block"][3]["lo_m"][0], case["block"][3]["hi_m"] = 1.2, [1.2214285714285714, 0.6]
        if name == "sph_spheric_test2":
            case["walls"]["layers"] = 1  # at k = 8 three layers would be 0.77 m thick
        if name == "sph_sod_2d":
            # 0.3 m either side of the diaphragm, half the periodic height
            _shorten_tube(case, 0.3, 0.03)
            case["domain"]["hi_m"][1] = 0.375
            for b in case["block"]:
                b["hi_m"][1] = 0.375
        return _coarsen(case, SPH_COARSEN.get(name, 8.0))
    case["grid"]["shape"] = [10] * 3 if len(cfg.grid.shape) == 3 else [16] * len(cfg.grid.shape)
    return case


def _first_and_last(case, backend, out):
    c = copy.deepcopy(case)
    c["run"]["backend"] = backend
    mesosteel.run(c, out=out, steps=2, progress=False)
    frames = list_outputs(out)
    return read_frame(frames[0]), read_frame(frames[-1])


def _arrays(frame):
    if "fields" in frame:
        return frame["fields"]
    return dict(frame["attributes"], positions=frame["positions"])


@pytest.mark.parametrize("name", CASES)
def test_every_case_matches_the_cpu_or_is_refused(name, tmp_path):
    cfg = load_case(name, {"run.backend": "cuda"})
    if cfg.model not in CUDA_MODELS or unsupported(cfg):
        pytest.skip("refused before step 1 (tests/gpu/sim/test_gpu_refusals.py)")
    case = _tiny(name, cfg)
    start, cpu = _first_and_last(case, "cpu", tmp_path / "cpu")
    _, gpu = _first_and_last(case, "cuda", tmp_path / "cuda")
    assert cpu["step"] == gpu["step"] == 2
    a, b, a0 = _arrays(cpu), _arrays(gpu), _arrays(start)
    assert set(a) == set(b)
    assert any(not np.array_equal(a[k], a0[k]) for k in a), "nothing changed in two steps: the test could not fail"
    for k in a:
        x, y = np.asarray(a[k], float), np.asarray(b[k], float)
        scale = max(float(np.max(np.abs(x))), 1e-300) if x.size else 1.0
        assert x.shape == y.shape and np.max(np.abs(x - y), initial=0.0) <= RTOL * scale, (name, k)
