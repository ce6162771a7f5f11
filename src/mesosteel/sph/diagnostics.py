"""Diagnostics of an SPH model: energies, momentum, the surge front, bubble statistics,
entropy produced, the recorded series, range checks, ``diagnostics()``, ``summary()``
and ``tables()``.

:class:`Diagnostics` is a part of :class:`~mesosteel.sph.model.SPH` (a mixin). On a
distributed run the methods that read the whole particle set run on rank 0 over the
gathered arrays (:func:`~.state._on_root`).
"""
from __future__ import annotations

import numpy as np

from . import kernel_args as K
from .bodies import RIGID
from .particles import FIXED, FLUID, VIRTUAL
from .state import _BOOKKEEPING, _on_root


class Diagnostics:
    """The bookkeeping of an SPH model (see the module docstring)."""

    def energies(self) -> dict[str, float]:
        """Kinetic Σ m v²/2, internal Σ m U, potential −Σ m g·x and their total [J]
        (per unit length/area in 1D/2D), over fluid and fixed particles; rigid bodies count
        with their own mass and inertia (½MV² + ½ω·Iω, −M g·X), their particles with U."""
        real = self.kind != VIRTUAL
        loose = (self.kind != VIRTUAL) & (self.kind != RIGID)
        m = self.mass[loose]
        ke = 0.5 * float((m * (self.vel[loose] ** 2).sum(1)).sum()) + self.bodies.kinetic_energy()
        ie = float((self.mass[real] * self.u[real]).sum())
        pe = -float((m * (self.pos[loose] @ self.gravity)).sum()) + self.bodies.potential_energy() + 0.0
        return {"kinetic_J": ke, "internal_J": ie, "potential_J": pe, "total_J": ke + ie + pe}

    def front_position(self) -> float:
        """Largest x of the fluid particles [m] (the surge front of a dam break)."""
        fluid = self.kind == FLUID
        return float(self.pos[fluid, 0].max()) if fluid.any() else float("nan")

    def momentum(self) -> np.ndarray:
        """Σ m v over fluid and fixed particles + Σ M V over the rigid bodies [kg m/s]."""
        loose = (self.kind != VIRTUAL) & (self.kind != RIGID)
        return ((self.mass[loose, None] * self.vel[loose]).sum(0) + self.bodies.momentum())[: self.dim]

    def bubble_stats(self) -> dict[str, float]:
        """Benchmark quantities of Hysing et al. (2009) for the ``report.bubble_fluid``
        particles, with particle volumes V = m/ρ: area A = Σ V, centroid Σ V x / A [m],
        rise velocity Σ V v_y / A [m/s] and circularity 2√(πA)/P, the perimeter of the
        circle of equal area over the perimeter P = Σ_i V_i |∇c_i| (the integral of the
        colour gradient over all fluid particles). The SPH estimate of P carries the lattice
        error of the kernel gradient (a few %), so the circularity is divided by its value
        at t = 0, when the bubble is a circle (circularity 1 by construction)."""
        b = (self.kind == FLUID) & (self.ftype == self.bubble_type)
        vol = self.mass / self.rho
        area = float(vol[b].sum())
        up = self.dim - 1
        xc = float((vol[b] * self.pos[b, 0]).sum() / area)
        yc = float((vol[b] * self.pos[b, up]).sum() / area)
        vy = float((vol[b] * self.vel[b, up]).sum() / area)
        gradc = np.zeros((self.pos.shape[0], 3))
        K.colour_gradient(self._pairs(), self.smoothing, self.pos, self.mass, self.rho, self.ftype_eos, self.kind,
                          self.bubble_type, gradc)
        fl = self.kind == FLUID
        per = float((vol[fl] * np.sqrt((gradc[fl] ** 2).sum(1))).sum())
        raw = 2.0 * np.sqrt(np.pi * area) / per if per > 0 else float("nan")
        if self._perimeter0 is None:
            self._perimeter0 = raw
        return {"area_m2": area, "x_m": xc, "y_m": yc, "rise_velocity_m_s": vy,
                "circularity": raw / self._perimeter0, "circularity_raw": raw}

    @_on_root(lambda: None, ("pos", "vel", "mass", "rho", "u", "p", "kind", "ftype", "ftype_eos"))
    def _record(self):
        if self.probes is not None:
            self.probes.sample(self.step, self.time, self.pos, self.mass, self.rho, self.p, self.kind)
        if self.bubble_type >= 0:
            b = self.bubble_stats()
            self.record.add("bubble", (self.step, self.time, b["x_m"], b["y_m"], b["rise_velocity_m_s"],
                                       b["circularity"], b["area_m2"]))
        b = self.bodies
        for k in range(b.n):
            self.record.add("bodies", (self.step, self.time, k, *b.X[k], *b.V[k], b.W[k, 2], *b.F_fluid[k]))
        e = self.energies()
        self.record.add("series", (self.step, self.time, self.front_position(), e["kinetic_J"], e["internal_J"],
                                   e["potential_J"], e["total_J"]))

    def entropy_produced(self) -> float:
        """Σ m_i ΔS_i [J/K] (per unit length/area in 1D/2D): the entropy produced since the
        start by viscous dissipation and heat conduction, Eq. 4.12 integrated in time."""
        real = self.kind != VIRTUAL
        return float((self.mass[real] * self.ds[real]).sum())

    def check(self) -> None:
        """Positions, velocities, internal energies and densities must be finite and the
        densities positive (entropy may be −inf where P = 0, which is not an error)."""
        from ..errors import ModelRangeError

        real = self.kind != VIRTUAL
        b = self.bodies
        if b.n and not (np.isfinite(b.X).all() and np.isfinite(b.V).all() and np.isfinite(b.W).all()):
            k = int(np.argmax(~(np.isfinite(b.X).all(1) & np.isfinite(b.V).all(1) & np.isfinite(b.W).all(1))))
            raise ModelRangeError("body velocity", (k,), self.step, what="is not finite (rigid body)")
        found = []  # the first bad particle of each check: (check, particle, value, field, what)
        for k, (name, arr) in enumerate((("position", self.pos), ("velocity", self.vel),
                                         ("internal_energy", self.u), ("density", self.rho))):
            a = arr if arr.ndim == 1 else arr.max(axis=1) + arr.min(axis=1)
            bad = ~np.isfinite(a) & real
            if bad.any():
                i = int(np.argmax(bad))
                found.append((k, self._global_id(i), float(a[i]), name, ""))
        bad = (self.rho <= 0) & real
        if bad.any():
            i = int(np.argmax(bad))
            found.append((4, self._global_id(i), float(self.rho[i]), "density", "is not positive"))
        if self._dd is not None:
            self._dd.check(self, found)  # the lowest check and id over the ranks, raised on every rank
        elif found:
            _, i, value, name, what = found[0]
            raise ModelRangeError(name, (i,), self.step, value=value, **({"what": what} if what else {}))

    def _global_id(self, i: int) -> int:
        """The serial index of local particle ``i``."""
        return int(self.gid[i]) if self._dd is not None else int(i)

    @_on_root(dict, _BOOKKEEPING)
    def diagnostics(self) -> dict[str, float]:
        e = self.energies()
        out = dict(e)
        out["dt_s"] = float(self.dt)
        out["max_speed_m_s"] = float(np.sqrt((self.vel**2).sum(1)).max())
        if self.entropy_on:
            out["entropy_produced_J_K"] = self.entropy_produced()
        if (self.kind == FLUID).any():
            out["front_m"] = self.front_position()
        return out

    def summary(self) -> dict:
        dd = self._dd.stats(self) if self._dd is not None else None  # collective
        out = self._summary()
        if dd is not None and out:
            out["decomposition"] = dd
        return out

    @_on_root(dict, _BOOKKEEPING)
    def _summary(self) -> dict:
        e = self.energies()
        real = self.kind != VIRTUAL
        out = {
            "particles": int(real.sum()),
            "fluid_particles": int((self.kind == FLUID).sum()),
            "fixed_particles": int((self.kind == FIXED).sum()),
            "virtual_particles": int((~real).sum()),
            "time_s": float(self.time),
            "steps": int(self.step),
            "kernel": self.kernel.name,
            "h_m": self.h,
            "mass_kg": float(self.mass[real].sum()),
            "energy": e,
            "energy_drift_rel": (e["total_J"] - self.energy0["total_J"]) / max(abs(self.energy0["total_J"]), 1e-300),
            "reflections": int(self.n_reflections),
        }
        if self.entropy_on:
            out["entropy_produced_J_K"] = self.entropy_produced()
        if self.bubble_type >= 0 and self.record.n_rows("bubble"):
            bs = self.record.array("bubble")
            kv = int(np.argmax(bs[:, 4]))
            kc = int(np.argmin(bs[:, 5]))
            pick = np.unique(np.linspace(0, len(bs) - 1, min(len(bs), 31)).astype(int))
            out["bubble"] = {
                "final_centroid_y_m": float(bs[-1, 3]),
                "max_rise_velocity_m_s": float(bs[kv, 4]), "t_max_rise_velocity_s": float(bs[kv, 1]),
                "min_circularity": float(bs[kc, 5]), "t_min_circularity_s": float(bs[kc, 1]),
                "area_change_rel": float(bs[-1, 6] / bs[0, 6] - 1.0),
                "t_s": [float(bs[i, 1]) for i in pick],
                "centroid_y_m": [float(bs[i, 3]) for i in pick],
                "rise_velocity_m_s": [float(bs[i, 4]) for i in pick],
                "circularity": [float(bs[i, 5]) for i in pick],
            }
        if self.case.sph.max_speed_m_s is not None:
            out["speed_caps"] = int(self.n_capped)
        b = self.bodies
        if b.n:
            out["bodies"] = {
                name: {"mass_kg": float(b.M[k]), "centre_m": [float(x) for x in b.X[k, : self.dim]],
                       "velocity_m_s": [float(x) for x in b.V[k, : self.dim]],
                       "angular_velocity_rad_s": float(b.W[k, 2]) if self.dim == 2 else [float(x) for x in b.W[k]],
                       "fluid_force_N": [float(x) for x in b.F_fluid[k, : self.dim]]}
                for k, name in enumerate(b.names)}
            out["contacts"] = int(b.n_touch)
            out["collisions"] = int(b.collisions)
        if self.probes is not None:
            out["probes"] = self.probes.summary()
        g = float(np.linalg.norm(self.gravity))
        if g > 0:
            out["gravity"] = g
        rep = self.case.report
        if rep.column_width_m is not None and g > 0:
            a = rep.column_width_m
            x0 = rep.front_wall_m if rep.front_wall_m is not None else float(self.lo[0])
            ser = self.record.array("series")
            pick = np.unique(np.linspace(0, len(ser) - 1, min(len(ser), 25)).astype(int))
            out["surge_front"] = {
                "column_width_m": a,
                "t_s": [float(ser[i, 1]) for i in pick],
                "x_m": [float(ser[i, 2]) for i in pick],
                "T": [float(ser[i, 1] * np.sqrt(2 * g / a)) for i in pick],
                "Z": [float((ser[i, 2] - x0) / a) for i in pick],
            }
        return out

    @_on_root(dict)
    def tables(self) -> dict[str, dict[str, np.ndarray]]:
        return {name: self.record.table(name) for name in ("series", "bubble", "bodies", "probes")
                if name in self.record and (name != "bodies" or self.bodies.n)}
