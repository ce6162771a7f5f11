"""The SPH model's state: the particle arrays under the equations' short names, the
derived and work arrays, frames and checkpoints.

:class:`ParticleState` is a part of :class:`~mesosteel.sph.model.SPH` (a mixin: the model
is the object that holds the arrays). The particle arrays themselves live in a
:class:`~mesosteel.sph.particles.Particles` (``model.particles``); ``model.pos`` etc. are
short names for them. Rates and other derived arrays are plain attributes.
"""
from __future__ import annotations

import numpy as np

from ..model import ParticleFrame, load_float_arrays
from . import equations
from . import kernel_args as K
from .particles import VIRTUAL

_BOOKKEEPING = ("pos", "vel", "mass", "u", "kind", "ds")


def _on_root(empty, names=None):
    """A bookkeeping method that reads the whole particle set: on a distributed run it runs
    on rank 0 over the arrays gathered in global-id order (the serial bits; only the
    per-particle ``names`` if given), the other ranks return ``empty()`` (the driver uses
    rank 0's result)."""
    def wrap(method):
        def run(self, *args, **kw):
            if self._dd is None:
                return method(self, *args, **kw)
            with self._dd.global_view(self, *((names,) if names else ())) as root:
                return method(self, *args, **kw) if root else empty()
        run.__name__, run.__doc__ = method.__name__, method.__doc__
        return run
    return wrap


def _alias(field: str, doc: str):
    """Short model attribute for a particle array (``model.pos`` is ``model.particles.position``)."""
    return property(lambda self: getattr(self.particles, field),
                    lambda self, v: setattr(self.particles, field, v), doc=doc)


class ParticleState:
    """The arrays of an SPH model (see the module docstring)."""

    # the particle arrays under short names (the equations' symbols)
    pos = _alias("position", "positions (N, 3) [m]")
    vel = _alias("velocity", "velocities (N, 3) [m/s]")
    mass = _alias("mass", "masses [kg]")
    rho = _alias("density", "densities [kg/m^3]")
    u = _alias("internal_energy", "internal energies [J/kg]")
    p = _alias("pressure", "pressures [Pa]")
    c = _alias("sound_speed", "sound speeds [m/s]")
    T = _alias("temperature", "temperatures [K]")
    s = _alias("entropy", "entropies [J/(kg K)]")
    ftype = _alias("fluid_type", "fluid type (-1 for virtual particles)")
    kind = _alias("kind", "0 fluid, 1 fixed, 2 virtual, 3 rigid")

    def _allocate_derived(self, n: int) -> None:
        """Zeroed derived arrays for ``n`` particles: EOS outputs ``p, c, T, s``, rates
        ``acc, dudt, drhodt, dvx, phimax``, viscous ``grad_v, sigma, phi``, entropy
        ``dsdt, ds`` and the colour gradient ``gradc``."""
        for k in ("p", "c", "T", "s", "dudt", "drhodt", "phimax", "phi", "dsdt", "ds"):
            setattr(self, k, np.zeros(n))
        for k in ("acc", "dvx", "gradc"):
            setattr(self, k, np.zeros((n, 3)))
        self.grad_v = np.zeros((n, 3, 3))
        self.sigma = np.zeros((n, 3, 3))

    def _slots(self, n: int) -> tuple[K.Slots, np.ndarray]:
        """Work arrays in slot (cell) order, reused every evaluation: the
        :class:`~.kernel_args.Slots` and the continuity velocity (XSPH) [m/s]."""
        w = getattr(self, "_slot_arrays", None)
        if w is None or w[0].rho.shape[0] != n:
            e = np.empty
            w = (K.Slots(vel=e((n, 3)), mass=e(n), rho=e(n), p_r2=e(n), c=e(n), T=e(n),
                                 ftype=e(n, np.int64), kind=e(n, np.int8)), e((n, 3)))
            self._slot_arrays = w
        return w

    def _pair_buffer(self, rows: int) -> np.ndarray:
        """The chunk buffers of the pair-once :func:`~.kernel_args.rates` (at least ``rows``
        rows), reused and grown by a quarter when too small."""
        b = getattr(self, "_pair_rows", None)
        if b is None or b.shape[0] < rows:
            b = np.empty((rows + rows // 4 + 64, equations.NBUF))
            self._pair_rows = b
        return b

    def _verlet_work(self, n: int):
        """Work arrays of the Verlet step (half-step and predicted states), reused."""
        w = getattr(self, "_verlet_arrays", None)
        if w is None or w["uh"].shape[0] != n:
            w = {k: np.empty((n, 3)) for k in ("vh", "vp")}
            w.update({k: np.empty(n) for k in ("uh", "rh", "up", "rp")})
            self._verlet_arrays = w
        return w

    @_on_root(lambda: None)
    def frame(self) -> ParticleFrame:
        d = self.dim
        ft = np.where(self.kind == VIRTUAL, -1, self.ftype).astype(np.int64)
        return ParticleFrame(
            positions=self.pos[:, :d].copy(),
            attributes={
                "mass": self.mass.copy(), "density": self.rho.copy(), "pressure": self.p.copy(),
                "velocity": self.vel[:, :d].copy(), "internal_energy": self.u.copy(),
                "temperature": self.T.copy(), "entropy": self.s.copy(), "fluid_type": ft,
                "kind": self.kind.astype(np.int32),  # particles.PARTICLE_KINDS: 0 fluid, 1 fixed, 2 virtual, 3 rigid
                **({"body": self.bodies.bid[: self.pos.shape[0]].copy()} if self.has_bodies else {}),
            },
            length_unit="m",
            units={"mass": "kg", "density": "kg/m^3", "pressure": "Pa", "velocity": "m/s",
                   "internal_energy": "J/kg", "temperature": "K", "entropy": "J/(kg K)", "fluid_type": "1",
                   "kind": "1", "body": "1"},
        )

    #: the columns of the record's ``bodies`` series (one row per body and record step)
    _BODY_COLS = ("step", "time_s", "body", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "omega_z_rad_s",
                  "fx_fluid_N", "fy_fluid_N", "fz_fluid_N")
    _STATE = ("pos", "vel", "u", "rho", "mass", "acc", "dudt", "drhodt", "dvx", "phimax", "p", "c", "T", "s",
              "phi", "dsdt", "ds")

    @_on_root(dict)
    def state_arrays(self) -> dict[str, np.ndarray]:
        out = {k: getattr(self, k).copy() for k in self._STATE}
        out["bubble_scalars"] = np.array([np.nan if self._perimeter0 is None else self._perimeter0])
        out["scalars"] = np.array([self.dt, float(self.stopped), float(self.n_reflections), float(self.n_capped)])
        out["kind"] = self.kind.astype(np.int64)
        out.update(self.bodies.state_arrays())
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        if self._dd is not None:  # every rank reads the whole set, then keeps its own particles
            self._dd.undistribute(self)
            self._load_state_arrays(arrays)
            self._dd.distribute(self)
        else:
            self._load_state_arrays(arrays)

    def _load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        load_float_arrays(self, arrays, self._STATE)
        if "bubble_scalars" in arrays:
            p0 = float(np.asarray(arrays["bubble_scalars"])[0])
            self._perimeter0 = None if np.isnan(p0) else p0
        sc = np.asarray(arrays["scalars"])
        self.dt, self.stopped, self.n_reflections = float(sc[0]), bool(sc[1]), int(sc[2])
        self.n_capped = int(sc[3]) if sc.size > 3 else 0
        if "kind" in arrays:
            self.kind[:] = np.asarray(arrays["kind"]).astype(np.int8)
        if "body.X" in arrays:
            self.bodies.load_state_arrays(arrays)
