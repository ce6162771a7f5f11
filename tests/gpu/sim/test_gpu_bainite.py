"""CUDA bainite kernels and BainiteCuda against the CPU bainite model (float64).

Reference: the CPU kernels of :mod:`mesosteel.pf.bainite_kernel`, which tests/bainite
verify independently (carbon conservation, T0′ growth rule, pycalphad potentials, the
thesis' sub-unit shapes). The device kernels perform the same operations in the same
order, and their thermodynamics is the CPU kernels' source compiled for the device
(:mod:`mesosteel.gpu.twin`); in the simulator that runs as plain Python, so these
tests also compare the Python evaluation of the CALPHAD functions with their compiled CPU
form. Tolerance 1e-12 relative to each field's scale, as for martensite: room for the
fused multiply-adds of a real GPU, while an indexing, boundary, masking or thermodynamic
error shows at 1e-6 or more (one ulp of μ_C ~ 1e-11 J/mol is far below).
"""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.pf import bainite_kernel as BK
from mesosteel.pf.bainite import Bainite

from numba import cuda  # noqa: E402  (the simulator or a GPU: see conftest)

from mesosteel.gpu import bainite_cuda as BC
from mesosteel.gpu.grid_cuda import fill_ghosts_device
from mesosteel.gpu.models import BainiteCuda

TOL = 1e-12


def bainite_case(n=10, carbon_boundary="noflux", mobility="atomic"):
    """Two random grains, a given sub-unit, grain-boundary nucleation (W_s high enough to
    accept) and autocatalysis every 2 steps, sub-units that stop after 3 steps or at a
    boundary: every host decision runs between device steps in a few steps."""
    carbon = {"diffusivity_ferrite_m2_s": 2e-6, "diffusivity_austenite_m2_s": 2e-7, "boundary": carbon_boundary}
    if mobility == "constant":
        carbon.update(mobility="constant", constant_mobility=2e-17)
    return {"model": "bainite", "name": "t", "run": {"seed": 3},
            "grid": {"shape": [n, n, n]},
            "material": {"temperature_K": 673.15, "carbon_mole_fraction": 0.0111, "shear_modulus_Pa": 67e9,
                         "molar_volume_m3": 1.0e-6},
            "carbon": carbon,
            "phase_field": {"gradient_bound": 0.1},
            "microstructure": {"grains": 2, "orientations": "random"},
            "nucleation": {"seeds": [{"position": [4.5, 4.5, 4.5], "variant": 1}],
                           "boundary_every": 2, "boundary_max": 2, "ws_celsius": 900.0},
            "autocatalysis": {"every": 2, "trials": 20, "distance_cells": [1.0, 3.0], "sequential": False},
            "subunits": {"lifetime_steps": 3, "boundary_clearance_cells": 2.0},
            "analysis": {"record_every": 2}}


def _rel(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(1.0, np.abs(np.asarray(a)).max()))


def _dev(*arrays):
    return [cuda.to_device(np.ascontiguousarray(a)) for a in arrays]


@pytest.fixture(scope="module")
def grown():
    """A CPU model after 4 steps: sub-units with diffuse interfaces (0 < h < 1), partitioned
    carbon, stopped and growing sub-units."""
    m = Bainite(load_case(bainite_case()))
    m.advance(4)
    assert m.active[m.n_grains + 1:m.n_grains + 1 + m.n_plates].min() == 0  # one stopped
    return m


@pytest.mark.parametrize("thermo", ["folded", "general", "magnetic"])
def test_phi_and_carbon_kernels_match_cpu(grown, thermo):
    """φ step (claims, T0′ rule, active/stopped sub-units, boundary flags), carbon
    potential and carbon update with the three evaluations of the CALPHAD functions:
    the folded μ_C, the general kernel, and the general kernel with the magnetic term
    evaluated per call (Q[9] = 0)."""
    m = grown
    Qa, Qg = m.Qa.copy(), m.Qg.copy()
    if thermo == "magnetic":
        Qa[9] = Qg[9] = 0.0
    fast = thermo == "folded"
    pf = m.case.phase_field
    tabs = (m.parent, m.Q, m.P, m.active)
    scal = (0.0, m.n_grains, m.w, m.a_lap, m.a_well, m.S, pf.mobility, m.dt, pf.claim_threshold)
    th = (Qa, m.db.bcc, Qg, m.db.fcc, m.vm, m.E, m.xlo, m.xhi)
    # CPU (hit_r2 = 0: every boundary contact counts, so the flag branch runs)
    out = [m.grid.zeros(), np.full(m.grid.padded_shape, -1, np.int64), m.grid.zeros()]
    hit = np.zeros_like(m.hit)
    ncl = BK.phi_step(m.phi, m.ids, m.c, *out, *tabs, hit, m.centre_ids, *scal, *th)
    dout = _dev(m.grid.zeros(), np.full(m.grid.padded_shape, -1, np.int64), m.grid.zeros())
    dhit, dnc = _dev(np.zeros_like(m.hit), np.zeros(1, np.int64))
    BC.bainite_phi_step_device(*_dev(m.phi, m.ids, m.c), *dout, *_dev(*tabs), dhit, *_dev(m.centre_ids), *scal[:2],
                               cuda.to_device(m.w), *scal[3:], *_dev(Qa, m.db.bcc, Qg, m.db.fcc), *th[4:], dnc)
    assert ncl > 0 and hit.any()  # cells joined a sub-unit and sub-units touched a boundary
    assert int(dnc.copy_to_host()[0]) == ncl
    assert np.array_equal(dhit.copy_to_host(), hit)
    assert np.array_equal(dout[1].copy_to_host(), out[1])
    assert _rel(out[0], dout[0].copy_to_host()) <= TOL
    assert _rel(out[2], dout[2].copy_to_host()) <= TOL  # S·g [J/m^3], relative to its scale

    for constant, bc in ((0, "noflux"), (1, "periodic")):
        g = m.cgrid if bc == m.case.carbon.boundary else type(m.cgrid)(m.grid.shape, m.dx, bc)
        mu, mob, c2 = m.grid.zeros(), m.grid.zeros(), m.grid.zeros()
        args = (constant, 2e-17, m.D_a, m.D_g, m.RT, m.xlo, m.xhi, fast)
        BK.carbon_potential(m.phi, m.c, mu, mob, Qa, m.db.bcc, Qg, m.db.fcc, *args)
        g.fill(mu)
        g.fill(mob)
        BK.carbon_update(m.c, mu, mob, c2, m.dt / m.dx**2)
        dmu, dmob, dc2 = _dev(m.grid.zeros(), m.grid.zeros(), m.grid.zeros())
        dphi, dc = _dev(m.phi, m.c)
        BC.carbon_potential_device(dphi, dc, dmu, dmob, *_dev(Qa, m.db.bcc, Qg, m.db.fcc), *args)
        fill_ghosts_device(dmu, g.codes, g.lo, g.hi)
        fill_ghosts_device(dmob, g.codes, g.lo, g.hi)
        BC.carbon_update_device(dc, dmu, dmob, dc2, m.dt / m.dx**2)
        assert _rel(mu, dmu.copy_to_host()) <= TOL  # J/mol (|μ| ~ 1e4..1e5)
        assert _rel(mob, dmob.copy_to_host()) <= TOL
        assert np.abs(c2 - dc2.copy_to_host()).max() <= TOL * np.abs(c2).max()


def test_life_cycle_kernels_match_numpy(grown):
    """Sub-unit volumes (cells with φ > 0.5, as the CPU life cycle counts them with
    bincount) and the release of stopped sub-units (as Bainite._release)."""
    m = grown
    first, n = m.n_grains + 1, m.n_plates
    ids, phi = m.grid.interior(m.ids), m.grid.interior(m.phi)
    ref = np.bincount(np.maximum(ids[phi > 0.5] - first, -1) + 1, minlength=n + 1)[1:n + 1]
    dphi, dids = _dev(m.phi, m.ids)
    assert np.array_equal(BC.plate_volumes_device(dphi, dids, first, n), ref)
    assert ref.min() > 0
    stopped = np.zeros_like(m.active)
    pids = first + np.arange(0, n, 2)
    stopped[pids] = 1
    cpu_ids, cpu_phi = m.ids.copy(), m.phi.copy()
    free = np.isin(ids, pids) & (phi <= 0.5)
    assert free.any()
    cpu_ids[1:-1, 1:-1, 1:-1][free] = m.base_ids[free]
    cpu_phi[1:-1, 1:-1, 1:-1][free] = 0.0
    BC.release_device(dphi, dids, cuda.to_device(m.base_ids), cuda.to_device(stopped))
    assert np.array_equal(dids.copy_to_host(), cpu_ids)
    assert np.array_equal(dphi.copy_to_host(), cpu_phi)


def _assert_same_bainite(cpu, gpu):
    assert cpu.n_plates == gpu.n_plates and cpu.n_sheaves == gpu.n_sheaves
    assert np.array_equal(cpu.counts, gpu.counts)  # nucleation trials consumed the RNG alike
    assert np.array_equal(cpu.ids, gpu.ids)
    for name in ("active", "hit", "plate_stop", "plate_step", "plate_sheaf"):
        assert np.array_equal(getattr(cpu, name), getattr(gpu, name)), name
    assert np.abs(cpu.phi - gpu.phi).max() <= TOL
    assert np.abs(cpu.c - gpu.c).max() <= TOL * np.abs(cpu.c).max()
    assert _rel(cpu.dforce, gpu.dforce) <= TOL
    for k, v in cpu.record.table(cpu._SERIES).items():
        assert np.allclose(gpu.record.table(gpu._SERIES)[k], v, rtol=TOL, atol=TOL, equal_nan=True), k


@pytest.mark.parametrize("variant", [{}, {"carbon_boundary": "periodic", "mobility": "constant"}],
                         ids=["atomic-noflux", "constant-periodic"])
def test_bainite_cuda_matches_cpu(variant):
    """Six steps with nucleation, autocatalysis, stops (lifetime and boundary) and releases
    on the host between device steps."""
    cpu = Bainite(load_case(bainite_case(**variant)))
    gpu = BainiteCuda(load_case(bainite_case(**variant)))
    cpu.advance(6)
    gpu.advance(6)
    _assert_same_bainite(cpu, gpu)
    first = cpu.n_grains + 1
    assert gpu.claims > 0 and gpu.counts[1] > 0 and gpu.counts[3] > 0  # growth, both kinds of nuclei
    assert (cpu.plate_stop[:cpu.n_plates] >= 0).any() and cpu.hit[first:].any()  # stops ran
    assert gpu.summary() == pytest.approx(cpu.summary(), rel=TOL, nan_ok=True)


def test_bainite_cuda_restart_mid_run():
    """A frame and a checkpoint after 2 steps, then a fresh CUDA model loaded from it,
    continue as the uninterrupted CPU run (2 more steps: the first stops happen there)."""
    cpu = Bainite(load_case(bainite_case()))
    gpu = BainiteCuda(load_case(bainite_case()))
    cpu.advance(2)
    gpu.advance(2)
    f, fc = gpu.frame(), cpu.frame()
    for k in ("phi", "c", "grain_id"):
        assert np.abs(f.fields[k] - fc.fields[k]).max() <= TOL * max(1.0, np.abs(fc.fields[k]).max())
    saved = {k: np.array(v) for k, v in gpu.checkpoint_arrays().items()}
    again = BainiteCuda(load_case(bainite_case()))
    again.restore_arrays(saved)
    again.set_rng_state(gpu.rng_state())
    again.step, again.time = gpu.step, gpu.time
    cpu.advance(2)
    again.advance(2)
    _assert_same_bainite(cpu, again)
    assert (cpu.plate_stop >= 0).any()


def test_bainite_check_on_device():
    from mesosteel.errors import ModelRangeError

    gpu = BainiteCuda(load_case(bainite_case()))
    gpu.advance(1)
    gpu.check()
    assert gpu._where == "device"  # a good state is not copied back
    c = gpu._dev["c"].copy_to_host()
    c[2, 3, 4] = -0.01
    gpu._dev["c"].copy_to_device(c)
    with pytest.raises(ModelRangeError, match=r"\(1, 2, 3\)"):
        gpu.check()


def test_driver_bainite_backend_cuda(tmp_path):
    """mesosteel.run with run.backend = "cuda" gives the CPU run's summary."""
    import mesosteel
    from mesosteel.gpu import model_class

    assert model_class("bainite", "cuda") is BainiteCuda
    data = bainite_case()
    data["run"] = {"seed": 3, "steps": 4, "output_every": 2, "previews": "none"}
    cpu = mesosteel.run(data, out=tmp_path / "cpu")
    data["run"]["backend"] = "cuda"
    gpu = mesosteel.run(data, out=tmp_path / "cuda")
    for k in ("bainite_fraction", "x_austenite_mean", "x_ferrite_mean", "n_subunits", "carbon_rel_change"):
        assert gpu[k] == pytest.approx(cpu[k], rel=TOL, abs=TOL), k
