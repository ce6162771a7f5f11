"""CUDA SPH kernels against the CPU SPH code of mesosteel.sph (float64).

Reference: the CPU Numba code (neighbour list, summation density, pair rates, EOS,
boundaries, integrators), verified on its own by the SPH tests (Sod tube against the
exact Riemann solution, conservation, dam-break front). The device kernels scan the cells
in the order the CPU list is built, so every sum is accumulated in the same order; the
tolerance 1e-12 relative to each array's scale covers the ulps a GPU's fused
multiply-adds change over a few steps, while a wrong neighbour, sign or boundary changes
values at O(1e-3) or more.
"""
from __future__ import annotations

import numpy as np
import pytest

sph = pytest.importorskip("mesosteel.sph", reason="mesosteel.sph is not importable")

from numba import cuda  # noqa: E402

from mesosteel.config import load_case  # noqa: E402
from mesosteel.gpu.sph_cuda import DeviceCells, SPHDevice, neighbour_counts  # noqa: E402
from mesosteel.registry import get_model_class  # noqa: E402
from mesosteel.sph import boundaries  # noqa: E402
from mesosteel.sph.neighbours import neighbour_list  # noqa: E402
from mesosteel.gpu import sph_cuda  # noqa: E402
from mesosteel.gpu.grid_cuda import THREADS, blocks  # noqa: E402

TOL = 1e-12


def build(data):
    case = load_case(data)
    return get_model_class(case.model)(case)


def dambreak_2d(n=6):
    """Water column with fixed-particle walls, a virtual-particle obstacle with friction,
    a reflective segment, XSPH (also in the continuity equation), continuity density, a
    zero pressure floor and the Verlet integrator."""
    a, dx = 1.0, 1.0 / n
    w = 3 * dx
    blocks = [{"fluid": "water", "lo_m": [0.0, 0.0], "hi_m": [a, a], "spacing_m": dx, "density_kg_m3": 1000.0,
               "hydrostatic": True}]
    for lo, hi in (([-w, -w], [2 * a + w, 0.0]), ([-w, 0.0], [0.0, a + 0.5]), ([2 * a, 0.0], [2 * a + w, a + 0.5])):
        blocks.append({"kind": "fixed", "fluid": "water", "lo_m": lo, "hi_m": hi, "spacing_m": dx,
                       "density_kg_m3": 1000.0})
    return {
        "model": "sph", "name": "t", "run": {"seed": 0},
        "sph": {"dimension": 2, "kernel": "cubic_spline", "h_m": 1.3 * dx, "density": "continuity",
                "av_alpha": 0.1, "av_beta": 0.0, "xsph_epsilon": 0.3},
        "fluids": {"water": {"eos": "tait", "rho0_kg_m3": 1000.0, "gamma": 7.0, "c0_m_s": 44.3,
                             "min_pressure_Pa": 0.0}},
        "domain": {"lo_m": [0.0, 0.0], "hi_m": [2 * a, a + 0.5], "boundary": "reflective"},
        "gravity": {"g_m_s2": [0.0, -9.81]},
        "virtual": {"D_m2_s2": 20.0, "friction": True},
        "block": blocks,
        "obstacle": [{"start_m": [1.1, 0.0], "end_m": [1.1, 0.3], "boundary": "virtual"},
                     {"start_m": [1.5, 0.0], "end_m": [1.6, 0.3], "boundary": "reflective"}],
    }


def periodic_gas_3d():
    """Two counter-moving ideal-gas slabs with a hot spot in a periodic box: summation
    density, heat conduction, Lucy kernel, predictor-corrector."""
    blocks = [{"fluid": "gas", "lo_m": [0.0, 0.0, 0.0], "hi_m": [1.0, 1.0, 0.5], "spacing_m": 0.25,
               "density_kg_m3": 1.0, "temperature_K": 300.0, "velocity_m_s": [0.3, 0.0, 0.0],
               "hot_spot": {"center_m": [0.5, 0.5, 0.25], "sigma_m": 0.2, "amplitude_K": 50.0}},
              {"fluid": "gas", "lo_m": [0.0, 0.0, 0.5], "hi_m": [1.0, 1.0, 1.0], "spacing_m": 0.25,
               "density_kg_m3": 1.0, "temperature_K": 300.0, "velocity_m_s": [-0.3, 0.1, 0.0]}]
    return {
        "model": "sph", "name": "t", "run": {"seed": 0},
        "sph": {"dimension": 3, "kernel": "lucy", "h_m": 0.4, "density": "summation",
                "integrator": "predictor_corrector"},
        "fluids": {"gas": {"eos": "ideal_gas", "gamma": 1.4, "cv_J_kgK": 717.0, "conductivity_W_mK": 0.5}},
        "domain": {"lo_m": [0.0, 0.0, 0.0], "hi_m": [1.0, 1.0, 1.0], "boundary": "periodic"},
        "block": blocks,
    }


def _close(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    fin = np.isfinite(a)
    assert np.array_equal(fin, np.isfinite(b))
    scale = max(1.0, np.abs(a[fin]).max()) if fin.any() else 1.0
    return np.abs(a[fin] - b[fin]).max() <= TOL * scale if fin.any() else True


@pytest.mark.parametrize("make", [dambreak_2d, periodic_gas_3d], ids=["dambreak-2d", "periodic-gas-3d"])
def test_cell_list_finds_the_cpu_neighbours(make):
    m = build(make())
    pos = cuda.to_device(m.pos)
    cells = DeviceCells(pos, m.support, m.lo, m.hi, m.periodic)
    nl = neighbour_list(m.pos, m.support, m.lo, m.hi, m.periodic)
    assert np.array_equal(neighbour_counts(pos, cells).copy_to_host(), np.diff(nl.offsets))
    # cells sorted: each particle sits in its cell's slice, slices ascending by index
    start, order, cid = (cells.start.copy_to_host(), cells.order.copy_to_host(), cells.cid.copy_to_host())
    assert start[-1] == m.pos.shape[0]
    for c in np.unique(cid):
        sl = order[start[c]:start[c + 1]]
        assert np.array_equal(sl, np.flatnonzero(cid == c))


# the 2D dam break is stepped through the model in test_sph_model_cuda_backend_matches_cpu_model
@pytest.mark.parametrize("make,steps", [(periodic_gas_3d, 1)], ids=["periodic-gas-3d"])
def test_sph_device_steps_match_cpu(make, steps):
    cpu = build(make())
    dev = SPHDevice(build(make()))
    # the state right after construction (cells, density, EOS, rates evaluated on the CPU)
    dev.evaluate(dev.d["pos"], dev.d["vel"], dev.d["u"], dev.d["rho"])
    st = dev.to_host()
    for k in ("rho", "p", "c", "acc", "dudt", "drhodt", "dvx", "phimax"):
        assert _close(getattr(cpu, k), st[k]), k
    cpu.advance(steps)
    dev.advance(steps)
    assert dev.dt == pytest.approx(cpu.dt, rel=TOL)
    assert dev.time == pytest.approx(cpu.time, rel=TOL)
    st = dev.to_host()
    for k in SPHDevice.STATE:
        assert _close(getattr(cpu, k), st[k]), k
    assert dev.n_reflections == cpu.n_reflections


@pytest.mark.parametrize("mirror", [False, True], ids=["back", "mirror"])
def test_walls_match_cpu_reflect_and_wrap(mirror):
    """Random steps from inside a box, a third leaving it or crossing one of two
    segments, back to the old position or mirrored across the wall: positions,
    velocities, counts and periodic wraps equal the CPU's (copies, sign flips and one
    reflection formula: exact up to rounding)."""
    rng = np.random.default_rng(5)
    n = 120
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 2.0, 0.0])
    old = np.zeros((n, 3))
    old[:, :2] = rng.random((n, 2)) * hi[:2]
    new = old + np.pad(0.3 * rng.standard_normal((n, 2)), ((0, 0), (0, 1)))
    vel = np.pad(rng.standard_normal((n, 2)), ((0, 0), (0, 1)))
    kind = np.where(rng.random(n) < 0.1, 1, 0).astype(np.int8)
    segs = np.array([[0.5, 0.2, 0.5, 1.0], [0.1, 1.5, 0.9, 1.7]])
    reflective = np.array([True, False, False])
    periodic = np.array([False, True, False])
    length = np.where(periodic, hi - lo, 0.0)
    d_new, d_old, d_vel = cuda.to_device(new), cuda.to_device(old), cuda.to_device(vel)
    hits = cuda.to_device(np.zeros(1, np.int64))
    sph_cuda._walls[blocks(n), THREADS](d_new, d_old, d_vel, cuda.to_device(kind), True, cuda.to_device(lo),
                                        cuda.to_device(hi), cuda.to_device(reflective), cuda.to_device(segs), 2,
                                        mirror, hits, cuda.to_device(length), cuda.to_device(periodic))
    nref = boundaries.reflect(new, old, vel, kind, lo, hi, reflective, segs, mirror)
    boundaries.wrap_periodic(new, lo, length, periodic)
    assert nref > 10  # the random steps do hit walls and segments
    assert int(hits.copy_to_host()[0]) == nref
    assert np.abs(d_new.copy_to_host() - new).max() <= TOL
    assert np.abs(d_vel.copy_to_host() - vel).max() <= TOL * np.abs(vel).max()


def test_sph_model_cuda_backend_matches_cpu_model():
    """SPHCuda through the CPU model's own loop: records every 2 steps, a shortened last
    step at sph.end_time_s, frames, summary and a restart from checkpoint_arrays."""
    from mesosteel.gpu import model_class
    from mesosteel.gpu.sph_model import SPHCuda

    assert model_class("sph", "cuda") is SPHCuda
    data = dambreak_2d()
    probe = build(data)
    data["sph"].update(record_every=2, end_time_s=2.5 * probe.dt)
    cpu, gpu = build(data), SPHCuda(load_case(data))
    cpu.advance(2)
    gpu.advance(2)
    saved = {k: np.array(v) for k, v in gpu.checkpoint_arrays().items()}
    cpu.advance(2)  # the third step is shortened to land on end_time_s, the fourth does nothing
    gpu.advance(2)
    assert gpu.stopped and cpu.stopped and gpu.time == cpu.time
    for k in SPHDevice.STATE:
        assert _close(getattr(cpu, k), getattr(gpu, k)), k
    assert np.allclose(cpu.record.array("series"), gpu.record.array("series"), rtol=TOL, atol=0)
    fc, fg = cpu.frame(), gpu.frame()
    for k, v in fc.attributes.items():
        assert _close(v, fg.attributes[k]), k
    assert gpu.summary()["reflections"] == cpu.summary()["reflections"]
    again = SPHCuda(load_case(data))
    again.restore_arrays(saved)
    again.step, again.time = 2, gpu.record.row("series", 1)["time_s"]
    again.advance(2)
    assert _close(cpu.pos, again.pos) and _close(cpu.vel, again.vel)
