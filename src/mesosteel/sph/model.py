"""The SPH model (registered as ``"sph"``): its case schema and the model, assembled from
its parts.

Case layout (every key is documented in the Config classes below; see docs/sph.md)::

    model = "sph"
    [run]            steps, output_every, dt (optional: fixed step; default adaptive)
    [sph]            dimension, kernel, h_m, density, integrator, av_alpha, av_beta, ...
    [fluids.water]   eos = "tait", rho0_kg_m3, gamma, c0_m_s | b_Pa, chi_Pa, cv_J_kgK, ...
    [domain]         lo_m, hi_m, boundary = "none" | "periodic" | "reflective" (or per axis)
    [[block]]        lattice of particles: lo_m, hi_m, spacing_m, density_kg_m3, fluid, ...
    [[obstacle]]     2D wall segment: start_m, end_m, boundary = "reflective" | "virtual"
    [virtual]        Lennard-Jones parameters of virtual particles (Eq. 4.58)
    [gravity]        g_m_s2 = [0, -9.81]
    [report]         column_width_m (Martin & Moyce scaling of the surge front)

The parts of :class:`SPH`, one module each:

- :mod:`.builder`: particles from the case's blocks and obstacles, fluids, the box, bodies;
- :mod:`.state`: the particle, derived and work arrays, frames and checkpoints;
- :mod:`.rates`: cells, density, EOS and the rates of the pair passes at a state;
- :mod:`.integrators`: the Verlet and midpoint steps and the step-size limit (Eqs 4.55–4.56);
- :mod:`.diagnostics`: energies, series, checks, diagnostics, summary and tables.

The step count and the time are the clock's (:mod:`mesosteel.clock`): the model proposes
a step size (:meth:`SPH.next_dt`), takes the step and records its series.
"""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from ..config import CaseBase, StrictModel
from ..errors import CaseError
from ..model import Model, choose_dt, numba_threads
from ..parallel.comm import get_comm
from . import boundaries, builder, eos
from . import kernel_args as K
from .bodies import ContactConfig
from .diagnostics import Diagnostics
from .distributed import SlabDecomposition
from .integrators import Integrators
from .kernels import KERNELS
from .neighbours import neighbour_list
from .particles import FLUID, VIRTUAL
from .probes import Probes, ProbesConfig
from .rates import Rates
from .state import ParticleState
from .walls import WallsConfig, wall_blocks

Boundary = Literal["none", "periodic", "reflective"]


# ======================================================================================
# case schema


class SPHSection(StrictModel):
    """The ``[sph]`` section: discretisation and numerical options."""

    dimension: Literal[1, 2, 3] = Field(description="spatial dimension (1, 2 or 3)")
    kernel: str = Field("cubic_spline", description="smoothing kernel: lucy, cubic_spline, hyperbolic_spline, wendland_c2")
    h_m: float = Field(gt=0, description="smoothing length h [m] (support: h for lucy, 2h for the others)")
    density: Literal["summation", "continuity", "number_density"] = Field(
        "summation", description="density from the summation (Eq. 4.5), the continuity equation (Eq. 4.21) or, "
        "for several fluids of different density, the number density ρ = m Σ W with the volume-weighted "
        "stress divergence of Hu & Adams (2006)")
    integrator: Literal["verlet", "predictor_corrector"] = Field(
        "verlet", description="second-order time integrator")
    av_alpha: float = Field(1.0, ge=0, description="artificial viscosity α_Π (Eq. 4.51) [-]")
    av_beta: float = Field(2.0, ge=0, description="artificial viscosity β_Π (Eq. 4.51) [-]")
    xsph_epsilon: float = Field(0.0, ge=0, lt=1, description="XSPH averaging ε (Eq. 4.57) [-]; 0 = off")
    energy: bool = Field(True, description="evolve the internal energy (Eq. 4.13)")
    adaptive_dt: bool | None = Field(
        None, description="adaptive time step (Eqs 4.55-4.56); default: adaptive unless run.dt is given. "
        "Resolved at start-up and written to the run's case.toml, so a restart keeps the mode")
    cfl: float = Field(0.4, gt=0, le=1, description="λ₁ of Eq. 4.56 (sound speed / viscosity limit) [-]")
    force_cfl: float = Field(0.25, gt=0, le=1, description="λ₂ of Eq. 4.56 (force limit) [-]")
    end_time_s: float | None = Field(
        None, gt=0, description="stop the physics at this time [s]: the last step is shortened to land on it "
        "and later steps leave the state unchanged")
    max_speed_m_s: float | None = Field(
        None, gt=0, description="velocity cap of §4.3 step 7 [m/s]: fluid particles faster than this are slowed "
        "to it (direction kept) after the boundary conditions; none by default. Removes kinetic energy")
    record_every: int = Field(10, ge=1, description="steps between entries of the energy / surge-front series")
    threads: int = Field(
        0, ge=0, description="Numba threads for the particle loops; 0 = all for 5000+ particles, else 1 "
        "(thread start-up costs more than it saves on small problems)")
    rebalance_imbalance: float = Field(
        1.1, gt=1, description="distributed runs (MPI): re-cut the slabs when the largest rank holds more than "
        "this times the mean particle count [-]")

    @field_validator("kernel")
    @classmethod
    def _kernel(cls, v):
        if v not in KERNELS:
            raise ValueError(f"unknown kernel; expected one of {sorted(KERNELS)}")
        return v


class FluidConfig(StrictModel):
    """A ``[fluids.<name>]`` section: equation of state and thermal parameters."""

    eos: Literal["ideal_gas", "tait"] = Field(description="ideal_gas (Eq. 4.60) or tait (Eq. 4.59)")
    gamma: float = Field(1.4, gt=1, description="γ: heat-capacity ratio (ideal gas) or Tait exponent [-]")
    rho0_kg_m3: float = Field(1000.0, gt=0, description="Tait reference density ρ₀ [kg/m^3]")
    b_Pa: float | None = Field(None, gt=0, description="Tait stiffness b [Pa]")
    c0_m_s: float | None = Field(None, gt=0, description="Tait reference sound speed c₀ [m/s]; b = c₀² ρ₀/γ (Eq. 4.54)")
    chi_Pa: float = Field(0.0, description="Tait background pressure χ [Pa]")
    cv_J_kgK: float = Field(1.0, gt=0, description="specific heat at constant volume c_v [J/(kg K)]; T = U/c_v")
    conductivity_W_mK: float = Field(0.0, ge=0, description="heat conductivity K [W/(m K)] (Eq. 4.76); 0 = off")
    min_pressure_Pa: float | None = Field(
        None, description="pressure floor [Pa] (e.g. 0 for free-surface water: no tensile attraction); none by default")
    viscosity_Pa_s: float = Field(
        0.0, ge=0, description="dynamic (shear) viscosity η [Pa s] of the viscous stress, Eq. 4.15; 0 = inviscid")
    bulk_viscosity_Pa_s: float = Field(0.0, ge=0, description="bulk viscosity ζ [Pa s] of Eq. 4.15")

    @model_validator(mode="after")
    def _tait(self):
        if self.eos == "tait" and (self.b_Pa is None) == (self.c0_m_s is None):
            raise ValueError("a tait fluid needs exactly one of b_Pa or c0_m_s")
        return self

    def stiffness_Pa(self) -> float:
        if self.eos != "tait":
            return 0.0
        return self.b_Pa if self.b_Pa is not None else self.c0_m_s**2 * self.rho0_kg_m3 / self.gamma


class DomainConfig(StrictModel):
    """The ``[domain]`` section: the box and its boundaries."""

    lo_m: list[float] = Field(description="lower box corner [m], one entry per dimension")
    hi_m: list[float] = Field(description="upper box corner [m], one entry per dimension")
    boundary: Boundary | list[Boundary] = Field(
        "none", description="none, periodic or reflective; one for all axes or a list per axis")
    reflection: Literal["previous", "mirror"] = Field(
        "previous", description="reflective walls: back to the previous position (§4.9) or to the mirror "
        "image across the wall (specular, energy-conserving)")


class HotSpot(StrictModel):
    """A Gaussian temperature excess A exp(−|x − x₀|²/(2σ²)) added to a block."""

    center_m: list[float] = Field(description="centre x₀ [m]")
    sigma_m: float = Field(gt=0, description="width σ [m]")
    amplitude_K: float = Field(description="peak excess A [K]")


class BlockConfig(StrictModel):
    """A ``[[block]]``: particles filling ``[lo_m, hi_m)``, on a Cartesian lattice at
    ``lo + (k + 1/2) spacing`` or (``placement = "random"``) as many points as that lattice
    holds, scattered uniformly (Fig. 4.15)."""

    kind: Literal["fluid", "fixed", "virtual", "rigid"] = Field(
        "fluid", description="fluid, fixed (does not move), virtual (wall) or rigid (part of a floating rigid body, "
        "see [contact] and docs/sph.md)")
    body: str | None = Field(None, description="rigid blocks: name of the body (blocks with the same name form "
                             "one body; default: each rigid block is a body of its own)")
    body_density_kg_m3: float | None = Field(
        None, gt=0, description="rigid blocks: density of the solid [kg/m^3] (its mass and inertia; density_kg_m3 "
        "is the particles' SPH density, that of the liquid around)")
    fluid: str | None = Field(None, description="name of a [fluids.<name>] section (not for virtual blocks)")
    lo_m: list[float] = Field(description="lower corner of the region [m]")
    hi_m: list[float] = Field(description="upper corner of the region [m]")
    spacing_m: float | list[float] = Field(description="lattice spacing [m] (one value or one per axis)")
    placement: Literal["lattice", "random"] = Field(
        "lattice", description="lattice: points at lo + (k + 1/2) spacing; random: as many points as that lattice "
        "holds, drawn uniformly in [lo_m, hi_m) from the run's RNG (run.seed), with the lattice's particle mass. "
        "Blocks with the same lo_m, hi_m and spacing_m share one random draw, so that a disc inside/outside "
        "pair splits one scatter (thesis Fig. 4.15)")
    density_kg_m3: float = Field(1.0, gt=0, description="density; particle mass = density x cell volume [kg/m^3]")
    velocity_m_s: list[float] | None = Field(None, description="initial velocity [m/s]")
    pressure_Pa: float | None = Field(None, description="initial pressure (ideal gas: sets U = P/((γ−1)ρ)) [Pa]")
    internal_energy_J_kg: float | None = Field(None, description="initial internal energy U [J/kg]")
    temperature_K: float | None = Field(None, description="initial temperature (U = c_v T) [K]")
    hot_spot: HotSpot | None = Field(None, description="Gaussian temperature excess added to temperature_K")
    hydrostatic: bool = Field(False, description="Tait fluids: density from the hydrostatic pressure below the block top")
    hydrostatic_top_m: float | None = Field(
        None, description="height of the free surface for the hydrostatic pressure [m] (default: the block top)")
    hydrostatic_density_kg_m3: float | None = Field(
        None, gt=0, description="density of the column above for the hydrostatic pressure [kg/m^3] "
        "(default: this fluid's rho0; set it to the surrounding fluid's for a bubble)")
    disc_center_m: list[float] | None = Field(None, description="centre of a disc (sphere in 3D) [m]")
    disc_radius_m: float | None = Field(None, gt=0, description="radius of the disc [m]")
    disc: Literal["none", "inside", "outside"] = Field(
        "none", description="keep only the lattice points inside or outside the disc (bubbles, drops)")


class ObstacleConfig(StrictModel):
    """An ``[[obstacle]]``: a 2D wall segment (walls with gaps, ramps)."""

    start_m: list[float] = Field(description="first end point [m]")
    end_m: list[float] = Field(description="second end point [m]")
    boundary: Literal["reflective", "virtual"] = Field("reflective", description="reflective segment or a row of virtual particles")
    spacing_m: float | None = Field(None, gt=0, description="virtual particle spacing [m] (default h/2)")


class VirtualConfig(StrictModel):
    """The ``[virtual]`` section: Lennard-Jones repulsion of virtual particles (Eq. 4.58)."""

    D_m2_s2: float = Field(1.0, ge=0, description="strength D_L ≈ v_max² [m^2/s^2]")
    r0_m: float | None = Field(None, gt=0, description="range r₀ [m] (default: h; at most the kernel support)")
    friction: bool = Field(False, description="virtual particles take part in XSPH averaging with v = 0 (friction)")


class GravityConfig(StrictModel):
    """The ``[gravity]`` section."""

    g_m_s2: list[float] = Field(description="gravitational acceleration vector [m/s^2], e.g. [0, -9.81]")


class StirringConfig(StrictModel):
    """The ``[stirring]`` section: a rotating body force on the liquid, as an electromagnetic
    stirrer's Lorentz force in a round mould (azimuthal, growing linearly from the axis):
    a = A (−(y − y_c), x − x_c) / R inside the radius R, zero outside. Acts on fluid
    particles only (2D and 3D; about the z axis)."""

    amplitude_m_s2: float = Field(description="A, the force per unit mass at r = R [m/s^2] (> 0: anticlockwise)")
    centre_m: list[float] = Field(description="axis (x_c, y_c) [m]")
    radius_m: float = Field(gt=0, description="R [m]")


class ReportConfig(StrictModel):
    """The ``[report]`` section: case-specific results in summary()."""

    column_width_m: float | None = Field(
        None, gt=0, description="dam-break column width a [m]: report the surge front as Z = x/a vs T = t sqrt(2g/a)")
    front_wall_m: float | None = Field(
        None, description="x of the wall the column stands against [m] (default: domain lo)")
    bubble_fluid: str | None = Field(
        None, description="report the centroid, rise velocity and circularity of this fluid's particles "
        "(Hysing et al. 2009) in the 'bubble' table and summary()")


class SurfaceTensionConfig(StrictModel):
    """The ``[surface_tension]`` section: capillary stress of Hu & Adams (2006) on the
    interface of one fluid with the others."""

    sigma_N_m: float = Field(gt=0, description="surface tension coefficient σ [N/m]")
    fluid: str = Field(description="the fluid whose colour function c = 1 (the others c = 0)")


class SPHConfig(CaseBase):
    """Case schema of the SPH model."""

    sph: SPHSection
    fluids: dict[str, FluidConfig] = Field(default_factory=dict, description="fluids by name")
    domain: DomainConfig
    block: list[BlockConfig] = Field(description="initial particle blocks")
    obstacle: list[ObstacleConfig] = Field(default_factory=list, description="2D wall segments")
    virtual: VirtualConfig = Field(default_factory=VirtualConfig)
    gravity: GravityConfig | None = None
    surface_tension: SurfaceTensionConfig | None = None
    report: ReportConfig = Field(default_factory=ReportConfig)
    contact: ContactConfig | None = Field(None, description="spring-dashpot contact of rigid bodies")
    stirring: StirringConfig | None = Field(None, description="rotating body force on the liquid")
    walls: WallsConfig | None = Field(None, description="tank walls and box obstacles of fixed particles (sph.walls)")
    probes: ProbesConfig | None = Field(None, description="height gauges, pressure probes, front (sph.probes)")


# ======================================================================================
# the model


class SPH(ParticleState, Rates, Integrators, Diagnostics, Model):
    """Smoothed-particle hydrodynamics (thesis ch. 4)."""

    Config = SPHConfig
    distributed = True

    def __init__(self, case: SPHConfig):
        super().__init__(case)
        s = case.sph
        self.dim = d = s.dimension
        self.kernel = KERNELS[s.kernel]
        self.h = s.h_m
        self.support = self.kernel.support_radius(self.h)
        self.smoothing = K.Smoothing(int(self.kernel.code), float(self.h), int(d))
        names = list(case.fluids)
        self.fluids, self.viscosity, self.bulk_viscosity = builder.fluid_table(case)
        self.viscous = bool((self.viscosity > 0).any() or (self.bulk_viscosity > 0).any())
        bx = builder.box(case, self.support)
        self.lo, self.hi, self.boundary = bx.lo, bx.hi, bx.boundary
        self.periodic, self.reflective, self.length = bx.periodic, bx.reflective, bx.length
        self.gravity = builder.gravity(case)

        self.particles, self.segments, rigid_blocks = builder.build_particles(
            case, list(case.block) + [BlockConfig(**b) for b in wall_blocks(case)], bx, self.gravity, self.h, self.rng)
        n = self.particles.n
        # virtual particles: mass and density of the first fluid (used only for XSPH friction)
        virt = self.kind == VIRTUAL
        self.mass[virt] = np.nan_to_num(self.mass[~virt].mean()) if (~virt).any() else 1.0
        self.rho[virt] = self.fluids.rho0[0]
        self.ftype_eos = np.where(self.ftype < 0, 0, self.ftype)  # index safe for parameter lookups
        self._setup_virtual()
        if (self.kind == FLUID).any() and not self.fluids.names:
            raise CaseError("fluids: no fluid defined; add a [fluids.<name>] section")

        # periodic wrap of the initial lattice
        boundaries.wrap_periodic(self.pos, self.lo, self.length, self.periodic)
        self.bodies = builder.rigid_bodies(self, rigid_blocks)
        self.has_bodies = bool(rigid_blocks)
        self.multiphase = s.density == "number_density"
        if self.multiphase:
            self._number_density_masses()
        self._allocate_derived(n)
        self.colour_type = self._fluid_index(case.surface_tension.fluid if case.surface_tension else None,
                                             "surface_tension.fluid", names)
        if self.colour_type >= 0 and not self.multiphase:
            raise CaseError("surface_tension needs sph.density = \"number_density\" (the multiphase form)")
        self.bubble_type = self._fluid_index(case.report.bubble_fluid, "report.bubble_fluid", names)
        if self.bubble_type >= 0:
            self.record.declare("bubble", ("step", "time_s", "centroid_x_m", "centroid_y_m", "rise_velocity_m_s",
                                           "circularity", "area_m2"), legacy=("bubble_series", "rows"))
        self._perimeter0 = None
        self.entropy_on = self.viscous or bool((self.fluids.conductivity > 0).any())
        self.n_capped = 0
        self.n_updates = int((self.kind != VIRTUAL).sum())
        self.n_reflections = 0
        self.stopped = False
        self._nb_capacity = 0
        self._nl = None
        self._geo = None  # the cells of the whole particle set (distributed runs), else None
        self._dd = None   # the slab decomposition of a distributed run
        self.gid = np.arange(n, dtype=np.int64)  # global particle ids (the serial indices)
        self._has_virtual = bool((self.kind == VIRTUAL).any())

        self._evaluate(self.pos, self.vel, self.u, self.rho, summation=(s.density == "summation"))
        self._eos()
        if self.bodies.n:
            self.bodies.loads(self.pos, self.vel, self.mass, self.acc, self.kind)
        # (a coupled run adds bodies as crystals grow: the series is there from the start)
        self.record.declare("bodies", self._BODY_COLS, ints=("step", "body"), legacy=("body_series", "rows"))
        self.mass0 = float(self.mass[self.kind != VIRTUAL].sum())
        self.energy0 = self.energies()
        self.dt = self._initial_dt()
        self.record.declare("series", ("step", "time_s", "front_m", "kinetic_J", "internal_J", "potential_J",
                                       "total_J"), legacy=("series", "rows"))
        self.probes = None if case.probes is None else Probes(case.probes, self.dim, self.lo, self.hi, self.kernel,
                                                              self.h, self.record)
        self._record()
        comm = get_comm()
        if comm.size > 1:
            self._dd = SlabDecomposition(comm, self, s.rebalance_imbalance)
            self._dd.distribute(self)

    # ----------------------------------------------------------------------------------
    # set-up steps

    def _setup_virtual(self) -> None:
        """The Lennard-Jones parameters of the virtual particles (``[virtual]``, Eq. 4.58)."""
        vc = self.case.virtual
        self.lj_d = vc.D_m2_s2
        self.lj_r0 = vc.r0_m if vc.r0_m is not None else min(self.h, self.support)
        if self.lj_r0 > self.support:
            raise CaseError(f"virtual.r0_m = {self.lj_r0:g} exceeds the kernel support {self.support:g} m; "
                            f"reduce it or increase sph.h_m")

    def _number_density_masses(self) -> None:
        """Masses from the blocks' densities over the particles' own number density, so
        that ρ = m Σ W reproduces them at t = 0 (a lattice sums W to (1 + ~0.5 %)/V; with
        different Tait γ per fluid that error would otherwise unbalance the pressures
        across an interface)."""
        n = self.pos.shape[0]
        nl0 = neighbour_list(self.pos, self.support, self.lo, self.hi, self.periodic)
        nd = np.zeros(n)
        K.number_density(K.Pairs(nl0.offsets, nl0.indices, self.length, self.periodic), self.smoothing, self.pos,
                         np.ones(n), self.kind, nd)
        real = self.kind != VIRTUAL
        self.mass[real] = self.rho[real] / nd[real]

    @staticmethod
    def _fluid_index(name: str | None, key: str, names: list[str]) -> int:
        """The index of fluid ``name`` (-1 for none); a CaseError naming ``key`` if unknown."""
        if name is None:
            return -1
        if name not in names:
            raise CaseError(f"{key} = {name!r}: no such fluid; use one of {names}")
        return names.index(name)

    def _initial_dt(self) -> float:
        """The first step [s]. The mode is resolved once (``sph.adaptive_dt`` written into
        the case), so that the resolved case (with run.dt filled in by the driver)
        restarts in the same mode."""
        case, s = self.case, self.case.sph
        if s.adaptive_dt is None:
            s.adaptive_dt = case.run.dt is None
        if not s.adaptive_dt and case.run.dt is None:
            raise CaseError("sph.adaptive_dt = false needs run.dt (the fixed time step [s])")
        self.fixed_dt = None if s.adaptive_dt else case.run.dt
        lim = self._dt_limit()
        if self.fixed_dt is not None:
            if np.isfinite(lim):
                return choose_dt(self.fixed_dt, lim, case.run.dt_safety, what="Eqs 4.55-4.56")
            return self.fixed_dt
        if not np.isfinite(lim):
            raise CaseError("run.dt: no stability limit applies (nothing moves, no conduction); set run.dt")
        return lim

    def tait_sound_speed(self) -> float:
        """Largest reference sound speed sqrt(γ b/ρ0) of the Tait fluids [m/s] (0 if none)."""
        f = self.fluids
        return float(np.max(np.where(f.code == eos.TAIT, np.sqrt(np.maximum(f.b, 0) * f.gamma / f.rho0), 0.0)))

    # ----------------------------------------------------------------------------------
    # the clock's stepping protocol (mesosteel.clock)

    @property
    def finished(self) -> bool:
        """True once ``sph.end_time_s`` is reached: the driver then writes the final output."""
        return self.stopped

    @property
    def stop_time(self) -> float | None:
        """``sph.end_time_s`` [s]: the clock shortens the step that reaches it."""
        return self.case.sph.end_time_s

    def stepping(self):
        return numba_threads(self._threads())

    def next_dt(self) -> float:
        """The fixed step, or the stability limit at the current state [s]."""
        return self.fixed_dt if self.fixed_dt is not None else self._dt_limit()

    def take_step(self, dt: float) -> None:
        self.dt = dt
        self._step(dt)

    def stepped(self) -> None:
        end = self.case.sph.end_time_s
        if end is not None and self.time >= end:  # landed on it: no more steps (the driver stops on `finished`)
            self.stopped = True
        if self.step % self.case.sph.record_every == 0 or self.stopped:
            self._record()

    def advance_to(self, time_s: float, max_steps: int = 10**7) -> int:
        """Step until ``time_s`` [s] is reached exactly (the last step is shortened).
        Returns the number of steps taken."""
        taken = self.clock.run(self, max_steps, until=time_s)
        if self.record.row("series")["step"] != self.step:
            self._record()
        return taken
