"""CUDA variants of the phase-field models: the same model, its fields on the device.

:class:`AllenCahnCuda` and :class:`MartensiteCuda` subclass the CPU models and replace
only the time loop. Everything else (case schema, initial state, nucleation, stability
limit, diagnostics, frames, checkpoints) is the CPU model's code working on host copies.

Residency protocol
------------------
``self._where`` says which copy of the fields is current: ``"host"`` (the host arrays were
written: push before the next step), ``"device"`` (the kernels ran: pull before the host
is read) or ``"both"``. The host fields are properties: reading them pulls from the device
when it is newer, so the driver's ``frame()``, ``state_arrays()``, ``check()`` and
``diagnostics()`` copy back exactly when they are called (at output, checkpoint and check
steps) and never in between. The methods of the CPU models that *write* the host fields
(martensite: ``add_plate``, ``load_state_arrays``; Allen–Cahn: ``load_state_arrays``)
mark the host current, so the next step pushes them. The martensite volume fraction
recorded every ``analysis.record_every`` steps is counted on the device (no copy).
"""
from __future__ import annotations

import numpy as np

from ..pf.allen_cahn import AllenCahn
from ..pf.martensite import Martensite
from ..pf.verification import bm7_source
from .device import check_device_memory, require_cuda


def _cuda():
    from numba import cuda

    return cuda


class _Resident:
    """Bookkeeping of host/device copies for the names in ``_device_fields``."""

    _device_fields: tuple[str, ...] = ()
    _where = "host"
    _dev: dict | None = None

    def _host_array(self, name):
        if self._dev is not None and self._where == "device":
            self._pull()
        return self._host[name]

    def _set_host_array(self, name, value):
        if not hasattr(self, "_host"):
            self._host = {}
        self._host[name] = value
        self._where = "host"

    def _push(self) -> None:
        cuda = _cuda()
        for name in self._device_fields:
            h = np.ascontiguousarray(self._host[name])
            if self._dev.get(name) is None or self._dev[name].shape != h.shape:
                self._dev[name] = cuda.to_device(h)
            else:
                self._dev[name].copy_to_device(h)
        self._push_tables()
        self._where = "both"

    def _push_tables(self) -> None:
        pass

    def _pull(self) -> None:
        for name in self._device_fields:
            self._dev[name].copy_to_host(self._host[name])
        self._where = "both"


def _resident(name):
    return property(lambda self: self._host_array(name), lambda self, v: self._set_host_array(name, v))


# --------------------------------------------------------------------------------------


class AllenCahnCuda(_Resident, AllenCahn):
    """:class:`mesosteel.pf.allen_cahn.AllenCahn` stepping ``phi`` on the device.

    With ``allen_cahn.source = "pfhub_bm7"`` the source term is evaluated on the host and
    copied to the device every step (a verification case; the copy dominates there).
    """

    _device_fields = ("phi",)

    def __init__(self, case):
        require_cuda()
        super().__init__(case)
        check_device_memory(8 * (2 * int(np.prod(self.grid.padded_shape)) + self._src.size), "grid.shape",
                            "reduce grid.shape or use run.backend = 'cpu'")
        self._dev = {}
        self._push()
        cuda = _cuda()
        self._dev["buf"] = cuda.to_device(self._host["phi"])  # defined ghosts before the first fill
        self._dev["src"] = cuda.to_device(self._src)

    # ``self.fields`` of the CPU model is a dict {"phi": array}; keep it a dict whose
    # "phi" entry is the resident host copy
    @property
    def fields(self):
        return {"phi": self._host_array("phi")}

    @fields.setter
    def fields(self, value):
        self._set_host_array("phi", value["phi"])

    def load_state_arrays(self, arrays) -> None:
        super().load_state_arrays(arrays)
        self._where = "host"

    def check(self) -> None:
        """NaN/Inf check on the device; only a failing state is copied back (so that the
        CPU model's check names the cell)."""
        if self._where == "device":
            from .pf_cuda import count_bad

            if count_bad(self._dev["phi"]) == 0:
                return
        super().check()

    def _advance(self, nsteps: int) -> None:
        from .grid_cuda import fill_ghosts_device
        from .pf_cuda import allen_cahn_step_device

        g, p, w = self.grid, self.p, self.p.well
        inv_dx2 = 1.0 / g.spacing**2
        has_src = p.source != "none"
        if self._where == "host":
            self._push()
        d = self._dev
        for _ in range(nsteps):
            fill_ghosts_device(d["phi"], g.codes, g.lo, g.hi)
            if has_src:
                self._src[...] = bm7_source(self._xy[0], self._xy[1], self.time, p.kappa, p.bm7_C2)
                d["src"].copy_to_device(self._src)
            allen_cahn_step_device(d["phi"], d["buf"], p.mobility, p.kappa, w.height, w.a, w.b, inv_dx2,
                                   self.dt, d["src"], has_src)
            d["phi"], d["buf"] = d["buf"], d["phi"]
            self._where = "device"
            self.step += 1
            self.time = self.step * self.dt
        fill_ghosts_device(d["phi"], g.codes, g.lo, g.hi)


# --------------------------------------------------------------------------------------


class MartensiteCuda(_Resident, Martensite):
    """:class:`mesosteel.pf.martensite.Martensite` stepping φ, ids and the driving force
    on the device (:func:`mesosteel.gpu.pf_cuda.martensite_step_device`).

    Nucleation stays on the host: a step that places a nucleus pulls the fields, lets the
    CPU model place it, and pushes them back (rare: nuclei are scheduled events).
    ``claims`` counts the cells that joined a plate (the CPU kernel's return value,
    summed over steps).
    """

    _device_fields = ("phi", "ids", "dforce")
    phi = _resident("phi")
    ids = _resident("ids")
    dforce = _resident("dforce")

    def __init__(self, case):
        require_cuda()
        super().__init__(case)
        # phi, ids, dforce and the second buffers of phi and ids (8 bytes each per cell)
        check_device_memory(8 * 5 * int(np.prod(self.grid.padded_shape)), "grid.shape",
                            "reduce grid.shape or use run.backend = 'cpu'")
        cuda = _cuda()
        self._dev = {}
        self._push()
        # second buffers: copies, so that their ghosts (φ 0, ids −1, never written) are set
        self._dev["phi2"] = cuda.to_device(self._host["phi"])
        self._dev["ids2"] = cuda.to_device(self._host["ids"])
        self._dev["w"] = cuda.to_device(np.ascontiguousarray(self.w))
        self._nclaim = cuda.to_device(np.zeros(1, dtype=np.int64))
        # the CPU model's second buffers are not used by this class
        self._phi2 = self._ids2 = None

    def _push_tables(self) -> None:
        cuda = _cuda()
        self._dev["parent"] = cuda.to_device(self.parent)
        self._dev["Q"] = cuda.to_device(self.Q)

    @property
    def claims(self) -> int:
        return int(self._nclaim.copy_to_host()[0])

    def add_plate(self, centre, grain: int, variant: int) -> int:
        pid = super().add_plate(centre, grain, variant)
        self._where = "host"
        return pid

    def load_state_arrays(self, arrays) -> None:
        super().load_state_arrays(arrays)
        self._where = "host"

    def check(self) -> None:
        """φ finite and within [−0.1, 1.1], driving force finite — counted on the device;
        the host tables (Q, plate data: small, written on the host) checked on the host.
        Only a failing state is copied back, for the CPU model's message naming the cell."""
        if self._dev is None or self._where != "device":
            return super().check()
        from .pf_cuda import count_bad

        if count_bad(self._dev["phi"], -0.1, 1.1) or count_bad(self._dev["dforce"]):
            return super().check()
        for name, a in vars(self).items():
            if isinstance(a, np.ndarray) and a.dtype.kind == "f" and not np.isfinite(a).all():
                return super().check()

    def martensite_fraction(self) -> float:
        if self._dev is None or self._where == "host":
            return super().martensite_fraction()
        from .pf_cuda import count_above

        return count_above(self._dev["phi"], 0.5) / self.grid.n_cells

    def advance(self, nsteps: int) -> None:
        from .pf_cuda import martensite_step_device

        pf = self.case.phase_field
        rec = self.case.analysis.record_every
        if self.step == 0 and not self.history["step"]:
            self._record()
        d = self._dev
        for _ in range(nsteps):
            if self.step > 0:
                self._nucleate(self.step)
            if self._where == "host":
                self._push()
            martensite_step_device(d["phi"], d["ids"], d["phi2"], d["ids2"], d["dforce"], d["parent"], d["Q"],
                                   self.n_grains, d["w"], self.stencil, self.a_lap, self.a_well, self.S,
                                   pf.mobility, self.dt, pf.claim_threshold, self._nclaim)
            d["phi"], d["phi2"] = d["phi2"], d["phi"]
            d["ids"], d["ids2"] = d["ids2"], d["ids"]
            self._where = "device"
            self.step += 1
            self.time += self.dt
            if self.step % rec == 0:
                self._record()
