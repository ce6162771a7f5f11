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
from ..pf.solidification import SeedConfig, Solidification, SolidificationCase, SolidificationParams
from ..sph.kernels import KERNELS
from ..sph.model import SPH, SPHConfig
from ..sph.particles import FIXED, FLUID
from .transfer import Transfer


class PhaseFieldPart(StrictModel):
    """``[pf.*]``: the grid and the solidification model (as in ``model = "solidification"``)."""

    grid: GridConfig
    solidification: SolidificationParams = Field(default_factory=SolidificationParams)
    seed: SeedConfig = Field(default_factory=SeedConfig)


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

    @model_validator(mode="after")
    def _kernel(self):
        if self.kernel not in KERNELS:
            raise ValueError(f"coupling.kernel: unknown kernel; expected one of {sorted(KERNELS)}")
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

    def __init__(self, case: SolidificationFlowCase):
        super().__init__(case)
        c = case.coupling
        pf = case.pf
        run = case.run.model_dump()
        self.pf = Solidification(_sub_case(SolidificationCase, {
            "model": "solidification", "name": case.name, "run": run,
            "grid": pf.grid.model_dump(), "solidification": pf.solidification.model_dump(),
            "seed": pf.seed.model_dump(), "flow": {"velocity": [c.max_speed, c.max_speed]}}, "pf"))
        self.pf.vel[:] = 0.0  # the bound only sets dt; the velocity comes from the liquid
        fl = case.flow
        self.sph = SPH(_sub_case(SPHConfig, {
            "model": "sph", "name": case.name, "run": RunConfig(steps=1).model_dump(),
            **{k: v for k, v in fl.model_dump().items() if v is not None}}, "flow"))
        self.dt = self.pf.dt
        self.n_updates = self.pf.n_updates
        g = self.pf.grid
        bc = pf.grid.boundary_per_axis()
        self.transfer = Transfer(g.shape[:2], g.spacing, c.h or fl.sph.h_m, c.kernel, lo=[0.0, 0.0],
                                 periodic=[bc["x"] == "periodic", bc["y"] == "periodic"])
        self.frozen = np.zeros(self.sph.pos.shape[0], dtype=bool)
        self.n_frozen_total = 0
        self.n_released_total = 0
        self._exchange()

    # --- coupling ----------------------------------------------------------------------
    def _exchange(self) -> None:
        """Liquid velocity → grid; φ → particles (freeze / release)."""
        sph, pf, t = self.sph, self.pf, self.transfer
        g = pf.grid
        # liquid and frozen particles (the frozen ones at rest: the velocity goes to zero
        # inside the solid, no slip at its surface); walls and virtual particles take no part
        cand = (sph.kind == FLUID) | self.frozen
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

    def advance(self, nsteps: int) -> None:
        every = self.case.coupling.exchange_every
        left = int(nsteps)
        while left > 0:
            k = min(left, every - self.step % every)
            self.pf.advance(k)
            self.sph.advance_to(self.pf.time)
            self.step += k
            self.time = self.pf.time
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
        units = dict(pfr.units, U="L/c_p (dimensionless temperature)", frozen="1")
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
        return s

    def tables(self):
        return {}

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
        out["clocks"] = np.array([self.pf.step, self.pf.time, self.sph.step, self.sph.time,
                                  self.n_frozen_total, self.n_released_total], dtype=np.float64)
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        self.pf.load_state_arrays({k[3:]: v for k, v in arrays.items() if k.startswith("pf.") and k != "pf.vel"})
        self.sph.load_state_arrays({k[4:]: v for k, v in arrays.items() if k.startswith("sph.") and k != "sph.kind"})
        self.pf.vel[:] = arrays["pf.vel"]
        self.sph.kind[:] = arrays["sph.kind"]
        self.frozen = np.asarray(arrays["frozen"]).astype(bool)
        c = np.asarray(arrays["clocks"])
        self.pf.step, self.pf.time, self.sph.step, self.sph.time = int(c[0]), float(c[1]), int(c[2]), float(c[3])
        self.n_frozen_total, self.n_released_total = int(c[4]), int(c[5])
