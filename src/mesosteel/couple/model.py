"""Solidification in a flowing melt: the Karma–Rappel phase field on a grid coupled with an
SPH liquid (thesis ch. 5), ``model = "solidification_flow"``.

Each exchange (every ``coupling.exchange_every`` phase-field steps):

1. the velocity of the liquid particles is interpolated onto the grid (normalised SPH
   interpolation, :class:`~mesosteel.couple.transfer.Transfer`) and advects U in the liquid,
   (1 − φ)/2 v·∇U (:mod:`mesosteel.pf.solidification`);
2. the phase field advances; the SPH liquid advances to the same time (its own adaptive
   steps, the last one shortened);
3. particles where the interpolated φ exceeds ``coupling.freeze_phi`` are frozen into the
   solid: they become fixed particles (zero velocity) that the liquid sees as a no-slip
   obstacle; frozen particles whose φ falls below it again (remelting) are released.

The heat equation (latent heat included) is solved on the grid; particles carry the grid's
U interpolated to them in the outputs (attribute ``U``).

Units: the whole case is in the phase field's grid units (lengths in W0, times in τ0, as
in PFHub BM3); the SPH keys named ``_m``, ``_s``, ``_Pa`` ... are read in those units (the
SPH equations are unit-free). The SPH box must coincide with the grid's box.
Not yet: floating (rigid, moving) crystals, solute, 3D.
"""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, ValidationError, create_model, model_validator

from ..config import CaseBase, RunConfig, StrictModel, format_validation_error
from ..errors import CaseError, ModelRangeError
from ..model import Model, ParticleFrame
from ..pf.grid import GridConfig
from ..pf.solidification import SeedConfig, Solidification, SolidificationCase, SolidificationParams, WallConfig
from ..sph.kernels import KERNELS
from ..sph.model import SPH, SPHConfig
from ..sph.bodies import RIGID, faxen_settling_velocity
from ..sph.particles import FIXED, FLUID
from . import floating
from .transfer import Transfer


class PhaseFieldPart(StrictModel):
    """``[pf.*]``: the grid and the solidification model (as in ``model = "solidification"``)."""

    grid: GridConfig
    solidification: SolidificationParams = Field(default_factory=SolidificationParams)
    seed: SeedConfig = Field(default_factory=SeedConfig)
    seeds: list[SeedConfig] = Field(default_factory=list, description="further seeds ([[pf.seeds]])")
    wall: WallConfig | None = Field(None, description="fixed U on the faces of one axis (a cooled wall)")


#: ``[flow.*]``: the SPH liquid, every section of ``model = "sph"`` but the case keys
#: (read in grid units); built from :class:`~mesosteel.sph.model.SPHConfig` so the two never drift
FlowPart = create_model(
    "FlowPart", __base__=StrictModel,
    **{k: (f.annotation, f) for k, f in SPHConfig.model_fields.items() if k not in CaseBase.model_fields})


class CouplingConfig(StrictModel):
    """``[coupling]``: how the grid and the particles exchange."""

    exchange_every: int = Field(5, ge=1, description="phase-field steps between exchanges")
    h: float | None = Field(None, gt=0, description="smoothing length of the transfers [grid length]; "
                            "default flow.sph.h_m")
    kernel: str = Field("wendland_c2", description="kernel of the transfers")
    freeze_phi: float = Field(0.0, ge=-1, lt=1, description="particles where φ > this are frozen into the solid")
    max_speed: float = Field(description="bound on the liquid speed [grid length / grid time]: sets the phase "
                             "field's advection time-step limit; the run stops if the liquid exceeds it")
    solids: Literal["floating", "fixed"] = Field(
        "floating", description="floating: each connected solid region not touching a closed grid edge is a rigid "
        "body that the liquid moves (its φ moves with it); fixed: every solid is held in place (a pinned seed)")
    solid_density: float | None = Field(
        None, gt=0, description="density of the floating crystals [grid mass / grid length^2; the liquid's "
        "densities are in the same units]; needed with solids = \"floating\"")

    @model_validator(mode="after")
    def _kernel(self):
        if self.kernel not in KERNELS:
            raise ValueError(f"coupling.kernel: unknown kernel; expected one of {sorted(KERNELS)}")
        if self.solids == "floating" and self.solid_density is None:
            raise ValueError("coupling.solid_density is missing: floating crystals need their density "
                             "(or set coupling.solids = \"fixed\")")
        return self


class SolidificationFlowCase(CaseBase):
    """Case schema of ``model = "solidification_flow"``: [run] (phase-field steps and dt),
    [pf.grid], [pf.solidification], [pf.seed], [flow.sph], [flow.fluids.*], [flow.domain],
    [[flow.block]], [coupling]."""

    model: Literal["solidification_flow"]
    pf: PhaseFieldPart
    flow: FlowPart
    coupling: CouplingConfig

    @model_validator(mode="after")
    def _same_box(self):
        g = self.pf.grid
        d = len(g.shape)
        if d != 2 or self.flow.sph.dimension != 2:
            raise ValueError("solidification_flow is 2D: pf.grid.shape needs 2 entries and flow.sph.dimension = 2")
        hi = [n * g.spacing for n in g.shape]
        dom = self.flow.domain
        if any(abs(a) > 1e-12 * max(hi) for a in dom.lo_m) or any(abs(a - b) > 1e-9 * b for a, b in zip(dom.hi_m, hi)):
            raise ValueError(f"flow.domain must be the grid's box: lo_m = [0, 0], hi_m = {hi} (shape x spacing)")
        return self


def _sub_case(cls, data: dict, section: str):
    try:
        return cls.model_validate(data)
    except ValidationError as err:
        raise CaseError(format_validation_error(err, cls, f"[{section}]")) from None


class SolidificationFlow(Model):
    """Karma–Rappel solidification (grid) in an SPH liquid (particles), two-way coupled."""

    Config = SolidificationFlowCase
    time_unit = "tau0"
    serial_reason = ("its grid-particle exchange and the solid bodies that grow from the liquid need the grid "
                     "and the particles on the same rank; see docs/decisions.md")

    def __init__(self, case: SolidificationFlowCase):
        super().__init__(case)
        c = case.coupling
        pf = case.pf
        run = case.run.model_dump()
        self.pf = Solidification(_sub_case(SolidificationCase, {
            "model": "solidification", "name": case.name, "run": run,
            "grid": pf.grid.model_dump(), "solidification": pf.solidification.model_dump(),
            "seed": pf.seed.model_dump(), "seeds": [x.model_dump() for x in pf.seeds], "flow": {"velocity": [c.max_speed, c.max_speed]},
            **({"wall": pf.wall.model_dump()} if pf.wall is not None else {})}, "pf"))
        self.pf.vel[:] = 0.0  # the bound only sets dt; the velocity comes from the liquid
        fl = case.flow
        self.sph = SPH(_sub_case(SPHConfig, {
            "model": "sph", "name": case.name, "run": RunConfig(steps=1).model_dump(),
            **{k: v for k, v in fl.model_dump().items() if v is not None}}, "flow"))
        self.dt = self.pf.dt
        self.n_updates = self.pf.n_updates
        self.clock = self.pf.clock  # the coupled run's steps are the phase field's
        self.record.attach("pf", self.pf.record)  # the parts' series, saved as record.pf.* and record.sph.*
        self.record.attach("sph", self.sph.record)
        g = self.pf.grid
        bc = pf.grid.boundary_per_axis()
        self.transfer = Transfer(g.shape[:2], g.spacing, c.h or fl.sph.h_m, c.kernel, lo=[0.0, 0.0],
                                 periodic=[bc["x"] == "periodic", bc["y"] == "periodic"])
        self.frozen = np.zeros(self.sph.pos.shape[0], dtype=bool)
        self.n_frozen_total = 0
        self.n_released_total = 0
        # floating crystals: the pose (centre, orientation) of each body when its φ was last
        # written on the grid (aligned with the bodies of self.sph.bodies)
        self.grid_X = np.zeros((0, 3))
        self.grid_Q = np.zeros((0, 3, 3))
        self.n_grid_moves = 0
        self.n_merges = 0
        self._exchange()

    # --- coupling ----------------------------------------------------------------------
    def _exchange(self) -> None:
        """Liquid velocity → grid; φ → particles (freeze / release)."""
        sph, pf, t = self.sph, self.pf, self.transfer
        g = pf.grid
        # liquid and frozen particles (the frozen ones at rest: the velocity goes to zero
        # inside the solid, no slip at its surface); walls and virtual particles take no part
        cand = (sph.kind == FLUID) | self.frozen | (sph.kind == RIGID)
        idx = np.nonzero(cand)[0]
        pf.vel[:] = 0.0
        if idx.size == 0:
            return
        t.bind(sph.pos[idx, :2], sph.mass[idx] / sph.rho[idx])
        for a in range(2):
            v, _covered = t.interpolate_to_grid(sph.vel[idx, a], fill=0.0)
            pf.vel[a, 1:-1, 1:-1, 1] = v
        speed = np.abs(pf.vel[0]) + np.abs(pf.vel[1])
        bound = 2.0 * self.case.coupling.max_speed  # the dt limit assumed |vx| + |vy| <= 2 max_speed
        if speed.max() > bound:
            cell = np.unravel_index(int(np.argmax(speed)), speed.shape)
            raise ModelRangeError("velocity", tuple(int(i) - 1 for i in cell[1:3]), self.step,
                                  what=f"exceeds the advection limit (|vx| + |vy| > 2 x coupling.max_speed = {bound:g}); "
                                  "raise coupling.max_speed", value=float(speed.max()))
        if self.case.coupling.solids == "floating":
            self._move_bodies_on_grid()
            self._update_solids()
            return
        # freeze / release, by φ at the particles
        phi_p = t.interpolate_to_particles(g.interior(pf.fields["phi"]))
        solid = np.zeros_like(self.frozen)
        solid[idx] = phi_p > self.case.coupling.freeze_phi
        new = solid & ~self.frozen
        gone = self.frozen & ~solid
        sph.kind[new] = FIXED
        sph.kind[gone] = FLUID
        sph.vel[new | gone] = 0.0
        self.n_frozen_total += int(new.sum())
        self.n_released_total += int(gone.sum())
        self.frozen = solid

    # --- floating crystals -------------------------------------------------------------
    def _volumes(self) -> np.ndarray:
        """Particle volumes m / ρ0 [grid length^2] (the lattice cells)."""
        sph = self.sph
        return sph.mass / sph.fluids.rho0[sph.ftype_eos]

    def _periodic(self) -> tuple[bool, bool]:
        return bool(self.transfer.periodic[0]), bool(self.transfer.periodic[1])

    def _move_bodies_on_grid(self) -> None:
        """Move each body's φ (and U on its support) on the grid once it has moved half a
        cell since φ was written."""
        bodies = self.sph.bodies
        if not bodies.n:
            return
        g = self.pf.grid
        dx = g.spacing
        phi = g.interior(self.pf.fields["phi"])
        U = g.interior(self.pf.fields["U"])
        labels, _n, _att = floating.solid_regions(phi, self.case.coupling.freeze_phi, self._periodic())
        sph = self.sph
        new_phi, new_U = phi.copy(), U.copy()
        moved = False
        reach = int(np.ceil(6.0 * self.pf.p.W0 / dx)) + 1
        nearest = None  # nearest solid of every cell, computed once the first body moves
        for b in range(bodies.n):
            mem = bodies.members(b)
            if mem.size == 0:
                continue
            i, j = floating.cells_of(sph.pos[mem], dx, phi.shape)
            lab = labels[i, j]
            lab = lab[lab > 0]
            if lab.size == 0:
                continue
            region = int(np.bincount(lab).argmax())
            R = bodies.Q[b] @ self.grid_Q[b].T
            ang = float(np.arctan2(R[1, 0], R[0, 0]))
            rmax = float(np.sqrt((bodies.r0[mem, :2] ** 2).sum(1)).max()) + dx
            d = bodies._rel(bodies.X[b] - self.grid_X[b])[:2]
            rotate = abs(ang) * rmax >= 0.25 * dx
            cells = np.round(d / dx).astype(int)
            if not rotate and not cells.any():
                continue
            if nearest is None:
                nearest = floating.nearest_solid(labels)
            mask = floating.support(labels, region, reach, nearest)
            if not rotate:
                new_phi, new_U = floating.move_region(new_phi, mask, dx, self._periodic(), cells=tuple(cells), U=new_U)
                self.grid_X[b, :2] += cells * dx
            else:
                new_phi, new_U = floating.move_region(new_phi, mask, dx, self._periodic(), rotation=R[:2, :2],
                                                      old_centre=self.grid_X[b, :2], new_centre=bodies.X[b, :2],
                                                      U=new_U)
                self.grid_X[b] = bodies.X[b]
                self.grid_Q[b] = bodies.Q[b]
            moved = True
            self.n_grid_moves += 1
        if moved:
            phi[...] = new_phi
            U[...] = new_U
            g.fill(self.pf.fields["phi"])
            g.fill(self.pf.fields["U"], *self.pf._u_bc)

    def _new_body_pose(self, b: int) -> None:
        bodies = self.sph.bodies
        if self.grid_X.shape[0] <= b:
            self.grid_X = np.vstack([self.grid_X, bodies.X[b][None]])
            self.grid_Q = np.concatenate([self.grid_Q, bodies.Q[b][None]])
        else:
            self.grid_X[b], self.grid_Q[b] = bodies.X[b], bodies.Q[b]

    def _drop_body(self, b: int) -> None:
        self.sph.bodies.remove(b)
        keep = np.arange(self.grid_X.shape[0]) != b
        self.grid_X, self.grid_Q = self.grid_X[keep], self.grid_Q[keep]

    def _update_solids(self) -> None:
        """φ → particles: liquid in a floating solid region joins (or founds) its body,
        members outside it leave; solid attached to a closed edge freezes (fixed), as with
        ``solids = "fixed"``. The momentum Σ m v (liquid) + Σ M V (bodies) is unchanged."""
        sph, pf, t = self.sph, self.pf, self.transfer
        bodies = sph.bodies
        g = pf.grid
        thr = self.case.coupling.freeze_phi
        rho_s = self.case.coupling.solid_density
        phi = g.interior(pf.fields["phi"])
        labels, nreg, attached = floating.solid_regions(phi, thr, self._periodic())
        cand = (sph.kind == FLUID) | self.frozen | (sph.kind == RIGID)
        idx = np.nonzero(cand)[0]
        t.bind(sph.pos[idx, :2], sph.mass[idx] / sph.rho[idx])
        phi_p = t.interpolate_to_particles(phi)
        i, j = floating.cells_of(sph.pos[idx], g.spacing, phi.shape)
        lab = np.where(phi_p > thr, labels[i, j], 0)
        region = np.zeros(sph.pos.shape[0], np.int64)
        region[idx] = lab
        vol = self._volumes()
        # bodies → regions (majority of their members); bodies that share a region merge
        owner: dict[int, int] = {}
        for b in range(bodies.n - 1, -1, -1):
            mem = bodies.members(b)
            r = region[mem]
            r = r[r > 0]
            reg = int(np.bincount(r).argmax()) if r.size else 0
            if reg == 0 or attached[reg]:
                # melted away, or stuck to a wall: release (liquid) or freeze (fixed)
                stick = reg > 0
                sph.kind[mem] = FIXED if stick else FLUID
                if stick:
                    sph.vel[mem] = 0.0
                    self.frozen[mem] = True
                bodies.bid[mem] = -1
                self._drop_body(b)
                owner = {k: (v - 1 if v > b else v) for k, v in owner.items()}
                continue
            if reg in owner:  # merge b into the body already owning the region
                a = owner[reg]
                keep = np.concatenate([bodies.members(a), mem])
                P = bodies.M[b] * bodies.V[b]
                bodies.bid[mem] = -1
                self._drop_body(b)
                a = a - 1 if a > b else a
                owner = {k: (v - 1 if v > b else v) for k, v in owner.items()}
                bodies.set_members(a, keep, sph.pos, vol, rho_s, momentum_change=P)
                self._new_body_pose(a)
                self.n_merges += 1
                owner[reg] = a
            else:
                owner[reg] = b
        # membership by region
        for reg in range(1, nreg + 1):
            inside = np.nonzero(region == reg)[0]
            if attached[reg]:
                new = inside[~self.frozen[inside]]
                sph.kind[new] = FIXED
                sph.vel[new] = 0.0
                bodies.bid[new] = -1
                self.frozen[new] = True
                self.n_frozen_total += int(new.size)
                continue
            b = owner.get(reg)
            if b is None:
                if inside.size == 0:
                    continue
                P = (sph.mass[inside, None] * sph.vel[inside]).sum(0)
                self.frozen[inside] = False
                sph.kind[inside] = RIGID
                b = bodies.add(f"crystal{reg}", inside, sph.pos, vol, rho_s, n_particles=sph.pos.shape[0])
                bodies.V[b] = P / bodies.M[b]
                self._new_body_pose(b)
                self.n_frozen_total += int(inside.size)
                continue
            mem = bodies.members(b)
            join = inside[bodies.bid[inside] != b]
            leave = mem[region[mem] != reg]
            if join.size == 0 and leave.size == 0:
                continue
            P = (sph.mass[join, None] * sph.vel[join]).sum(0) - (sph.mass[leave, None] * sph.vel[leave]).sum(0)
            sph.kind[leave] = FLUID
            bodies.bid[leave] = -1
            self.frozen[join] = False
            sph.kind[join] = RIGID
            keep = np.concatenate([mem[region[mem] == reg], join])
            shift = bodies.set_members(b, keep, sph.pos, vol, rho_s, momentum_change=P)
            self.grid_X[b] = self.grid_X[b] + self.grid_Q[b] @ bodies.Q[b].T @ shift
            self.n_frozen_total += int(join.size)
            self.n_released_total += int(leave.size)
        # frozen (fixed) particles no longer in an attached solid are released
        gone = self.frozen & ~((region > 0) & attached[region])
        sph.kind[gone] = FLUID
        sph.vel[gone] = 0.0
        self.frozen &= ~gone
        self.n_released_total += int(gone.sum())
        if bodies.n:
            if bodies.k == 0.0 or self.case.flow.contact is None or self.case.flow.contact.stiffness_N_m is None:
                bodies.finish_setup(float(np.sqrt(vol[sph.kind == RIGID].min())), sph.tait_sound_speed(),
                                    0.5 * sph.support)
            bodies.place(None, sph.vel)

    def advance(self, nsteps: int) -> None:
        every = self.case.coupling.exchange_every
        left = int(nsteps)
        while left > 0:
            k = min(left, every - self.step % every)
            self.pf.advance(k)  # advances the shared clock (self.clock is self.pf.clock)
            self.sph.advance_to(self.pf.time)
            left -= k
            if self.step % every == 0:
                self._exchange()

    # --- outputs -----------------------------------------------------------------------
    def frame(self):
        """The grid (φ, U, the liquid velocity) and the particles (with U at each one)."""
        pf, sph = self.pf, self.sph
        g = pf.grid
        gf = pf.frame()
        gf.fields["velocity_x"] = g.interior(pf.vel[0]).copy()
        gf.fields["velocity_y"] = g.interior(pf.vel[1]).copy()
        pfr = sph.frame()
        self.transfer.bind(sph.pos[:, :2], sph.mass / sph.rho)
        U_p = self.transfer.interpolate_to_particles(g.interior(pf.fields["U"]))
        attrs = dict(pfr.attributes)
        attrs["U"] = U_p
        attrs["frozen"] = self.frozen.astype(np.int64)
        attrs["body"] = sph.bodies.bid[: sph.pos.shape[0]].copy() if sph.bodies.bid.size else np.full(
            sph.pos.shape[0], -1, np.int64)
        units = dict(pfr.units, U="L/c_p (dimensionless temperature)", frozen="1", body="1")
        units = {k: ("grid" if v in ("m",) else v) for k, v in units.items()}
        return [gf, ParticleFrame(positions=pfr.positions, attributes=attrs, length_unit="grid", units=units)]

    def _arms(self) -> tuple[float, float]:
        """(upstream, downstream) arm lengths: the −x arm is upstream when the liquid moves
        towards +x on average."""
        minus, plus = self.pf.arm_lengths()
        liquid = self.sph.kind == FLUID
        vx = float(np.mean(self.sph.vel[liquid, 0])) if liquid.any() else 0.0
        return (minus, plus) if vx >= 0 else (plus, minus)

    def diagnostics(self) -> dict[str, float]:
        d = self.pf.diagnostics()
        liquid = self.sph.kind == FLUID
        v = self.sph.vel[liquid, :2]
        d["liquid_mean_vx"] = float(v[:, 0].mean()) if liquid.any() else 0.0
        d["liquid_max_speed"] = float(np.sqrt((v**2).sum(1)).max()) if liquid.any() else 0.0
        d["frozen_particles"] = float(self.frozen.sum())
        b = self.sph.bodies
        if self.case.coupling.solids == "floating":
            d["floating_crystals"] = float(b.n)
            if b.n:
                k = int(np.argmax(b.M))
                d["crystal_vx"], d["crystal_vy"] = float(b.V[k, 0]), float(b.V[k, 1])
                d["crystal_omega"] = float(b.W[k, 2])
        up, down = self._arms()
        d["tip_upstream"], d["tip_downstream"] = up, down
        return d

    def summary(self) -> dict:
        s = {k: v for k, v in self.pf.summary().items() if k not in ("tip_upstream", "tip_downstream", "flow_velocity")}
        s.update(self.diagnostics())
        s["particles"] = int(self.sph.pos.shape[0])
        s["sph_steps"] = int(self.sph.step)
        s["frozen_total"] = self.n_frozen_total
        s["released_total"] = self.n_released_total
        s["liquid_mass_initial_plus_frozen"] = float(self.sph.mass.sum())
        if self.case.coupling.solids == "floating":
            s["grid_moves"] = self.n_grid_moves
            s["crystal_merges"] = self.n_merges
            s["collisions"] = int(self.sph.bodies.collisions)
            s.update(self._settling())
        return s

    def _settling(self) -> dict:
        """With gravity: the settling speed of the heaviest crystal, the time average of its
        rigid-body velocity along g over the second half of the run (its centroid also
        moves by growth: ``centroid_settling_velocity`` is −Δy/Δt of the centre of mass),
        and the Stokes estimate for a cylinder of the same area midway between the walls
        x = lo and x = hi (Faxén; :func:`~mesosteel.sph.bodies.faxen_settling_velocity`)."""
        sph = self.sph
        b = sph.bodies
        g = float(np.linalg.norm(sph.gravity))
        if not b.n or g == 0.0 or not sph.record.n_rows("bodies"):
            return {}
        k = int(np.argmax(b.M))
        ser = sph.record.array("bodies")
        ser = ser[ser[:, 2] == k]
        late = ser[ser[:, 1] >= 0.5 * ser[-1, 1]]
        if late.shape[0] < 2 or late[-1, 1] <= late[0, 1]:
            return {}
        down = sph.gravity[:2] / g
        span = late[-1, 1] - late[0, 1]
        v_down = late[:, 6:8] @ down
        v = float(np.sum(0.5 * (v_down[1:] + v_down[:-1]) * np.diff(late[:, 1])) / span)
        v_centroid = float((late[-1, 3:5] - late[0, 3:5]) @ down / span)
        fl = self.case.flow
        liquid = next(iter(fl.fluids.values()))
        rho_s = self.case.coupling.solid_density
        a = float(np.sqrt(b.M[k] / rho_s / np.pi))
        half = 0.5 * (fl.domain.hi_m[0] - fl.domain.lo_m[0])
        est = faxen_settling_velocity(a, half, liquid.viscosity_Pa_s, rho_s - liquid.rho0_kg_m3, g)
        return {"settling_velocity": v, "settling_velocity_estimate": est, "centroid_settling_velocity": v_centroid,
                "crystal_radius": a,
                "settling_reynolds": v * 2 * a * liquid.rho0_kg_m3 / max(liquid.viscosity_Pa_s, 1e-300),
                "settling_window": [float(late[0, 1]), float(late[-1, 1])]}

    def tables(self):
        """``bodies``: each floating crystal's centre, velocity, spin and the liquid's force
        on it, every ``flow.sph.record_every`` SPH steps (bodies.csv)."""
        return {k: v for k, v in self.sph.tables().items() if k == "bodies"}

    def check(self) -> None:
        self.pf.check()
        self.sph.check()

    # --- restart -----------------------------------------------------------------------
    def state_arrays(self) -> dict[str, np.ndarray]:
        out = {f"pf.{k}": v for k, v in self.pf.state_arrays().items()}
        out.update({f"sph.{k}": v for k, v in self.sph.state_arrays().items()})
        out["pf.vel"] = self.pf.vel.copy()
        out["sph.kind"] = self.sph.kind.copy()
        out["frozen"] = self.frozen.astype(np.int8)
        out["grid_pose"] = np.concatenate([self.grid_X.reshape(-1), self.grid_Q.reshape(-1),
                                           [float(self.n_merges), float(self.n_grid_moves),
                                            float(self.grid_X.shape[0])]])
        out["clocks"] = np.array([self.pf.step, self.pf.time, self.sph.step, self.sph.time,
                                  self.n_frozen_total, self.n_released_total], dtype=np.float64)
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.pf.load_state_arrays({k[3:]: v for k, v in arrays.items() if k.startswith("pf.") and k != "pf.vel"})
        self.sph.load_state_arrays({k[4:]: v for k, v in arrays.items() if k.startswith("sph.") and k != "sph.kind"})
        self.pf.vel[:] = arrays["pf.vel"]
        self.sph.kind[:] = arrays["sph.kind"]
        self.frozen = np.asarray(arrays["frozen"]).astype(bool)
        gp = np.asarray(arrays["grid_pose"])
        nb_ = int(gp[-1])
        self.grid_X = gp[: 3 * nb_].reshape(nb_, 3).copy()
        self.grid_Q = gp[3 * nb_: 12 * nb_].reshape(nb_, 3, 3).copy()
        self.n_grid_moves, self.n_merges = int(gp[-2]), int(gp[-3])
        c = np.asarray(arrays["clocks"])
        self.pf.clock.set(int(c[0]), float(c[1]))
        self.sph.clock.set(int(c[2]), float(c[3]))
        self.n_frozen_total, self.n_released_total = int(c[4]), int(c[5])
