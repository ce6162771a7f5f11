"""CUDA device twins of CPU Numba functions (no second copy of the formulas).

The phase-field kernels on the device need the per-cell physics of
:mod:`mesosteel.pf.plate_cell`, :mod:`mesosteel.pf.martensite_kernel` and
:mod:`mesosteel.pf.bainite_kernel`, and through them the CALPHAD chemical potentials and
Gibbs energies of :mod:`mesosteel.thermo.kernels`. Instead of porting those functions,
:func:`device_twin` compiles the *same Python source* for the CUDA target: it
takes the ``py_func`` of a CPU ``@njit`` function, rebinds the ``@njit`` functions it calls
(directly or as attributes of a module, ``TK.g_mu_d2_fixed_T``) to their own device twins,
recursively, and wraps the result with ``cuda.jit(device=True)``. A fix in the
per-cell physics or the thermodynamic kernels therefore reaches the GPU path unchanged.

Each twin keeps the inlining choice of its CPU function: the small cell functions
(``inline="always"``) are inlined at the Numba IR level,
the CALPHAD functions are separate device functions that NVVM inlines as it sees fit
(inlining the whole chain at the IR level into every call site compiled six times slower).
A separate device function is compiled for the compute capability of the current device,
so ``tests/gpu/ptx_check.py`` names one (8.0) where there is no GPU. In the simulator the
twins are the plain Python functions, run on the simulator's arrays (which the CPU
dispatchers could not take).
"""
from __future__ import annotations

import types

from numba import cuda
from numba.core.dispatcher import Dispatcher

from .device import simulator_enabled

_TWINS: dict[int, object] = {}


def _retarget_module(mod: types.ModuleType, names) -> types.ModuleType:
    """A stand-in for module ``mod`` whose attributes ``names`` are device twins (the
    ``@njit`` ones) or the module's own values (constants)."""
    out = types.ModuleType(f"{mod.__name__}[cuda]")
    for n in names:
        if hasattr(mod, n):
            v = getattr(mod, n)
            setattr(out, n, device_twin(v) if isinstance(v, Dispatcher) else v)
    return out


def device_twin(fn):
    """The CUDA device function compiled from the Python source of the CPU ``@njit``
    function ``fn`` (see the module docstring); cached, so each function has one twin."""
    if not isinstance(fn, Dispatcher):
        raise TypeError(f"{fn!r} is not a Numba @njit function")
    key = id(fn)
    if key in _TWINS:
        return _TWINS[key]
    py = fn.py_func
    names = py.__code__.co_names
    g = dict(py.__globals__)
    for n in names:
        v = g.get(n)
        if isinstance(v, Dispatcher):
            g[n] = device_twin(v)
        elif isinstance(v, types.ModuleType) and v.__name__.startswith("mesosteel."):
            g[n] = _retarget_module(v, names)
    f = types.FunctionType(py.__code__, g, py.__name__, py.__defaults__, py.__closure__)
    f.__doc__ = py.__doc__
    f.__qualname__ = py.__qualname__ + "[cuda]"
    if simulator_enabled():
        # the simulator would run the device function through its module swap (a lock and a
        # scan of the function's globals on every call); the CPU source uses no cuda.*, so
        # the plain Python function is the same computation, many times faster
        twin = f
    else:
        twin = cuda.jit(device=True, inline=fn.targetoptions.get("inline", "never"))(f)
    _TWINS[key] = twin
    return twin


__all__ = ["device_twin"]
