"""``run.backend`` → the model class to build.

``backend = "cpu"`` (default) is the registered model unchanged. ``backend = "cuda"``
selects the CUDA subclass listed in :data:`CUDA_MODELS`; a model without one, or a
machine without CUDA, is a :class:`~mesosteel.errors.CaseError` before the first step.
"""
from __future__ import annotations

import importlib

from ..errors import CaseError
from .device import require_cuda
from .support import require_supported

BACKENDS = ("cpu", "cuda")

#: models with a CUDA path: case-file name → "module:class"
CUDA_MODELS: dict[str, str] = {
    "allen_cahn": "mesosteel.gpu.models:AllenCahnCuda",
    "cahn_hilliard": "mesosteel.gpu.models:CahnHilliardCuda",
    "martensite": "mesosteel.gpu.models:MartensiteCuda",
    "bainite": "mesosteel.gpu.models:BainiteCuda",
    "sph": "mesosteel.gpu.sph_model:SPHCuda",
}


def backend_of(case) -> str:
    """``case.run.backend`` if the run section has the key, else "cpu"."""
    return getattr(case.run, "backend", "cpu")


def model_class(name: str, backend: str = "cpu"):
    """The class that runs model ``name`` on ``backend`` ("cpu" or "cuda").

    Raises
    ------
    CaseError
        unknown backend, a model without a CUDA path, or no usable CUDA here.
    """
    from ..registry import get_model_class

    if backend == "cpu":
        return get_model_class(name)
    if backend != "cuda":
        raise CaseError(f"run.backend = {backend!r}: expected one of {list(BACKENDS)}")
    if name not in CUDA_MODELS:
        raise CaseError(f"run.backend = 'cuda': model {name!r} has no CUDA path yet (CUDA: "
                        f"{sorted(CUDA_MODELS)}); use run.backend = 'cpu'")
    require_cuda()
    return _load(name)


def _load(name: str):
    """The CUDA class of model ``name`` (imports numba.cuda; no check that CUDA can run)."""
    module, _, attr = CUDA_MODELS[name].partition(":")
    return getattr(importlib.import_module(module), attr)


def build_model(case):
    """Build the model of a validated ``case`` on the backend its ``[run]`` asks for; a
    CUDA case whose physics the device path lacks is refused first
    (:func:`mesosteel.gpu.support.require_supported`)."""
    backend = backend_of(case)
    if backend == "cuda" and case.model in CUDA_MODELS:
        require_supported(case)
    return model_class(case.model, backend)(case)
