"""mesosteel: mesoscale simulation of steel processing.

Areas (one subpackage each):

- :mod:`mesosteel.thermo`   Fe–C CALPHAD thermodynamics (Gustafson 1985).
- :mod:`mesosteel.crystal`  cubic rotations, orientations, lattice correspondences.
- :mod:`mesosteel.pf`       phase-field models on uniform grids (engine, martensite, bainite).
- :mod:`mesosteel.sph`      smoothed-particle hydrodynamics.
- :mod:`mesosteel.io`       HDF5/XDMF writers, previews, checkpoints (no physics).
- :mod:`mesosteel.parallel` distributed runs and parameter sweeps.
- :mod:`mesosteel.couple`   SPH and phase field coupled (solidification in flow).
- :mod:`mesosteel.gpu`      the CUDA backend.

Data flows one way: case file → validated config (:mod:`mesosteel.config`) → model
state + kernels (a :class:`mesosteel.model.Model`) → driver loop (:mod:`mesosteel.driver`)
→ writers (:mod:`mesosteel.io`).
"""
from __future__ import annotations

import os as _os
import sys as _sys

from ._version import __version__


def _default_threading_layer() -> None:
    """Numba's ``workqueue`` threading layer unless the user chose one.

    Its idle threads sleep instead of spinning, so a run on a machine where another
    process holds a core does not stall at every parallel region (OpenMP's spinning
    barrier made a two-thread SPH run 5x slower than one thread there; docs/performance.md,
    "Threads on a shared machine"). Set ``NUMBA_THREADING_LAYER=omp`` to choose OpenMP.
    """
    if "NUMBA_THREADING_LAYER" in _os.environ:
        return
    _os.environ["NUMBA_THREADING_LAYER"] = "workqueue"  # read when Numba is imported (and by child processes)
    if "numba" in _sys.modules:  # imported before mesosteel: still in time before the first parallel launch
        import numba

        if numba.config.THREADING_LAYER == "default":
            numba.config.THREADING_LAYER = "workqueue"


_default_threading_layer()

__all__ = ["run", "sweep", "load_case", "__version__"]


def run(case=None, out=None, overrides=None, **kwargs):
    """Run a case (path, shipped case name, or dict) and write its outputs to ``out``.

    Same as ``mesosteel run CASE --out OUT --set k=v ...``. Returns the summary dict.
    See :func:`mesosteel.driver.run` for all keyword arguments.
    """
    from .driver import run as _run

    return _run(case, out=out, overrides=overrides, **kwargs)


def sweep(case, params, out, overrides=None, **kwargs):
    """Run every combination of ``params`` (``{"cahn_hilliard.kappa": [1.0, 2.0], ...}``) of a case on
    dask.distributed, into ``out``; same as ``mesosteel sweep``. Returns the table rows.
    See :func:`mesosteel.parallel.sweep.sweep` for all keyword arguments.
    """
    from .parallel.sweep import sweep as _sweep

    return _sweep(case, params, out, overrides, **kwargs)


def load_case(case, overrides=None):
    """Load and validate a case (path, shipped name or dict) into its typed config."""
    from .config import load_case as _load

    return _load(case, overrides=overrides)
