"""Backend selection and device arithmetic, in the ordinary (non-simulator) process."""
from __future__ import annotations

import pytest

from mesosteel.errors import CaseError
from mesosteel.gpu import cuda_status, model_class
from mesosteel.gpu.device import peak_bandwidth
from mesosteel.pf.allen_cahn import AllenCahn
from mesosteel.pf.bainite import Bainite
from mesosteel.pf.martensite import Martensite


def test_cpu_backend_is_the_registered_model():
    assert model_class("allen_cahn", "cpu") is AllenCahn
    assert model_class("martensite", "cpu") is Martensite
    assert model_class("bainite", "cpu") is Bainite


def test_cuda_models_run_on_one_rank():
    """The CUDA classes override the CPU models' distributed flag (the driver refuses
    mpiexec/--ranks for them before building anything)."""
    pytest.importorskip("numba_cuda")
    from mesosteel.gpu import CUDA_MODELS
    from mesosteel.gpu.dispatch import _load

    assert {"allen_cahn", "cahn_hilliard", "martensite", "bainite", "sph"} <= set(CUDA_MODELS)
    for name in CUDA_MODELS:
        assert _load(name).distributed is False, name


def test_unknown_backend_and_model_without_cuda_path_are_case_errors():
    with pytest.raises(CaseError, match="run.backend = 'gpu'"):
        model_class("allen_cahn", "gpu")
    with pytest.raises(CaseError, match="solidification.*no CUDA path"):
        model_class("solidification", "cuda")


def test_cuda_backend_without_device_says_why():
    ok, why = cuda_status()
    if ok:
        pytest.skip(f"CUDA usable here ({why})")
    with pytest.raises(CaseError, match=r"run.backend = 'cuda': .*use run.backend = 'cpu'"):
        model_class("martensite", "cuda")


def test_peak_bandwidth_from_attributes():
    # NVIDIA's H100 SXM5 data sheet quotes 3.35 TB/s for HBM3 at 2619 MHz on a 5120-bit
    # bus; A100 40GB: 1555 GB/s at 1215 MHz, 5120 bit. Rounded as the data sheets round.
    assert peak_bandwidth(2_619_000, 5120) / 1e12 == pytest.approx(3.35, abs=0.005)
    assert peak_bandwidth(1_215_000, 5120) / 1e9 == pytest.approx(1555, abs=1)


def _benchmark():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "gpu.py"
    spec = importlib.util.spec_from_file_location("bench_gpu", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_benchmark_without_gpu_says_why(capsys):
    ok, why = cuda_status()
    if ok:
        pytest.skip(f"CUDA usable here ({why})")
    assert _benchmark().main([]) == 2
    assert "cannot run" in capsys.readouterr().err


def test_benchmark_cpu_half_runs_anywhere(tmp_path):
    """--cpu-only: the three CPU problems at tiny size, without importing numba.cuda
    (timings are not checked)."""
    import json

    out = tmp_path / "cpu.json"
    assert _benchmark().main(["--tiny", "--cpu-only", "--json", str(out)]) == 0
    res = json.loads(out.read_text())["results"]
    assert [r["problem"].split()[0] for r in res][:2] == ["martensite", "bainite"]
    assert all(r["cpu_rate"] > 0 for r in res)


def test_cuda_refuses_sph_physics_it_lacks_even_without_a_gpu():
    """The support check runs before the CUDA check: a user learns what the device path
    lacks on any machine (surface tension and viscous stress of Hysing's bubble)."""
    from mesosteel.config import load_case
    from mesosteel.gpu.dispatch import build_model

    cfg = load_case("sph_bubble_hysing", {"run.backend": "cuda"})
    with pytest.raises(CaseError, match=r"sph.density = \"number_density\".*CUDA backend does not implement"):
        build_model(cfg)
