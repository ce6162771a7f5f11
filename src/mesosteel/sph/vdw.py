"""The van der Waals SPH fluid (registered as ``"sph_vdw"``): drops, coalescence and the
smoothing-length study of thesis §4.10.4, §4.11 and App. G.

**Reduced units.** Like the thesis, this model works in reduced units: ā, b̄ and
k̄ = k_B/m are the vdW parameters per unit particle mass, the lattice spacing is of
order 1 (0.75 in the thesis), masses, densities (mass per unit area in 2D), temperatures,
pressures, energies and times are all dimensionless. No key of this model carries an SI
unit; the case keys say "[reduced]".

Case layout (every key is documented in the Config classes below; see docs/sph-vdw.md)::

    model = "sph_vdw"
    [run]            steps (an upper bound: the run stops at equilibrium), dt, output_every
    [sph]            kernel = "lucy" | "cubic" | "hyperbolic", h, h_is_support, H_over_h,
                     xsph, xsph_epsilon, av_alpha, av_beta, integrator
    [vdw]            shear_viscosity η, bulk_viscosity ζ, conductivity K, dissipation, heat_conduction,
                     conduction_softening
    [cohesion]       double_count (the cohesion also in the short-range pressure)
    [fluids.A]       a, b, k   (ā, b̄, k̄ of fluid A; fluid B likewise)
    [[pair]]         fluids = ["A", "B"], a, b   (ā_ij, b̄_ij; default √(ā_iā_j), (b̄_i+b̄_j)/2)
    [lattice]        counts, spacing, mass, temperature, mass_fluctuation, boundary,
                     fluid_counts (random placement of the fluid types)
    [shear]          velocity, ramp_time (Fig. 4.23)
    [equilibrium]    entropy_change (ΔS threshold, 1e-4), window_steps, min_steps
    [profiles]       grid_spacing, bin_width (radial profiles in tables())

Physics: the pair loops of :mod:`.vdw_kernels` (App. G Eqs 1–12, 18–29, Eqs 4.71–4.74),
integrated with kick–drift–kick velocity Verlet at a fixed time step (the thesis uses
0.005 for drops in vacuum). The summation density conserves mass exactly (masses never
change). The run stops itself (``finished``) when the total entropy produced per step,
averaged over ``equilibrium.window_steps`` steps, falls below ``equilibrium.entropy_change``
(the thesis' criterion ΔS < 10⁻⁴, App. G §4.3).
"""
from __future__ import annotations

from typing import Literal

import numba as nb
import numpy as np
from pydantic import Field, field_validator, model_validator

from ..config import CaseBase, StrictModel
from ..errors import CaseError, ModelRangeError
from ..model import Model, ParticleFrame, check_memory, choose_dt, load_float_arrays, numba_threads
from . import vdw_kernels as vk
from .kernels import KERNELS, kernel_w
from .maxwell import critical_point, maxwell
from .neighbours import neighbour_list

#: case-file kernel names → registered kernels (:mod:`.kernels`)
KERNEL_NAMES = {"lucy": "lucy", "cubic": "cubic_spline", "hyperbolic": "hyperbolic_spline"}


# ======================================================================================
# case schema


class VdwSPHSection(StrictModel):
    """The ``[sph]`` section: kernel, smoothing lengths and numerical options [reduced]."""

    kernel: Literal["lucy", "cubic", "hyperbolic"] = Field(
        "lucy", description="smoothing kernel: lucy (Eq. 4.26, support h), cubic (Eq. 4.27, support 2h) or "
        "hyperbolic (Eq. 4.28, support 2h)")
    h: float = Field(gt=0, description="smoothing length h [reduced] (see h_is_support)")
    h_is_support: bool = Field(
        False, description="read h as the kernel support 𝔥 (App. G §4: equal support for every kernel; the "
        "kernel's h is then 𝔥 for lucy and 𝔥/2 for cubic and hyperbolic), as Tables G-1/G-2 tabulate it")
    H_over_h: float = Field(2.0, ge=1, description="long-range (cohesive) smoothing length H = H_over_h x h "
                            "(Eqs 4.73-4.74; App. G uses H = 2h, §4.10.4 H = 1.6h) [-]")
    xsph: bool = Field(False, description="move particles with the XSPH velocity (App. G Eq. 30)")
    xsph_epsilon: float = Field(0.1, ge=0, lt=1, description="XSPH ε of App. G Eq. 30 [-] (used when xsph = true)")
    av_alpha: float = Field(0.0, ge=0, description="artificial viscosity α_Π (Eq. 4.51) [-]")
    av_beta: float = Field(0.0, ge=0, description="artificial viscosity β_Π (Eq. 4.51) [-]")
    threads: int = Field(0, ge=0, description="Numba threads; 0 = all for 2000+ particles, else 1")
    integrator: Literal["verlet", "euler", "symplectic_euler"] = Field(
        "verlet", description="time integration: verlet (kick-drift-kick velocity Verlet, second order), euler "
        "(forward Euler: positions, velocities and energies from the rates at the start of the step) or "
        "symplectic_euler (velocities first, positions moved with the new velocities; first order) - the "
        "thesis states no scheme")


class VdwSection(StrictModel):
    """The ``[vdw]`` section: transport coefficients [reduced]."""

    shear_viscosity: float = Field(1.0, ge=0, description="shear viscosity η (App. G Eq. 7) [reduced]")
    bulk_viscosity: float = Field(0.1, ge=0, description="bulk viscosity ζ (App. G Eq. 7) [reduced]")
    conductivity: float = Field(5.0, ge=0, description="heat conductivity K (App. G Eqs 10, 29) [reduced]")
    dissipation: Literal["stress", "pairwise"] = Field(
        "stress", description="viscous heating: stress (φ = σ:∇v from the velocity gradient of Eq. G 18, Eqs G 8-9, "
        "the work of the viscous force of the momentum equation) or pairwise (the pair sum of Eq. G 25, "
        "Σ_j (m_j/ρ_j)(r_ij·∇W/r²)[(ζ/2 − 5η/6)v_ij² − (5/2)(ζ + η/3)(r̂_ij·v_ij)²]: it grows as 1/r for a kernel "
        "whose gradient does not vanish at r = 0 (hyperbolic), and it is not the work of the viscous force, so the "
        "energy is not conserved)")
    conduction_softening: float = Field(
        0.01, ge=0, description="ε² of the single-step conduction's r² + ε²h² (Eq. G 29: 0.01) [-]; 0 gives the "
        "unsoftened pair Laplacian (dW/dr)/r, which grows as 1/r for the hyperbolic kernel")
    heat_conduction: Literal["single_step", "two_step"] = Field(
        "single_step", description="heat-conduction form: single_step (Eqs 4.76 / G 29, the second derivative of "
        "the kernel approximated by r.grad W/(r^2 + 0.01h^2)) or two_step (Eq. 4.75, the form of Eq. G 24: the flux "
        "q = -K grad T from Eq. G 19 at every particle, then its divergence in the symmetric form of Eq. G 22)")


    @model_validator(mode="after")
    def _pairwise_non_negative(self):
        if self.dissipation == "pairwise" and self.bulk_viscosity > 5.0 * self.shear_viscosity / 3.0:
            raise ValueError("vdw.dissipation = 'pairwise' needs vdw.bulk_viscosity <= 5/3 vdw.shear_viscosity "
                             "(else Eq. G 25 can cool a particle); lower bulk_viscosity or use dissipation = 'stress'")
        return self


class CohesionSection(StrictModel):
    """The ``[cohesion]`` section: how the cohesive (−āρ²) part of the vdW pressure enters."""

    double_count: Literal["none", "energy", "energy_and_momentum"] = Field(
        "none", description="count the cohesion twice: 'energy' (or true) keeps the full vdW pressure of Eq. G 11, "
        "with −āρ² over h, in the work term of the energy equation G 24 besides Eq. G 27 (momentum and the "
        "temperature T = 2(U + ρ^a)/(d k̄) unchanged: the energy is then not conserved); 'energy_and_momentum' keeps "
        "it in Eqs G 23 and G 24 besides Eqs G 26-27, with the temperature from U = (d/2)k̄T − āρ − ρ^a, the "
        "energy these equations conserve; 'none' (or false): the cohesion only over H")

    @field_validator("double_count", mode="before")
    @classmethod
    def _bool(cls, v):
        return {True: "energy", False: "none"}.get(v, v) if isinstance(v, bool) else v


class VdwFluid(StrictModel):
    """A ``[fluids.<name>]`` section: van der Waals parameters (Eq. 4.71) [reduced]."""

    a: float = Field(ge=0, description="ā, strength of the cohesion (per unit mass squared) [reduced]")
    b: float = Field(gt=0, description="b̄, co-volume per unit mass [reduced]")
    k: float = Field(1.0, gt=0, description="k̄ = k_B/m [reduced]")


class VdwPair(StrictModel):
    """A ``[[pair]]``: the parameters of one pair of fluid types (§4.10.4, ā_ij, b̄_ij)."""

    fluids: list[str] = Field(min_length=2, max_length=2, description="the two fluid names, e.g. [\"A\", \"B\"]")
    a: float | None = Field(None, ge=0, description="ā_ij [reduced] (default √(ā_i ā_j))")
    b: float | None = Field(None, gt=0, description="b̄_ij [reduced] (default (b̄_i + b̄_j)/2)")


class LatticeSection(StrictModel):
    """The ``[lattice]`` section: the initial square (cubic) lattice [reduced]."""

    counts: list[int] = Field(min_length=1, max_length=3, description="particles per axis, e.g. [30, 30] (sets the dimension)")
    spacing: float = Field(0.75, gt=0, description="lattice spacing Δx [reduced]")
    mass: float = Field(0.6, gt=0, description="particle mass m [reduced]")
    temperature: float = Field(gt=0, description="initial temperature T₀ [reduced]")
    mass_fluctuation: float = Field(
        0.0, ge=0, lt=1, description="relative amplitude δ of seeded random mass fluctuations, m_i = m(1 + δ ξ), "
        "ξ uniform in [-1, 1) (§4.10.4) [-]")
    boundary: Literal["vacuum", "periodic"] = Field(
        "vacuum", description="vacuum (no boundary, App. G) or periodic with the lattice as the box (§4.10.4)")
    fluid_counts: dict[str, int] | None = Field(
        None, description="how many particles of each fluid, placed at random (seeded), e.g. {A = 1861, B = 1860}; "
        "default: all of the first fluid")


class ShearSection(StrictModel):
    """The ``[shear]`` section: a shear velocity profile ramped up gradually (Fig. 4.23):
    v_x(y) → U cos(2π (y − y₀)/L_y) (positive near the top and bottom, negative on the
    horizontal centre line), driven by the body force (U/t_r) cos(...) for t < t_r."""

    velocity: float = Field(description="amplitude U of the target profile [reduced]")
    ramp_time: float = Field(gt=0, description="ramp time t_r over which the profile is built up [reduced]")


class EquilibriumSection(StrictModel):
    """The ``[equilibrium]`` section: the stopping criterion ΔS < 10⁻⁴ (App. G §4.3)."""

    enabled: bool = Field(True, description="stop the run at equilibrium (else run run.steps)")
    entropy_change: float = Field(1e-4, gt=0, description="threshold on ΔS, the total entropy produced per step "
                                  "averaged over window_steps [reduced]")
    window_steps: int = Field(200, ge=1, description="steps over which ΔS per step is averaged [-]")
    min_steps: int = Field(2000, ge=0, description="never stop before this step (the initial lattice at rest "
                           "produces no entropy) [-]")


class ProfilesSection(StrictModel):
    """The ``[profiles]`` section: the radial profiles written by tables()."""

    grid_spacing: float = Field(0.25, gt=0, description="spacing of the interpolation grid [reduced]")
    bin_width: float = Field(0.5, gt=0, description="width of the radial bins [reduced]")


class VdwConfig(CaseBase):
    """Case schema of the vdW SPH model (reduced units)."""

    sph: VdwSPHSection
    vdw: VdwSection = Field(default_factory=VdwSection)
    cohesion: CohesionSection = Field(default_factory=CohesionSection)
    fluids: dict[str, VdwFluid] = Field(min_length=1, description="fluids by name (the first is 'fluid 1')")
    pair: list[VdwPair] = Field(default_factory=list, description="explicit ā_ij, b̄_ij of fluid pairs")
    lattice: LatticeSection
    shear: ShearSection | None = None
    equilibrium: EquilibriumSection = Field(default_factory=EquilibriumSection)
    profiles: ProfilesSection = Field(default_factory=ProfilesSection)

    @model_validator(mode="after")
    def _names(self):
        names = list(self.fluids)
        for p in self.pair:
            for f in p.fluids:
                if f not in names:
                    raise ValueError(f"pair.fluids: {f!r} is not a fluid; use one of {names}")
        if self.lattice.fluid_counts is not None:
            for f in self.lattice.fluid_counts:
                if f not in names:
                    raise ValueError(f"lattice.fluid_counts: {f!r} is not a fluid; use one of {names}")
        return self


# ======================================================================================
# the model

_SERIES = ["step", "time", "kinetic", "internal", "total_energy", "external_work", "entropy_produced",
           "entropy_change", "mean_temperature", "max_speed", "delta_S_per_step"]


class VdwSPH(Model):
    """Van der Waals fluid in SPH with long-range cohesion (thesis §4.10.4, §4.11, App. G).

    Reduced units (see the module docstring). Particle arrays: ``pos``, ``vel`` (N, 3),
    ``mass``, ``rho`` (summation density, kernel h), ``rho_a`` (cohesive density Σ ā_ij m_j
    W(H)), ``u`` (internal energy per unit mass), ``T``, ``P`` (repulsive pressure),
    ``ds`` (entropy change per particle, Eq. G 4), ``sprod`` (entropy produced, non-negative
    pair form), ``ftype`` (fluid index).
    """

    Config = VdwConfig
    time_unit = "reduced"

    def __init__(self, case: VdwConfig):
        super().__init__(case)
        s, lat = case.sph, case.lattice
        d = len(lat.counts)
        self.dim = d
        self.kernel = KERNELS[KERNEL_NAMES[s.kernel]]
        self.kcode = self.kernel.code
        self.h = s.h / self.kernel.support if s.h_is_support else s.h
        self.H = s.H_over_h * self.h
        self.support_h = self.kernel.support_radius(self.h)
        self.support_H = self.kernel.support_radius(self.H)
        if min(lat.counts) < 1:
            raise CaseError(f"lattice.counts = {lat.counts}: every entry must be at least 1")

        # fluids and pair tables ------------------------------------------------------
        names = list(case.fluids)
        self.fluid_names = names
        fl = [case.fluids[n] for n in names]
        self.k_fluid = np.array([f.k for f in fl])
        self.a_pair = np.array([[np.sqrt(fi.a * fj.a) for fj in fl] for fi in fl])
        self.b_pair = np.array([[0.5 * (fi.b + fj.b) for fj in fl] for fi in fl])
        for p in case.pair:
            i, j = names.index(p.fluids[0]), names.index(p.fluids[1])
            if p.a is not None:
                self.a_pair[i, j] = self.a_pair[j, i] = p.a
            if p.b is not None:
                self.b_pair[i, j] = self.b_pair[j, i] = p.b

        # lattice --------------------------------------------------------------------
        n = int(np.prod(lat.counts))
        check_memory(n * 8 * 60, "lattice.counts", "use fewer particles")
        axes = [(np.arange(c) + 0.5) * lat.spacing for c in lat.counts]
        grids = np.meshgrid(*axes, indexing="ij")
        pos = np.zeros((n, 3))
        for a in range(d):
            pos[:, a] = grids[a].ravel()
        self.periodic = np.array([lat.boundary == "periodic"] * d + [False] * (3 - d))
        self.lo = np.zeros(3)
        self.hi = np.zeros(3)
        self.hi[:d] = np.array(lat.counts) * lat.spacing
        self.length = np.where(self.periodic, self.hi - self.lo, 0.0)
        for a in range(d):
            if self.periodic[a] and self.length[a] < 2 * self.support_H:
                raise CaseError(f"lattice: the periodic box is {self.length[a]:g} long on axis {a}, shorter than 2 x "
                                f"the cohesive support {self.support_H:g}; add particles or reduce sph.h / sph.H_over_h")
        mass = np.full(n, lat.mass)
        if lat.mass_fluctuation > 0:
            mass *= 1.0 + lat.mass_fluctuation * self.rng.uniform(-1.0, 1.0, n)
        ftype = np.zeros(n, np.int64)
        if lat.fluid_counts is not None:
            tot = sum(lat.fluid_counts.values())
            if tot != n:
                raise CaseError(f"lattice.fluid_counts = {lat.fluid_counts} adds up to {tot}, but the lattice has "
                                f"{n} particles ({' x '.join(map(str, lat.counts))}); make them agree")
            types = np.concatenate([np.full(c, names.index(f), np.int64) for f, c in lat.fluid_counts.items()])
            ftype = types[self.rng.permutation(n)]
        self.pos = pos
        self.vel = np.zeros((n, 3))
        self.mass = mass
        self.ftype = ftype
        self.n_updates = n

        # shear forcing ----------------------------------------------------------------
        self.force = np.zeros((n, 3))
        if case.shear is not None:
            if d < 2 or not self.periodic[1]:
                raise CaseError("shear needs a 2D or 3D periodic lattice (lattice.boundary = \"periodic\")")

        # derived arrays ---------------------------------------------------------------
        self.rho = np.zeros(n)
        self.rho_a = np.zeros(n)
        self.rho_ah = np.zeros(n)    # Σ ā_ij m_j W(h): the cohesion over the short kernel
        self.coh = np.zeros(n)       # cohesive energy per unit mass, −(U − (d/2)k̄T)
        self.P_short = np.zeros(n)   # pressure of the short-range terms (Eqs G 23-24)
        self.q = np.zeros((n, 3))    # heat flux of the two-step conduction (Eq. 4.75)
        self.bbar = np.zeros(n)
        self.T = np.zeros(n)
        self.P = np.zeros(n)
        self.c = np.zeros(n)
        self.sigma = np.zeros((n, 3, 3))
        self.phi = np.zeros(n)
        self.dvx = np.zeros((n, 3))
        self.acc = np.zeros((n, 3))
        self.dudt = np.zeros(n)
        self.dsdt = np.zeros(n)
        self.dsprod = np.zeros(n)
        self.phimax = np.zeros(n)
        self.ds = np.zeros(n)        # entropy change per particle, Eq. G 4 integrated
        self.sprod = np.zeros(n)     # entropy produced per particle (non-negative pair form)
        self.work_ext = 0.0          # work of the shear forcing
        self._nb_capacity = 0
        self._nl = None
        self.stopped = False

        # initial internal energy from T₀: U = (d/2) k̄ T₀ − ρ^a (Eq. 4.72, cohesion over H)
        self._neighbours(self.pos)
        self._densities(self.pos)
        bad = np.nonzero(self.rho * self.bbar >= 1.0)[0]
        if bad.size:
            i = int(bad[0])
            raise CaseError(f"lattice: the initial density {self.rho[i]:.4g} times b̄ = {self.bbar[i]:.4g} is >= 1 "
                            f"(particle {i}); increase lattice.spacing or reduce lattice.mass")
        self.u = 0.5 * d * self.k_fluid[self.ftype] * lat.temperature - self._cohesive_energy()
        self._evaluate(self.pos, self.vel, self.u)

        # time step --------------------------------------------------------------------
        self.dt = choose_dt(case.run.dt, self._dt_limit(), case.run.dt_safety,
                            what="the sound, viscous and conduction limits of the vdW fluid at t = 0")
        self.energy0 = self.energies()
        self.mass0 = float(self.mass.sum())
        eq = case.equilibrium
        self._ring = np.zeros(eq.window_steps + 1)
        self.delta_S = float("nan")
        self.equilibrium_step = -1
        self.record.declare("series", _SERIES, legacy=("series", "rows"))
        self._record()

    # ----------------------------------------------------------------------------------
    # physics

    def _threads(self) -> int:
        t = self.case.sph.threads
        if t == 0:
            return nb.config.NUMBA_NUM_THREADS if self.pos.shape[0] >= 2000 else 1
        return min(t, nb.config.NUMBA_NUM_THREADS)

    #: Verlet skin of the neighbour list, as a fraction of the cohesive support: the list
    #: (radius support + skin) is rebuilt only when a particle has moved more than skin/2
    SKIN = 0.1

    def _neighbours(self, pos):
        """Neighbour list of radius (long support + skin), rebuilt when the largest
        displacement since the last build exceeds skin/2 (then every pair closer than the
        support is in it). Rebuilt from ``_pos_build`` after a restart, so that the pair
        order, and with it the result, is bit-for-bit that of an uninterrupted run."""
        rad = max(self.support_H, self.support_h)
        skin = self.SKIN * rad
        if getattr(self, "_nl", None) is not None:
            dx = self._displacement(pos, self._pos_build)
            if float((dx**2).sum(1).max()) < (0.5 * skin) ** 2:
                return self._nl
        self._build_list(pos.copy())
        return self._nl

    def _build_list(self, pos_build):
        rad = (1.0 + self.SKIN) * max(self.support_H, self.support_h)
        nl = neighbour_list(pos_build, rad, self.lo, self.hi, self.periodic, self._nb_capacity)
        self._nb_capacity = int(1.25 * np.diff(nl.offsets).max(initial=0)) + 8
        self._nshort = np.zeros(pos_build.shape[0], np.int64)
        vk.partition_short(pos_build, nl.offsets, nl.indices, self.length, self.periodic,
                           self.support_h + self.SKIN * max(self.support_H, self.support_h), self._nshort)
        self._nl = nl
        self._pos_build = pos_build

    def _densities(self, pos):
        nl = self._nl
        vk.densities(pos, self.mass, self.ftype, nl.offsets, self._nshort, nl.indices, self.length, self.periodic, self.kcode,
                     self.h, self.H, self.dim, self.a_pair, self.b_pair, self.rho, self.rho_a, self.bbar, self.rho_ah)

    def _cohesive_energy(self) -> np.ndarray:
        """Cohesive energy per unit mass, U = (d/2)k̄T − coh: ρ^a (the cohesion over H), plus
        ρ^a_h (= āρ over h) when ``cohesion.double_count = "energy_and_momentum"`` also keeps
        −āρ² in the short-range force (the potential energy of that extra force) [reduced]."""
        if self.case.cohesion.double_count == "energy_and_momentum":
            np.add(self.rho_a, self.rho_ah, out=self.coh)
        else:
            self.coh[:] = self.rho_a
        return self.coh

    def _eos(self, u):
        ib, it = vk.equation_of_state(self.rho, self._cohesive_energy(), self.bbar, u, self.ftype, self.k_fluid,
                                      self.dim, self.T, self.P, self.c)
        if ib >= 0:
            raise ModelRangeError(
                "density", (ib,), self.clock.current_step, value=float(self.rho[ib]),
                what=f"reached the van der Waals co-volume limit, rho*b = {self.rho[ib] * self.bbar[ib]:.4g} >= 1 "
                     "(reduce run.dt)")
        if it >= 0:
            raise ModelRangeError("temperature", (it,), self.clock.current_step, value=float(self.T[it]),
                                  what="is not positive (U + rho_a <= 0; reduce run.dt)")

    def _shear_force(self, pos, t):
        self.force[:] = 0.0
        sh = self.case.shear
        if sh is not None and t < sh.ramp_time:
            y = pos[:, 1] - self.lo[1]
            self.force[:, 0] = sh.velocity / sh.ramp_time * np.cos(2 * np.pi * y / self.length[1])

    def _evaluate(self, pos, vel, u, t=None):
        """Neighbours, densities, EOS and all rates at the state (pos, vel, u)."""
        s, v = self.case.sph, self.case.vdw
        nl = self._neighbours(pos)
        self._densities(pos)
        self._eos(u)
        o, ns, ix = nl.offsets, self._nshort, nl.indices
        vk.velocity_gradient_stress(pos, vel, self.mass, self.rho, o, ns, ix, self.length, self.periodic, self.kcode,
                                    self.h, self.dim, v.shear_viscosity, v.bulk_viscosity, self.sigma, self.phi)
        if v.dissipation == "pairwise":
            vk.pairwise_dissipation(pos, vel, self.mass, self.rho, o, ns, ix, self.length, self.periodic, self.kcode,
                                    self.h, self.dim, v.shear_viscosity, v.bulk_viscosity, self.phi)
        eps = s.xsph_epsilon if s.xsph else 0.0
        vk.xsph_correction(pos, vel, self.mass, self.rho, o, ns, ix, self.length, self.periodic, self.kcode, self.h,
                           self.dim, eps, self.dvx)
        vmove = vel + self.dvx if eps > 0 else vel
        self._shear_force(pos, self.time if t is None else t)
        dc = self.case.cohesion.double_count
        P_mom = self.P
        if dc != "none":
            np.subtract(self.P, self.rho * self.rho_ah, out=self.P_short)   # Eq. G 11 in full over h
            if dc == "energy_and_momentum":
                P_mom = self.P_short
        else:
            self.P_short[:] = self.P
        two_step = v.heat_conduction == "two_step"
        if two_step:
            vk.heat_flux(pos, self.mass, self.rho, self.T, o, ns, ix, self.length, self.periodic, self.kcode, self.h,
                         self.dim, v.conductivity, self.q)
        vk.rates(pos, vel, vmove, self.mass, self.rho, P_mom, self.P_short, self.c, self.T, self.sigma, self.phi, self.ftype,
                 o, ns, ix, self.length, self.periodic, self.kcode, self.h, self.H, self.dim, self.a_pair,
                 s.av_alpha, s.av_beta, v.conductivity, v.conduction_softening, two_step, self.q, self.force, self.acc, self.dudt, self.dsdt,
                 self.dsprod, self.phimax)

    def _dt_limit(self) -> float:
        """Explicit limits (Eqs 4.55-4.56 style) with ĥ = half the short support:
        sound/viscosity 0.4 ĥ/(c + 0.6(αc + β max φ)), force 0.25 sqrt(ĥ/|a|),
        viscous diffusion 0.125 ĥ² ρ/(η + ζ), conduction 0.1 ρ c_v ĥ²/K."""
        s, v = self.case.sph, self.case.vdw
        hh = 0.5 * self.support_h
        den = self.c + 0.6 * (s.av_alpha * self.c + s.av_beta * self.phimax)
        lim = 0.4 * hh / float(den.max())
        amax = float(np.sqrt((self.acc**2).sum(1)).max())
        if amax > 0:
            lim = min(lim, 0.25 * np.sqrt(hh / amax))
        rmin = float(self.rho.min())
        if v.shear_viscosity + v.bulk_viscosity > 0:
            lim = min(lim, 0.125 * hh * hh * rmin / (v.shear_viscosity + v.bulk_viscosity))
        if v.conductivity > 0:
            cv = 0.5 * self.dim * float(self.k_fluid.min())
            lim = min(lim, 0.1 * rmin * cv * hh * hh / v.conductivity)
        return lim

    def _step(self, dt):
        if self.case.sph.integrator != "verlet":
            return self._step_euler(dt, symplectic=self.case.sph.integrator == "symplectic_euler")
        vh = self.vel + 0.5 * dt * self.acc
        uh = self.u + 0.5 * dt * self.dudt
        ds0, sp0 = self.dsdt.copy(), self.dsprod.copy()
        f0 = self.force.copy()
        new = self.pos + dt * (vh + self.dvx)
        if self.periodic.any():
            for a in range(self.dim):
                if self.periodic[a]:
                    new[:, a] = self.lo[a] + np.mod(new[:, a] - self.lo[a], self.length[a])
        self._evaluate(new, vh + 0.5 * dt * self.acc, uh + 0.5 * dt * self.dudt, self.time + dt)
        self.pos = new
        self.vel = vh + 0.5 * dt * self.acc
        self.u = uh + 0.5 * dt * self.dudt
        self.ds += 0.5 * dt * (ds0 + self.dsdt)
        self.sprod += 0.5 * dt * (sp0 + self.dsprod)
        if f0.any() or self.force.any():
            self.work_ext += 0.5 * dt * float((self.mass[:, None] * (f0 + self.force) * vh).sum())
        # temperature and pressure of the final state (for output, checks and the next step)
        self._eos(self.u)

    def _step_euler(self, dt, symplectic):
        """First-order step (``sph.integrator``): forward Euler moves the particles with the
        old velocities, symplectic Euler with the new ones; velocities, energies and
        entropies advance with the rates at the start of the step."""
        vel = self.vel + dt * self.acc
        new = self.pos + dt * ((vel if symplectic else self.vel) + self.dvx)
        if self.periodic.any():
            for a in range(self.dim):
                if self.periodic[a]:
                    new[:, a] = self.lo[a] + np.mod(new[:, a] - self.lo[a], self.length[a])
        if self.force.any():
            self.work_ext += dt * float((self.mass[:, None] * self.force * self.vel).sum())
        u = self.u + dt * self.dudt
        self.ds += dt * self.dsdt
        self.sprod += dt * self.dsprod
        self._evaluate(new, vel, u, self.time + dt)
        self.pos, self.vel, self.u = new, vel, u

    def stepping(self):
        return numba_threads(self._threads())

    def take_step(self, dt: float) -> None:
        self._step(dt)

    def stepped(self) -> None:
        """The entropy-production window and the equilibrium criterion; a record every
        50 steps and at the stop."""
        eq = self.case.equilibrium
        w = eq.window_steps
        S = float(self.sprod.sum())
        self._ring[self.step % (w + 1)] = S
        if self.step >= w:
            self.delta_S = (S - self._ring[(self.step - w) % (w + 1)]) / w
            if eq.enabled and self.step >= eq.min_steps and self.delta_S < eq.entropy_change:
                self.stopped = True
                self.equilibrium_step = self.step
        if self.step % 50 == 0 or self.stopped:
            self._record()

    @property
    def finished(self) -> bool:
        """True once the equilibrium criterion ΔS < ``equilibrium.entropy_change`` holds."""
        return self.stopped

    # ----------------------------------------------------------------------------------
    # bookkeeping

    def energies(self) -> dict[str, float]:
        """Kinetic Σ m v²/2, internal Σ m U (with the cohesive part) and their total
        [reduced]; ``external_work`` is the work done by the shear forcing."""
        ke = 0.5 * float((self.mass * (self.vel**2).sum(1)).sum())
        ie = float((self.mass * self.u).sum())
        return {"kinetic": ke, "internal": ie, "total_energy": ke + ie, "external_work": self.work_ext}

    def mean_temperature(self) -> float:
        """Mass-weighted mean temperature [reduced] (the 'Average T' of Tables G-1/G-2)."""
        return float((self.mass * self.T).sum() / self.mass.sum())

    def _record(self):
        e = self.energies()
        self.record.add("series", (self.step, self.time, e["kinetic"], e["internal"], e["total_energy"],
                                   e["external_work"], float(self.sprod.sum()), float(self.ds.sum()),
                                   self.mean_temperature(), float(np.sqrt((self.vel**2).sum(1)).max()), self.delta_S))

    def full_pressure(self) -> np.ndarray:
        """vdW pressure of each particle, P = ρk̄T/(1 − ρb̄) − ρ ρ^a (Eq. 4.71 with the
        cohesion ā ρ² evaluated as ρ times the cohesive density over H; with
        ``cohesion.double_count = "energy_and_momentum"`` also − ρ ρ^a_h) [reduced]."""
        return self.P - self.rho * self._cohesive_energy()

    def frame(self) -> ParticleFrame:
        d = self.dim
        return ParticleFrame(
            positions=self.pos[:, :d].copy(),
            attributes={
                "mass": self.mass.copy(), "density": self.rho.copy(), "pressure": self.full_pressure(),
                "velocity": self.vel[:, :d].copy(), "internal_energy": self.u.copy(),
                "temperature": self.T.copy(), "entropy": self.ds.copy(), "fluid_type": self.ftype.copy(),
            },
            length_unit="reduced",
            units={k: "reduced" for k in ("mass", "density", "pressure", "velocity", "internal_energy",
                                          "temperature", "entropy")} | {"fluid_type": "1"},
        )

    _STATE = ("pos", "vel", "u", "mass", "rho", "rho_a", "rho_ah", "bbar", "T", "P", "c", "sigma", "phi", "dvx", "acc",
              "dudt", "dsdt", "dsprod", "phimax", "ds", "sprod", "force", "_ring")

    def state_arrays(self) -> dict[str, np.ndarray]:
        out = {k: getattr(self, k).copy() for k in self._STATE}
        out["ftype"] = self.ftype.copy()
        out["pos_build"] = self._pos_build.copy()
        out["scalars"] = np.array([self.dt, self.work_ext, float(self.stopped), self.delta_S,
                                   float(self.equilibrium_step)])
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        load_float_arrays(self, arrays, self._STATE)
        self.ftype = np.ascontiguousarray(arrays["ftype"], dtype=np.int64)
        sc = np.asarray(arrays["scalars"])
        self.dt, self.work_ext, self.stopped = float(sc[0]), float(sc[1]), bool(sc[2])
        self.delta_S, self.equilibrium_step = float(sc[3]), int(sc[4])
        self._nb_capacity = 0
        self._build_list(np.ascontiguousarray(arrays["pos_build"], dtype=np.float64))

    def check(self) -> None:
        """Positions, velocities and internal energies must be finite (ρb̄ ≥ 1 and T ≤ 0
        are caught at the step where they occur, by the equation of state)."""
        for name, arr in (("position", self.pos), ("velocity", self.vel), ("internal_energy", self.u)):
            a = arr if arr.ndim == 1 else arr.sum(axis=1)
            bad = ~np.isfinite(a)
            if bad.any():
                i = int(np.argmax(bad))
                raise ModelRangeError(name, (i,), self.step, value=float(a[i]))

    def diagnostics(self) -> dict[str, float]:
        out = dict(self.energies())
        out["entropy_produced"] = float(self.sprod.sum())
        out["total_entropy_change"] = float(self.ds.sum())
        out["mean_temperature"] = self.mean_temperature()
        out["delta_S_per_step"] = self.delta_S
        out["max_speed"] = float(np.sqrt((self.vel**2).sum(1)).max())
        return out

    # ----------------------------------------------------------------------------------
    # analysis

    def reference_fluid(self) -> int:
        """Index of the fluid whose Maxwell construction is the reference for drops: the
        one with the largest ā_ii (the condensing fluid)."""
        return int(np.argmax(np.diag(self.a_pair)))

    def self_density_floor(self) -> float:
        """m·W(0, h): the least density any particle can have (its own self term) [reduced]."""
        return float(self.mass.mean() * kernel_w(self.kcode, 0.0, self.h, self.dim))

    def _displacement(self, x, x0):
        dx = x - x0
        for a in range(self.dim):
            if self.periodic[a]:
                L = self.length[a]
                dx[:, a] -= L * np.round(dx[:, a] / L)
        return dx

    def _centre(self, idx):
        """Mass-weighted centre of the particles ``idx`` (periodic axes: by the circular mean)."""
        m = self.mass[idx]
        c = np.zeros(3)
        for a in range(self.dim):
            x = self.pos[idx, a]
            if self.periodic[a]:
                L = self.length[a]
                th = 2 * np.pi * (x - self.lo[a]) / L
                ang = np.arctan2((m * np.sin(th)).sum(), (m * np.cos(th)).sum())
                c[a] = self.lo[a] + (ang % (2 * np.pi)) * L / (2 * np.pi)
            else:
                c[a] = (m * x).sum() / m.sum()
        return c

    def drops(self) -> dict:
        """Find the drops by clustering and compare the largest with Maxwell's construction.

        Liquid particles are those denser than the midpoint of the Maxwell densities at the
        mean temperature (ρ_c above T_c); they are joined when closer than the short
        support and grouped into connected components (scipy). The largest component is
        *the drop*: its core is the set of its particles within half its radius
        R = (Σ m/ρ / π)^(1/2) (2D) of its centre; evaporated particles (not liquid) never
        count. Returns the core density, the drop's mass-weighted temperature, the Maxwell
        densities there, the vapour density (mean over non-liquid particles) and the
        self-contribution floor m·W(0, h)."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        rf = self.reference_fluid()
        a, b, k = float(self.a_pair[rf, rf]), float(self.b_pair[rf, rf]), float(self.k_fluid[rf])
        out = {"reference_fluid": self.fluid_names[rf], "self_density_floor": self.self_density_floor(),
               "n_drops": 0}
        if a <= 0:
            return out
        Tc, rc, _ = critical_point(a, b, k)
        Tm = self.mean_temperature()
        thr = rc
        if Tm < Tc:
            mx = maxwell(Tm, a, b, k)
            thr = 0.5 * (mx.rho_vapour + mx.rho_liquid)
        liquid = self.rho > thr
        out["liquid_threshold_density"] = thr
        vap = ~liquid
        out["vapour_particles"] = int(vap.sum())
        out["evaporated_fraction"] = float(vap.mean())
        out["vapour_density"] = float(self.rho[vap].mean()) if vap.any() else float("nan")
        lid = np.nonzero(liquid)[0]
        if lid.size < 3:
            return out
        nl = neighbour_list(self.pos, self.support_h, self.lo, self.hi, self.periodic)
        src = np.repeat(np.arange(self.pos.shape[0]), np.diff(nl.offsets))
        keep = liquid[src] & liquid[nl.indices]
        n = self.pos.shape[0]
        g = coo_matrix((np.ones(int(keep.sum())), (src[keep], nl.indices[keep])), shape=(n, n))
        _, labels = connected_components(g, directed=False)
        labels = np.where(liquid, labels, -1)
        ids, sizes = np.unique(labels[liquid], return_counts=True)
        out["n_drops"] = int((sizes >= 5).sum())
        drop = np.nonzero(labels == ids[np.argmax(sizes)])[0]
        centre = self._centre(drop)
        vol = float((self.mass[drop] / self.rho[drop]).sum())
        R = {1: 0.5 * vol, 2: np.sqrt(vol / np.pi), 3: (3 * vol / (4 * np.pi)) ** (1 / 3)}[self.dim]
        r = np.sqrt((self._displacement(self.pos[drop], centre) ** 2).sum(1))
        core = drop[r < 0.5 * R]
        if core.size < 3:
            core = drop[np.argsort(r)[:3]]
        Td = float((self.mass[drop] * self.T[drop]).sum() / self.mass[drop].sum())
        out.update({"drop_particles": int(drop.size), "drop_radius": float(R), "drop_centre": centre[: self.dim],
                    "core_particles": int(core.size), "core_density": float(self.rho[core].mean()),
                    "drop_temperature": Td})
        if Td < Tc:
            mx = maxwell(Td, a, b, k)
            out.update({"maxwell_liquid_density": mx.rho_liquid, "maxwell_vapour_density": mx.rho_vapour,
                        "maxwell_pressure": mx.pressure,
                        "core_density_rel_error": float(self.rho[core].mean() / mx.rho_liquid - 1.0)})
        self._drop_cache = (self.step, centre, drop)
        return out

    def paired_fraction(self) -> float:
        """Fraction of particles whose nearest neighbour is closer than half their own
        spacing (m/ρ)^(1/d): the pairing (clumping) of the tensile instability (§4.11)."""
        from scipy.spatial import cKDTree

        x = self.pos[:, : self.dim]
        box = None
        if self.periodic.any():
            box = np.where(self.periodic[: self.dim], self.length[: self.dim], 0.0)
            box = np.where(box > 0, box, 1e300)
            x = np.where(self.periodic[: self.dim], np.mod(x - self.lo[: self.dim], box), x)
        dist, _ = cKDTree(x, boxsize=box).query(x, k=2)
        spacing = (self.mass / self.rho) ** (1.0 / self.dim)
        return float((dist[:, 1] < 0.5 * spacing).mean())

    def summary(self) -> dict:
        s = self.case.sph
        e = self.energies()
        rf = 0
        e0 = self.energy0["total_energy"]
        out = {
            "vdw_a": float(self.a_pair[rf, rf]), "vdw_b": float(self.b_pair[rf, rf]), "vdw_k": float(self.k_fluid[rf]),
            "units": "reduced",
            "kernel": s.kernel, "h": float(self.h), "H": float(self.H), "support": float(self.support_h),
            "xsph": bool(s.xsph), "xsph_epsilon": float(s.xsph_epsilon if s.xsph else 0.0),
            "particles": int(self.pos.shape[0]), "lattice": list(self.case.lattice.counts),
            "boundary": self.case.lattice.boundary,
            "steps": int(self.step), "time": float(self.time),
            "equilibrium_reached": bool(self.stopped), "equilibrium_step": int(self.equilibrium_step),
            "delta_S_per_step": self.delta_S,
            "mean_temperature": self.mean_temperature(),
            "total_entropy_change": float(self.ds.sum()),
            "entropy_produced": float(self.sprod.sum()),
            "mass": float(self.mass.sum()), "mass_change": float(self.mass.sum()) - self.mass0,
            "energy": e, "energy_initial": self.energy0,
            "energy_balance_rel": (e["total_energy"] - e0 - e["external_work"]) / abs(e0) if e0 else float("nan"),
            "paired_fraction": self.paired_fraction(),
            "pairs": {f"{self.fluid_names[i]}{self.fluid_names[j]}": {"a": float(self.a_pair[i, j]),
                                                                      "b": float(self.b_pair[i, j])}
                      for i in range(len(self.fluid_names)) for j in range(i, len(self.fluid_names))},
        }
        out.update(self.drops())
        return out

    # ----------------------------------------------------------------------------------
    # tables: radial profiles (raw particles and kernel-interpolated on a grid), series

    def _interpolate(self, pts):
        vals = np.zeros((pts.shape[0], 4))
        vk.interpolate_grid(np.ascontiguousarray(pts), self.pos, self.mass, self.rho, self.T, self.full_pressure(),
                            self.length, self.periodic, self.kcode, self.h, self.dim, vals)
        return vals

    def profiles(self) -> dict[str, dict[str, np.ndarray]]:
        """Radial profiles about the centre of the largest drop (of all particles if there is
        none): ``profile_particles`` (raw particle values, sorted by r),
        ``profile_grid`` (kernel-interpolated on a grid of ``profiles.grid_spacing``,
        averaged in radial bins of ``profiles.bin_width``) and ``line_x`` (interpolated
        along x through the centre, 2D/3D)."""
        d = self.dim
        info = self.drops()
        centre = np.zeros(3)
        if "drop_centre" in info:
            centre[:d] = info["drop_centre"]
        else:
            centre = self._centre(np.arange(self.pos.shape[0]))
        pfull = self.full_pressure()
        r = np.sqrt((self._displacement(self.pos, centre) ** 2).sum(1))
        o = np.argsort(r)
        tabs = {"profile_particles": {"r": r[o], "density": self.rho[o], "temperature": self.T[o],
                                      "pressure": pfull[o], "fluid_type": self.ftype[o]}}
        pr = self.case.profiles
        gs = pr.grid_spacing
        # grid: the periodic box, or the particles' extent (plus a support) in vacuum
        axes = []
        for a in range(d):
            if self.periodic[a]:
                axes.append(self.lo[a] + (np.arange(int(np.ceil(self.length[a] / gs))) + 0.5) * gs)
            else:
                lo = centre[a] - min(r.max(), 4 * info.get("drop_radius", r.max())) - self.support_h
                hi = 2 * centre[a] - lo
                axes.append(np.arange(lo, hi + gs, gs))
        mesh = np.meshgrid(*axes, indexing="ij")
        pts = np.zeros((mesh[0].size, 3))
        for a in range(d):
            pts[:, a] = mesh[a].ravel()
        vals = self._interpolate(pts)
        rg = np.sqrt((self._displacement(pts, centre) ** 2).sum(1))
        edges = np.arange(0.0, rg.max() + pr.bin_width, pr.bin_width)
        which = np.digitize(rg, edges) - 1
        cnt = np.bincount(which, minlength=edges.size)[: edges.size - 1]
        ok = cnt > 0
        prof = {"r": (0.5 * (edges[:-1] + edges[1:]))[ok]}
        for c, name in enumerate(("density", "temperature", "pressure", "shepard")):
            prof[name] = (np.bincount(which, weights=vals[:, c], minlength=edges.size)[: edges.size - 1])[ok] / cnt[ok]
        tabs["profile_grid"] = prof
        if d >= 2:
            xs = axes[0]
            line = np.zeros((xs.size, 3))
            line[:, 0] = xs
            line[:, 1:d] = centre[1:d]
            lv = self._interpolate(line)
            tabs["line_x"] = {"x": xs, "density": lv[:, 0], "temperature": lv[:, 1], "pressure": lv[:, 2]}
        return tabs

    def tables(self) -> dict[str, dict[str, np.ndarray]]:
        out = {"series": self.record.table("series")}
        out.update(self.profiles())
        return out
