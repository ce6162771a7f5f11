"""CUDA variants of the phase-field models: the same model, its fields on the device.

:class:`AllenCahnCuda`, :class:`CahnHilliardCuda`, :class:`MartensiteCuda` and
:class:`BainiteCuda` subclass the CPU models and replace only the time loop. Everything
else (case schema, initial state, nucleation, stability limit, diagnostics, frames,
checkpoints) is the CPU model's code working on host copies. They run on one rank (``distributed = False``).

Residency protocol
------------------
Each name in ``_device_fields`` has a host and a device copy. ``_stale`` holds the names
whose host copy is older than the device's (the kernels ran); ``_dirty`` says the host
copies are newer (the host wrote them: push before the next step). The host fields are
properties: reading one pulls *that* field from the device when it is stale, so the
driver's ``frame()``, ``state_arrays()``, ``check()`` and ``diagnostics()`` copy back
exactly the fields they read, when they are called (at output, checkpoint and check
steps), and never in between. The methods of the CPU models that *write* the host fields
(``add_plate``/``add_subunit``, ``load_state_arrays``) are followed by ``_where = "host"``,
which first pulls the fields still stale (so that no stale host copy is pushed) and marks
the host current. ``_where`` sums the state up: ``"host"`` (dirty), ``"device"`` (some
host copy stale) or ``"both"``. The small tables named in ``_tables`` (plate parents,
driving-force matrices, ...) are host data pushed with the fields.
"""
from __future__ import annotations

import contextlib

import numpy as np

from ..pf.allen_cahn import AllenCahn
from ..pf.bainite import Bainite
from ..pf.cahn_hilliard import CahnHilliard
from ..pf.grid import Grid
from ..pf.martensite import Martensite
from ..pf.verification import bm7_source
from .device import check_device_memory, require_cuda


def _cuda():
    from numba import cuda

    return cuda


class _Resident:
    """Bookkeeping of host/device copies for the names in ``_device_fields``."""

    _device_fields: tuple[str, ...] = ()
    _tables: tuple[str, ...] = ()
    _dev: dict | None = None
    _stale: frozenset = frozenset()
    _dirty = True

    @property
    def _where(self) -> str:
        if self._dirty:
            return "host"
        return "device" if self._stale else "both"

    @_where.setter
    def _where(self, value: str) -> None:
        if value == "host":
            self._pull()
            self._dirty = True
        elif value == "device":
            self._stale = frozenset(self._device_fields)
            self._dirty = False
        else:
            raise ValueError(value)

    def _init_device(self, per_cell: int, extra_bytes: int = 0, **arrays) -> None:
        """Check that ``per_cell`` bytes per padded cell plus ``extra_bytes`` fit on the GPU,
        push the fields and tables, and put ``arrays`` (host arrays: second buffers,
        constants) on the device."""
        check_device_memory(per_cell * int(np.prod(self.grid.padded_shape)) + extra_bytes, "grid.shape",
                            "reduce grid.shape or use run.backend = 'cpu'")
        cuda = _cuda()
        self._dev = {}
        self._push()
        for name, a in arrays.items():
            self._dev[name] = cuda.to_device(np.ascontiguousarray(a))

    def load_state_arrays(self, arrays) -> None:
        """The CPU model's restore writes the host copies: push them before the next step."""
        super().load_state_arrays(arrays)
        self._where = "host"

    def _host_array(self, name):
        if self._dev is not None and name in self._stale:
            self._pull((name,))
        return self._host[name]

    def _set_host_array(self, name, value):
        if not hasattr(self, "_host"):
            self._host = {}
        self._host[name] = value
        self._stale = self._stale - {name}
        self._where = "host"

    def _push(self) -> None:
        cuda = _cuda()
        for name in self._device_fields + self._tables:
            h = np.ascontiguousarray(self._host[name] if name in self._device_fields else getattr(self, name))
            if self._dev.get(name) is None or self._dev[name].shape != h.shape:
                self._dev[name] = cuda.to_device(h)
            else:
                self._dev[name].copy_to_device(h)
        self._stale = frozenset()
        self._dirty = False

    def _pull(self, names=None) -> None:
        for name in tuple(self._stale if names is None else names):
            self._dev[name].copy_to_host(self._host[name])
        self._stale = self._stale - set(self._stale if names is None else names)

    def _swap(self, *pairs) -> None:
        """Exchange the device buffers of each (name, second buffer) pair after a step."""
        d = self._dev
        for a, b in pairs:
            d[a], d[b] = d[b], d[a]

    def _check_on_device(self, ranges: dict) -> bool:
        """True if every field of ``ranges`` (name → (lo, hi)) is finite and within range,
        counted on the device, and every float array held by the model on the host (the
        tables) is finite; False means: copy back and let the CPU check name the cell."""
        from .pf_cuda import count_bad

        for name, (lo, hi) in ranges.items():
            if count_bad(self._dev[name], lo, hi):
                return False
        return all(np.isfinite(a).all() for a in vars(self).values()
                   if isinstance(a, np.ndarray) and a.dtype.kind == "f")


def _resident(name):
    return property(lambda self: self._host_array(name), lambda self, v: self._set_host_array(name, v))


# --------------------------------------------------------------------------------------


class _GridFields(_Resident):
    """A :class:`mesosteel.pf.base.GridModel` whose ``self.fields`` (name → padded array)
    are the resident fields: a dict of the host copies, pulled when read."""

    distributed = False

    @property
    def fields(self):
        return {n: self._host_array(n) for n in self._device_fields}

    @fields.setter
    def fields(self, value):
        for n in self._device_fields:
            self._set_host_array(n, value[n])

    @contextlib.contextmanager
    def stepping(self):
        """A batch of device steps: the host copy pushed first if it is newer, the ghosts
        of ``stepped_fields`` filled on the device after."""
        from .grid_cuda import fill_ghosts_device

        if self._dirty:
            self._push()
        yield
        g = self.grid
        for n in self.stepped_fields:
            fill_ghosts_device(self._dev[n], g.codes, g.lo, g.hi)

    def check(self) -> None:
        """NaN/Inf check on the device; only a failing state is copied back (so that the
        CPU model's check names the cell)."""
        if self._dev is None or self._dirty or not self._check_on_device(
                {n: (-np.inf, np.inf) for n in self._device_fields}):
            super().check()


class AllenCahnCuda(_GridFields, AllenCahn):
    """:class:`mesosteel.pf.allen_cahn.AllenCahn` stepping ``phi`` on the device.

    With ``allen_cahn.source = "pfhub_bm7"`` the source term is evaluated on the host and
    copied to the device every step (a verification case; the copy dominates there).
    """

    _device_fields = ("phi",)

    def __init__(self, case):
        require_cuda()
        super().__init__(case)
        # the second buffer is a copy: defined ghosts before the first fill
        self._init_device(8 * 2, self._src.nbytes, buf=self._host["phi"], src=self._src)
        self._buf = None  # the CPU model's second buffer is not used

    def take_step(self, dt: float) -> None:
        from .grid_cuda import fill_ghosts_device
        from .pf_cuda import allen_cahn_step_device

        g, p, w = self.grid, self.p, self.p.well
        inv_dx2 = 1.0 / g.spacing**2
        has_src = p.source != "none"
        d = self._dev
        fill_ghosts_device(d["phi"], g.codes, g.lo, g.hi)
        if has_src:
            self._src[...] = bm7_source(self._xy[0], self._xy[1], self.time, p.kappa, p.bm7_C2)
            d["src"].copy_to_device(self._src)
        allen_cahn_step_device(d["phi"], d["buf"], p.mobility, p.kappa, w.height, w.a, w.b, inv_dx2,
                               dt, d["src"], has_src)
        self._swap(("phi", "buf"))
        self._where = "device"


class CahnHilliardCuda(_GridFields, CahnHilliard):
    """:class:`mesosteel.pf.cahn_hilliard.CahnHilliard` stepping ``c`` and ``mu`` on the
    device (:func:`mesosteel.gpu.pf_cuda.cahn_hilliard_mu_device`, ``..._update_device``);
    the free energy and the mass at output are the CPU model's, on the host copy."""

    _device_fields = ("c", "mu")

    def __init__(self, case):
        require_cuda()
        super().__init__(case)
        self._init_device(8 * 2)

    def take_step(self, dt: float) -> None:
        from .grid_cuda import fill_ghosts_device
        from .pf_cuda import cahn_hilliard_mu_device, cahn_hilliard_update_device

        g, p, w = self.grid, self.p, self.p.well
        inv_dx2 = 1.0 / g.spacing**2
        d = self._dev
        fill_ghosts_device(d["c"], g.codes, g.lo, g.hi)
        cahn_hilliard_mu_device(d["c"], d["mu"], p.kappa, w.height, w.a, w.b, inv_dx2)
        fill_ghosts_device(d["mu"], g.codes, g.lo, g.hi)
        cahn_hilliard_update_device(d["c"], d["mu"], p.mobility, inv_dx2, dt)
        self._where = "device"


# --------------------------------------------------------------------------------------


class _PlateSteps(_Resident):
    """The step of the plate models (martensite, bainite) on the device.

    The hooks of :class:`~mesosteel.clock.Clock.run` as the CPU models have them: record
    at step 0 (:meth:`stepping`); per step (:meth:`take_step`) host nucleation (which may
    pull fields and mark the host current), push if the host is current, the device step
    (:meth:`_device_step`); after the clock has advanced (:meth:`stepped`) the per-step
    host work (:meth:`_after_step`) and a record every ``analysis.record_every`` steps. The
    simulator tests compare every model with its CPU twin step for step, which catches a
    change of the CPU step that this one misses.
    """

    distributed = False

    def _init_device(self, per_cell: int, extra_bytes: int = 0, **arrays) -> None:
        super()._init_device(per_cell, extra_bytes, **arrays)
        self._nclaim = _cuda().to_device(np.zeros(1, dtype=np.int64))

    @property
    def claims(self) -> int:
        """Cells that joined a plate so far (the CPU kernels' return value, summed)."""
        return int(self._nclaim.copy_to_host()[0])

    @contextlib.contextmanager
    def stepping(self):
        if self.step == 0 and not self.record.n_rows(self._SERIES):
            self._record()
        yield

    def take_step(self, dt: float) -> None:
        if self.step > 0:
            self._nucleate(self.step)
        if self._dirty:
            self._push()
        self._device_step()
        self._where = "device"

    def stepped(self) -> None:
        self._after_step()
        if self.step % self.case.analysis.record_every == 0:
            self._record()

    def _device_step(self) -> None:
        raise NotImplementedError

    def _after_step(self) -> None:
        pass


class MartensiteCuda(_PlateSteps, Martensite):
    """:class:`mesosteel.pf.martensite.Martensite` stepping φ, ids and the driving force
    on the device (:func:`mesosteel.gpu.pf_cuda.martensite_step_device`).

    Nucleation stays on the host: a step that places a nucleus pulls the fields, lets the
    CPU model place it, and pushes them back (rare: nuclei are scheduled events).
    ``claims`` counts the cells that joined a plate (the CPU kernel's return value,
    summed over steps).
    """

    _device_fields = ("phi", "ids", "dforce")
    _tables = ("parent", "Q")
    phi = _resident("phi")
    ids = _resident("ids")
    dforce = _resident("dforce")

    def __init__(self, case):
        require_cuda()
        super().__init__(case)
        # phi, ids, dforce and the second buffers of phi and ids (8 bytes each per cell);
        # the second buffers are copies, so that their ghosts (φ 0, ids −1, never written) are set
        self._init_device(8 * 5, phi2=self._host["phi"], ids2=self._host["ids"], w=self.w)
        self._phi2 = self._ids2 = None  # the CPU model's second buffers are not used

    def add_plate(self, centre, grain: int, variant: int) -> int:
        pid = super().add_plate(centre, grain, variant)
        self._where = "host"
        return pid

    def check(self) -> None:
        """φ finite and within [−0.1, 1.1], driving force finite — counted on the device;
        the host tables (Q, plate data: small, written on the host) checked on the host.
        Only a failing state is copied back, for the CPU model's message naming the cell."""
        if self._dev is None or self._dirty or not self._check_on_device(
                {"phi": (-0.1, 1.1), "dforce": (-np.inf, np.inf)}):
            super().check()

    def martensite_fraction(self) -> float:
        if self._dev is None or "phi" not in self._stale:
            return super().martensite_fraction()
        from .pf_cuda import count_above

        return count_above(self._dev["phi"], 0.5) / self.grid.n_cells

    def _device_step(self) -> None:
        from .pf_cuda import martensite_step_device

        pf, d = self.case.phase_field, self._dev
        martensite_step_device(d["phi"], d["ids"], d["phi2"], d["ids2"], d["dforce"], d["parent"], d["Q"],
                               self.n_grains, d["w"], self.stencil, self.a_lap, self.a_well, self.S,
                               pf.mobility, self.dt, pf.claim_threshold, self._nclaim)
        self._swap(("phi", "phi2"), ("ids", "ids2"))


# --------------------------------------------------------------------------------------


class BainiteCuda(_PlateSteps, Bainite):
    """:class:`mesosteel.pf.bainite.Bainite` with φ, ids, carbon and the driving force on
    the device (:mod:`mesosteel.gpu.bainite_cuda`; the CALPHAD potentials evaluated on the
    device, :mod:`mesosteel.gpu.twin`).

    On the host, as in the CPU model: nucleation at grain boundaries and autocatalysis
    (they pull the fields they read: ids, φ, c; an accepted sub-unit marks the host
    current, pushed before the next step) and the sub-unit life cycle, which needs per
    step only the boundary-contact flags (``hit``, one int64 per id, copied back) and
    every 50 steps the volume of each sub-unit (counted on the device); a sub-unit that
    stops releases its untransformed cells on the device. The records every
    ``analysis.record_every`` steps (fractions, mean compositions, total carbon) copy φ
    and c back.
    """

    _device_fields = ("phi", "ids", "c", "dforce")
    _tables = ("parent", "Q", "P", "active", "hit", "centre_ids")
    phi = _resident("phi")
    ids = _resident("ids")
    c = _resident("c")
    dforce = _resident("dforce")

    def __init__(self, case):
        require_cuda()
        super().__init__(case)
        # φ, ids, c, dforce, their second buffers (not dforce), μ, M and base ids; second
        # buffers are copies (ghosts set), μ and M start at 0 as on the CPU
        zero = self.grid.zeros()
        self._init_device(8 * 10, phi2=self._host["phi"], ids2=self._host["ids"], c2=self._host["c"], mu=zero,
                          mob=zero, w=self.w, base_ids=self.base_ids, Qa=self.Qa, Pa=self.db.bcc,
                          Qg=self.Qg, Pg=self.db.fcc)
        # the ghost conditions of μ and M (carbon.boundary), from the case
        self._carbon_bc = Grid(case.grid.shape, self.dx, case.carbon.boundary)
        self._phi2 = self._ids2 = self._c2 = self._mu = self._mob = None  # on the device only

    def add_subunit(self, centre, grain: int, variant: int, sheaf: int | None = None) -> int:
        pid = super().add_subunit(centre, grain, variant, sheaf)
        self._where = "host"
        return pid

    def load_state_arrays(self, arrays) -> None:
        super().load_state_arrays(arrays)
        if self._dev is not None:
            self._dev["base_ids"].copy_to_device(np.ascontiguousarray(self.base_ids))

    def check(self) -> None:
        """φ within [−0.1, 1.1], c within [−1e-6, 1], all finite — counted on the device;
        the host tables checked on the host; a failing state is copied back for the CPU
        model's message."""
        if self._dev is None or self._dirty or not self._check_on_device(
                {"phi": (-0.1, 1.1), "c": (-1e-6, 1.0), "dforce": (-np.inf, np.inf)}):
            super().check()

    def _device_step(self) -> None:
        from .bainite_cuda import bainite_phi_step_device, carbon_potential_device, carbon_update_device
        from .grid_cuda import fill_ghosts_device

        pf, cb, d, g = self.case.phase_field, self.case.carbon, self._dev, self._carbon_bc
        bainite_phi_step_device(d["phi"], d["ids"], d["c"], d["phi2"], d["ids2"], d["dforce"], d["parent"], d["Q"],
                                d["P"], d["active"], d["hit"], d["centre_ids"],
                                self.case.subunits.boundary_clearance_cells**2, self.n_grains, d["w"], self.a_lap,
                                self.a_well, self.S, pf.mobility, self.dt, pf.claim_threshold, d["Qa"], d["Pa"],
                                d["Qg"], d["Pg"], self.vm, self.E, self.xlo, self.xhi, self._nclaim)
        # carbon with the φ of the start of the step (explicit Euler for both)
        carbon_potential_device(d["phi"], d["c"], d["mu"], d["mob"], d["Qa"], d["Pa"], d["Qg"], d["Pg"],
                                1 if cb.mobility == "constant" else 0, float(cb.constant_mobility or 0.0),
                                self.D_a, self.D_g, self.RT, self.xlo, self.xhi, self.fast_mu)
        fill_ghosts_device(d["mu"], g.codes, g.lo, g.hi)
        fill_ghosts_device(d["mob"], g.codes, g.lo, g.hi)
        carbon_update_device(d["c"], d["mu"], d["mob"], d["c2"], self.dt / self.dx**2)
        self._swap(("phi", "phi2"), ("ids", "ids2"), ("c", "c2"))

    def _after_step(self) -> None:
        """The sub-unit life cycle of :meth:`Bainite.stepped` (stop after
        ``subunits.lifetime_steps``, at a grain boundary, or a dissolved nucleus after 50
        steps; release of the stopped sub-units' untransformed cells)."""
        n = self.n_plates
        if not n:
            return
        from .bainite_cuda import plate_volumes_device, release_device

        sub, d = self.case.subunits, self._dev
        first = self.n_grains + 1
        d["hit"].copy_to_host(self.hit)
        act = self.active[first:first + n]
        age = self.step - self.plate_step[:n]
        stop = (act == 1) & ((age >= sub.lifetime_steps) |
                             ((self.hit[first:first + n] == 1) if sub.stop_at_boundary else False))
        if self.step % 50 == 0:
            vol = plate_volumes_device(d["phi"], d["ids"], first, n)
            stop |= (act == 1) & (age >= 50) & (vol == 0)
        if stop.any():
            act[stop] = 0
            self.plate_stop[:n][stop] = self.step
            flags = np.zeros(self.active.shape[0], dtype=np.int64)
            flags[first + np.flatnonzero(stop)] = 1
            release_device(d["phi"], d["ids"], d["base_ids"], _cuda().to_device(flags))
            d["active"].copy_to_device(self.active)
            self._boundary_list = None  # released cells may return to id 0 (boundary list rescanned)
