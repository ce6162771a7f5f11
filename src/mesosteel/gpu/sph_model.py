"""``model = "sph"`` with ``run.backend = "cuda"``: the SPH model stepping on the device.

:class:`SPHCuda` subclasses :class:`mesosteel.sph.model.SPH` and replaces only the physics
of a step and the time-step limit (``_step``, ``_dt_limit``) by
:class:`~mesosteel.gpu.sph_cuda.SPHDevice`; the CPU model's time loop (``advance``,
``advance_to``, ``sph.end_time_s``), records, frames, checkpoints and checks run
unchanged on host copies.

Residency: the particle arrays the host sees (``particles`` and the rate arrays) are
properties that copy the device state back when they are read after device steps — at
outputs, checkpoints, checks and the energy/front records every ``sph.record_every``
steps — and never in between. ``load_state_arrays`` (restart) rebuilds the device copy.
"""
from __future__ import annotations

import numpy as np

from ..sph.model import SPH
from .device import require_cuda
from .support import require_supported
from .sph_cuda import SPHDevice

_RATES = ("acc", "dudt", "drhodt", "dvx", "phimax")


def _rate(name):
    def get(self):
        self._sync()
        return self._rates[name]

    def set_(self, value):
        self._rates[name] = value

    return property(get, set_)


class SPHCuda(SPH):
    """:class:`mesosteel.sph.model.SPH` with its steps on a CUDA device (one rank)."""

    distributed = False

    acc = _rate("acc")
    dudt = _rate("dudt")
    drhodt = _rate("drhodt")
    dvx = _rate("dvx")
    phimax = _rate("phimax")

    def __init__(self, case):
        require_supported(case)  # also when built directly, not through the driver
        require_cuda()
        self._stale = False
        self._devstate = None
        self._rates = {}
        self._nref = 0
        super().__init__(case)
        self._devstate = SPHDevice(self)

    # --- residency -----------------------------------------------------------------
    @property
    def particles(self):
        self._sync()
        return self._particles

    @particles.setter
    def particles(self, value):
        self._particles = value

    def _sync(self) -> None:
        """Copy the device state into the host arrays (after device steps only)."""
        if not self._stale:
            return
        self._stale = False
        for k, v in self._devstate.to_host().items():
            setattr(self, k, v)

    @property
    def n_reflections(self) -> int:
        dev = self._devstate
        return self._nref + (int(dev.hits.copy_to_host()[0]) if dev is not None else 0)

    @n_reflections.setter
    def n_reflections(self, value) -> None:
        self._nref = int(value)
        if self._devstate is not None:
            self._devstate.hits.copy_to_device(np.zeros(1, np.int64))

    def load_state_arrays(self, arrays) -> None:
        self._sync()
        super().load_state_arrays(arrays)
        self._devstate = SPHDevice(self)
        self.n_reflections = self._nref  # device counter restarts from the loaded count

    # --- physics on the device -----------------------------------------------------
    def _threads(self) -> int:
        return 1  # no CPU particle loops run while stepping (and no host read of pos)

    def _dt_limit(self) -> float:
        if self._devstate is None:  # during the CPU model's construction
            return super()._dt_limit()
        return self._devstate.dt_limit()

    def _step(self, dt) -> None:
        self._devstate._step(dt)
        self._stale = True
