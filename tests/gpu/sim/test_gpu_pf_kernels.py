"""CUDA phase-field kernels against the CPU kernels (float64).

Reference: the CPU Numba kernels of the engine, which the PF tests verify independently
(PFHub BM7 order, BM1, martensite physics). The CUDA kernels perform the same operations
in the same order; in the simulator that is IEEE double arithmetic in Python and the
results agree to rounding. Tolerance 1e-12 (relative to the field scale) leaves room for
the fused multiply-adds a real GPU contracts (a few ulps per step over a few steps),
while any indexing, boundary or masking error changes values at O(1e-3) or more.
"""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.pf.allen_cahn import AllenCahn
from mesosteel.pf.cahn_hilliard import CahnHilliard
from mesosteel.pf.grid import Grid
from mesosteel.pf.martensite import Martensite
from mesosteel.pf.verification import bm7_case

from numba import cuda  # noqa: E402  (the simulator or a GPU: see conftest)

from mesosteel.gpu.grid_cuda import fill_ghosts_device
from mesosteel.gpu.models import AllenCahnCuda, CahnHilliardCuda, MartensiteCuda
from mesosteel.gpu.pf_cuda import count_above

TOL = 1e-12


@pytest.mark.parametrize("bc", [
    {"x": "periodic", "y": "periodic", "z": "periodic"},
    {"x": "noflux", "y": "fixed", "z": "periodic"},
    {"x": "fixed", "y": "noflux", "z": "fixed"},
])
def test_ghost_fill_matches_cpu(bc):
    """Every ghost (faces, edges, corners) equals the CPU fill exactly: it is a copy or
    2v − x, one rounding in both."""
    g = Grid((5, 6, 7), 1.0, bc, {"x": (0.3, -0.2), "y": (1.0, 0.0), "z": (0.5, 0.25)})
    a = np.random.default_rng(1).random(g.padded_shape)
    d = cuda.to_device(a)
    g.fill(a)
    fill_ghosts_device(d, g.codes, g.lo, g.hi)
    assert np.array_equal(d.copy_to_host(), a)


def _ac_case(shape, boundary):
    return {"model": "allen_cahn", "name": "t", "run": {"seed": 4, "dt": 0.05},
            "grid": {"shape": shape, "spacing": 1.0, "boundary": boundary, "fixed_values": {"z": [1.0, 0.0]}},
            "allen_cahn": {"mobility": 1.0, "kappa": 1.5, "well": {"height": 1.0, "a": 0.0, "b": 1.0}},
            "initial": {"type": "noise", "value": 0.5, "amplitude": 0.2}}


@pytest.mark.parametrize("data", [
    _ac_case([8, 8, 8], {"x": "periodic", "y": "noflux", "z": "fixed"}),
    bm7_case(16, dt=0.01, t_end=0.03),  # 2D, fixed y, periodic x, with the BM7 source
], ids=["3d-mixed-bc", "2d-bm7-source"])
def test_allen_cahn_cuda_matches_cpu(data):
    cpu, gpu = AllenCahn(load_case(data)), AllenCahnCuda(load_case(data))
    cpu.advance(3)
    gpu.advance(3)
    a, b = cpu.fields["phi"], gpu.fields["phi"]  # padded: ghosts compared too
    assert np.abs(a - b).max() <= TOL * np.abs(a).max()
    # diagnostics read the host copy pulled from the device
    for k, v in cpu.diagnostics().items():
        assert gpu.diagnostics()[k] == pytest.approx(v, rel=TOL, abs=TOL)


def _ch_case(shape, boundary):
    # PFHub BM1 parameters (W 5, a 0.3, b 0.7, M 5, kappa 2) on a tiny grid, noisy start
    return {"model": "cahn_hilliard", "name": "t", "run": {"seed": 5},
            "grid": {"shape": shape, "spacing": 1.0, "boundary": boundary},
            "cahn_hilliard": {"mobility": 5.0, "kappa": 2.0, "well": {"height": 5.0, "a": 0.3, "b": 0.7}},
            "initial": {"type": "noise", "value": 0.5, "amplitude": 0.05}}


@pytest.mark.parametrize("data", [
    _ch_case([8, 7, 6], "periodic"),
    _ch_case([12, 10], {"x": "noflux", "y": "periodic"}),
], ids=["3d-periodic", "2d-noflux-x"])
def test_cahn_hilliard_cuda_matches_cpu(data):
    """c and mu (ghosts included) after 4 steps, and the diagnostics (free energy, mean
    and mass change: Σc is conserved on both, to round-off) from the pulled host copy."""
    cpu, gpu = CahnHilliard(load_case(data)), CahnHilliardCuda(load_case(data))
    cpu.advance(4)
    gpu.advance(4)
    for name in ("c", "mu"):
        a, b = cpu.fields[name], gpu.fields[name]
        assert np.abs(a - b).max() <= TOL * np.abs(a).max(), name
    dc, dg = cpu.diagnostics(), gpu.diagnostics()
    assert abs(dg["mass_rel_change"]) < 1e-13  # conservation on the device path itself
    for k, v in dc.items():
        assert dg[k] == pytest.approx(v, rel=TOL, abs=TOL), k


def _martensite_case(stencil="isotropic"):
    # two random grains, one given nucleus and boundary nuclei every 2 steps (host-side
    # nucleation between device steps, the random generator consumed the same way)
    return {"model": "martensite", "name": "t", "run": {"seed": 2},
            "grid": {"shape": [10, 10, 10]}, "material": {"shear_modulus_Pa": 72e9},
            "phase_field": {"stencil": stencil},
            "microstructure": {"grains": 2, "orientations": "random"},
            "nucleation": {"seeds": [{"position": [4.5, 4.5, 4.5], "variant": 1}],
                           "boundary_every": 2, "boundary_max": 3},
            "analysis": {"record_every": 2}}


def _assert_same_martensite(cpu, gpu):
    # phi is O(1): absolute 1e-12; dforce is J/m^3 (up to ~1e10): relative to its scale
    assert np.abs(cpu.phi - gpu.phi).max() <= TOL
    assert np.array_equal(cpu.ids, gpu.ids)
    assert np.abs(cpu.dforce - gpu.dforce).max() <= TOL * max(1.0, np.abs(cpu.dforce).max())
    assert cpu.n_plates == gpu.n_plates
    frac = [m.record.table(m._SERIES)["martensite_fraction"] for m in (cpu, gpu)]
    assert np.array_equal(*frac)  # counts: exact


@pytest.mark.parametrize("stencil,steps", [("isotropic", 5), ("central", 3)])
def test_martensite_cuda_matches_cpu(stencil, steps):
    cpu = Martensite(load_case(_martensite_case(stencil)))
    gpu = MartensiteCuda(load_case(_martensite_case(stencil)))
    cpu.advance(steps)
    gpu.advance(steps)
    _assert_same_martensite(cpu, gpu)
    assert gpu.claims > 0  # the plates grew into austenite: the claim branch ran
    assert gpu.n_plates >= 2  # a boundary nucleus was placed between device steps


def test_martensite_cuda_output_and_restart_mid_run():
    """A frame (device → host copy) in the middle changes nothing, and a restart from
    checkpoint_arrays into a fresh CUDA model continues as the uninterrupted CPU run."""
    cpu = Martensite(load_case(_martensite_case()))
    gpu = MartensiteCuda(load_case(_martensite_case()))
    cpu.advance(2)
    gpu.advance(2)
    f = gpu.frame()
    assert np.abs(f.fields["phi"] - cpu.frame().fields["phi"]).max() <= TOL
    saved = {k: np.array(v) for k, v in gpu.checkpoint_arrays().items()}
    rng = gpu.rng_state()
    again = MartensiteCuda(load_case(_martensite_case()))
    again.restore_arrays(saved)
    again.set_rng_state(rng)
    again.step, again.time = gpu.step, gpu.time
    cpu.advance(2)
    again.advance(2)
    _assert_same_martensite(cpu, again)


def test_count_above_matches_numpy():
    a = np.random.default_rng(3).random((7, 6, 9))
    assert count_above(cuda.to_device(a), 0.5) == int(np.count_nonzero(a[1:-1, 1:-1, 1:-1] > 0.5))


def test_dispatch_picks_the_cuda_models():
    from mesosteel.gpu import model_class

    assert model_class("martensite", "cuda") is MartensiteCuda
    assert model_class("allen_cahn", "cuda") is AllenCahnCuda
    assert model_class("cahn_hilliard", "cuda") is CahnHilliardCuda


def test_driver_run_with_backend_cuda(tmp_path):
    """Through mesosteel.run once the lead has wired run.backend (see docs/gpu.md)."""
    from mesosteel.config import RunConfig

    if "backend" not in RunConfig.model_fields:
        pytest.skip("run.backend is not in RunConfig")
    import mesosteel

    data = _martensite_case()
    data["run"] = {"seed": 2, "steps": 4, "output_every": 2, "previews": "none"}
    cpu = mesosteel.run(data, out=tmp_path / "cpu")
    data["run"]["backend"] = "cuda"
    gpu = mesosteel.run(data, out=tmp_path / "cuda")
    assert gpu["martensite_fraction"] == cpu["martensite_fraction"]
    assert gpu["n_plates"] == cpu["n_plates"]


def test_check_on_device_copies_only_a_bad_state():
    from mesosteel.errors import ModelRangeError

    gpu = MartensiteCuda(load_case(_martensite_case()))
    gpu.advance(1)
    gpu.check()
    assert gpu._where == "device"  # a good state stays on the device
    phi = gpu._dev["phi"].copy_to_host()
    phi[3, 4, 5] = 1.5  # out of [-0.1, 1.1]
    gpu._dev["phi"].copy_to_device(phi)
    with pytest.raises(ModelRangeError) as err:
        gpu.check()
    assert "(2, 3, 4)" in str(err.value)  # interior (0-based) index of padded [3, 4, 5]
    ac = AllenCahnCuda(load_case(_ac_case([8, 8, 8], "periodic")))
    ac.advance(1)
    ac.check()
    phi = ac._dev["phi"].copy_to_host()
    phi[2, 2, 2] = np.nan
    ac._dev["phi"].copy_to_device(phi)
    with pytest.raises(ModelRangeError):
        ac.check()
