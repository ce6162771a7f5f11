"""Every CUDA kernel compiles to PTX for a real GPU (no GPU needed: NVVM only).

    PYTHONPATH=src python3 tests/gpu/ptx_check.py     # exit 0 ok, 1 failures, 3 cannot check

The simulator runs the kernels as Python, so it does not type-check them the way the
CUDA compiler does; this script compiles each kernel with the argument types its wrapper
passes (float64/int64/int8/bool arrays, C layout), for compute capability 8.0. It needs
NVVM and NVRTC (wheels ``nvidia-cuda-nvcc-cu12`` and ``nvidia-cuda-nvrtc-cu12``, in the
test extra); without them it says so and exits with 3. Run by
``tests/gpu/test_gpu_simulator.py`` next to the simulator tests.
"""
from __future__ import annotations

import importlib.util
import os
import sys

import numpy as np

if importlib.util.find_spec("numba_cuda") is None:
    print("numba-cuda is not installed")
    sys.exit(3)
if os.environ.get("NUMBA_ENABLE_CUDASIM", "0") not in ("", "0"):
    print("NUMBA_ENABLE_CUDASIM is set: PTX compilation needs the real CUDA target")
    sys.exit(3)

import numba  # noqa: E402
from numba import cuda  # noqa: E402

F1, F2, F3 = np.zeros(2), np.zeros((2, 3)), np.zeros((2, 2, 2))
I1, I3, K1, B1 = np.zeros(2, np.int64), np.zeros((2, 2, 2), np.int64), np.zeros(2, np.int8), np.zeros(3, np.bool_)
f, i, b = 1.0, 1, True


def _kernels():
    from mesosteel.gpu import bainite_cuda as BC
    from mesosteel.gpu import grid_cuda as G
    from mesosteel.gpu import pf_cuda as P
    from mesosteel.gpu import sph_cuda as S

    cells = (f, F1, B1, I1, I1, I1, I1)  # radius, length, periodic, ncell, cid, start, order
    nbr = (I1, F1, F1, F1, F1, i, i)  # the 27-neighbour table and strides of mesosteel.pf.plate_cell
    model = (i, i, f, f, f, f, f, f)  # n_grains, stencil, claim, a_lap, a_well, scale, mobility, dt
    yield from [
        ("fill_x", G._fill_x, (F3, i, f, f)), ("fill_y", G._fill_y, (F3, i, f, f)), ("fill_z", G._fill_z, (F3, i, f, f)),
        ("allen_cahn", P._allen_cahn, (F3, F3, f, f, f, f, f, f, f, F3, b)),
        ("cahn_hilliard_mu", P._cahn_hilliard_mu, (F3, F3, f, f, f, f, f)),
        ("cahn_hilliard_update", P._cahn_hilliard_update, (F3, F3, f, f)),
        ("martensite", P._martensite, (F3, I3, F3, I3, F3, (I1, I1), F2, nbr, model, I1)),
        ("count_above", P._count_above, (F3, f, I1)), ("count_bad", P._count_bad, (F3, f, f, I1)),
        # bainite: the CALPHAD functions are inlined device twins (mesosteel.gpu.twin)
        ("bainite_phi", BC._phi_step, (F3, I3, F3, F3, I3, F3, (I1, I1), F2, F2, (F1, F1, F1, F1, f, f, f, f), model, I1,
                                       (F2, f), nbr, I1)),
        ("claimable", BC._claimable, (I1, I1, I1)),
        ("carbon_potential", BC._carbon_potential, (F3, F3, F3, F3, F1, F1, F1, F1, i, f, f, f, f, f, f, b)),
        ("carbon_update", BC._carbon_update, (F3, F3, F3, F3, f)),
        ("plate_volumes", BC._plate_volumes, (F3, I3, i, I1)), ("release", BC._release, (F3, I3, I3, I1)),
        ("bounds", S._bounds, (F2, i, F1, F1)),
        ("cell_ids", S._cell_ids, (F2, f, f, f, f, f, f, i, i, i, I1, I1)),
        ("scan_chunks", S._scan_chunks, (I1, i, i, I1)), ("scan_parts", S._scan_parts, (I1,)),
        ("scan_apply", S._scan_apply, (I1, i, i, I1)), ("scatter", S._scatter, (I1, I1, I1)),
        ("sort_cells", S._sort_cells, (I1, I1, i)),
        ("neighbour_counts", S._neighbour_counts, (F2,) + cells + (I1,)),
        ("summation_density", S._summation_density, (F2, F1, K1) + cells + (i, f, i, F1)),
        ("eos", S._eos, (F1, F1, I1, K1, I1, F1, F1, F1, F1, F1, F1, F1, F1, F1, F1)),
        ("xsph_velocity", S._xsph_velocity, (F2, F2, F1, F1, K1) + cells + (i, f, i, f, b, F2)),
        ("rates", S._rates, (F2, F2, F2, F1, F1, F1, F1, F1, I1, K1) + cells
         + (i, f, i, f, f, f, f, f, F1, f, f, f, b, b, F2, F1, F1, F2, F1)),
        ("dt_limits", S._dt_limits, (f, F1, F1, F2, F1, I1, K1, F1, F1, f, f, F1)),
        ("verlet_pre", S._verlet_pre, (K1, F2, F2, F2, F1, F1, F1, F1, F2, f, f, b, F2, F1, F1, F2, F2)),
        ("verlet_mid", S._verlet_mid, (F2, F2, F1, F1, F1, F1, F1, f, b, F2, F1, F1)),
        ("verlet_post", S._verlet_post, (K1, F2, F2, F1, F1, F1, F1, f, b, F2, F1, F1)),
        ("pc_half", S._pc_half, (K1, F2, F2, F2, F1, F1, F1, F1, F2, f, b, F2, F2, F1, F1)),
        ("pc_full", S._pc_full, (K1, F2, F2, F2, F2, F1, F1, F1, F1, F2, f, b, F2, F2, F1, F1)),
        ("copy", S._copy, (I1, I1)),
        ("walls", S._walls, (F2, F2, F2, K1, b, F1, F1, B1, F2, i, b, I1, F1, B1)),
    ]


def _nvvm_problem():
    def trivial(a):
        a[0] = 1.0

    try:
        cuda.compile_ptx(trivial, (numba.typeof(F1),), cc=(8, 0))
    except Exception as exc:  # NVVM / NVRTC libraries missing
        return f"cannot compile PTX here ({type(exc).__name__}: {str(exc).splitlines()[0][:160]})"
    return None


def _stand_in_device() -> None:
    """Device functions that are not inlined (the CALPHAD twins of mesosteel.gpu.twin)
    are compiled for the compute capability of the current device, which needs a GPU
    driver; stand in a device of cc 8.0, the target of this check."""
    from numba.cuda import dispatcher

    class _CC80:
        compute_capability = (8, 0)

    if hasattr(dispatcher, "get_current_device"):
        dispatcher.get_current_device = _CC80


def main() -> int:
    _stand_in_device()
    why = _nvvm_problem()
    if why:
        print(why)
        return 3
    failed = []
    names = []
    for name, kern, args in _kernels():
        names.append(name)
        try:
            cuda.compile_ptx(kern.py_func, tuple(numba.typeof(a) for a in args), cc=(8, 0))
        except Exception as exc:
            failed.append(f"{name}: {type(exc).__name__}: {exc}"[:2000])
    if failed:
        print("\n".join(failed))
        return 1
    print(f"{len(names)} kernels compiled to PTX (cc 8.0): {', '.join(names)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
