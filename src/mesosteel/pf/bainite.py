"""Phase-field model of bainite: martensitic sub-units with carbon partitioning,
autocatalytic nucleation and sheaves (thesis §3.4, App. E, F).

The model is the martensite model (:mod:`mesosteel.pf.martensite`, Eq. 3.19 with the docs/thesis-notes.md §2.2
sign, driving force Eq. 3.31, ids and masking) with

* a **carbon field** c (mole fraction) obeying ∂c/∂t = ∇·(M_c ∇μ), μ = h(φ)μ_C^α(c, T) +
  (1 − h(φ))μ_C^γ(c, T) (docs/thesis-notes.md §3.2; Eq. 3.38 without the printed simplification 3.41), the
  potentials from the CALPHAD model (:mod:`mesosteel.thermo`), in flux form so that total
  carbon is conserved to round-off (:mod:`mesosteel.pf.bainite_kernel`);
* a **local driving force** K(c, T) = ΔG_{α−γ}/V_m [J/m³] of each cell entering Eq. 3.31
  through the variant of the cell's sub-unit; the sub-unit's aspect ratio from Eq. 3.33 with
  K at its nucleation site;
* a **sub-unit life cycle**: growth for ``subunits.lifetime_steps`` steps (7000 in the
  thesis) or until the sub-unit touches a grain boundary, then φ of that sub-unit is frozen
  while carbon keeps diffusing; growth only into cells with ΔG(γ→α) < −E (T0′,
  E = 400 J/mol);
* **nucleation** at grain boundaries (ΔG_m < G_N, ΔG_m the maximum nucleation driving force
  with carbon partitioning, :meth:`mesosteel.thermo.FeC.nucleation_driving_force`,
  G_N = 3.6375·W_s − 2540 J/mol, W_s in °C) and **autocatalysis**: random trials next to
  the sub-units of a sheaf, accepted with probability p = ((ΔG(c) + E)/(ΔG(x̄) + E))^n,
  which rises with the local driving force; a sheaf's sub-units share its variant.

Distributed runs: as martensite (x slabs, halos of φ and ids, and of the carbon potential
and mobility, exchanged each step overlapped with the interior update; nucleation,
autocatalysis and the life cycle decided from values and reductions that are the same on
every rank; fractions and compositions summed per x-plane in global order), so the fields
and diagnostics are those of a serial run bit for bit.

Units: SI (s, m, J/m³ for the φ equation, J/mol for potentials, mole fractions for carbon).
∇φ in the driving force is per grid spacing (docs/thesis-notes.md §2.4). Composition may be given in wt% or as
a mole fraction (:func:`wt_percent_to_mole_fraction`). The time step is ``run.dt_safety`` ×
the smaller of the explicit limits of the φ and the carbon equations
(:meth:`Bainite.stability_limits`).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..config import CaseBase, StrictModel
from ..crystal import ALLOYS
from ..errors import CaseError
from ..model import GridFrame, Model, choose_dt
from ..parallel.comm import allreduce_array
from . import martensite_theory as th
from .bainite_kernel import (carbon_potential, carbon_potential_tiles, carbon_update, carbon_update_tiles,
                             driving_force_field, fast_potential_ok, ferrite_cells, phase_planes, phi_step,
                             phi_tiles, plate_volumes)
from .martensite import (AnalysisConfig, GrainsConfig, Martensite, MartensiteGridConfig,
                         PhaseFieldConfig, _sym6)
from .martensite_kernel import isotropic_weights
from .steel_input import SteelInput, steel_of

#: atomic masses [g/mol] used for wt% ↔ mole fraction (IUPAC standard values)
M_FE = 55.845
M_C = 12.011


def wt_percent_to_mole_fraction(wt_percent):
    """Carbon mole fraction of a binary Fe–C alloy with ``wt_percent`` carbon by mass."""
    w = np.asarray(wt_percent, dtype=float) / 100.0
    nC = w / M_C
    out = nC / (nC + (1.0 - w) / M_FE)
    return float(out) if out.ndim == 0 else out


def mole_fraction_to_wt_percent(x):
    """Carbon wt% of a binary Fe–C alloy with carbon mole fraction ``x``."""
    x = np.asarray(x, dtype=float)
    out = 100.0 * x * M_C / (x * M_C + (1.0 - x) * M_FE)
    return float(out) if out.ndim == 0 else out


def arrhenius_ferrite(T_K: float) -> float:
    """Carbon diffusivity in ferrite, 6.2e-7 exp(−80 kJ/mol / RT) m²/s (Porter & Easterling,
    *Phase Transformations in Metals and Alloys*, Table 2.2)."""
    return 6.2e-7 * math.exp(-80.0e3 / (8.3145 * T_K))


def arrhenius_austenite(T_K: float) -> float:
    """Carbon diffusivity in austenite, 2.3e-5 exp(−148 kJ/mol / RT) m²/s (ibid.)."""
    return 2.3e-5 * math.exp(-148.0e3 / (8.3145 * T_K))


# --------------------------------------------------------------------------------------
# configuration


class BainiteMaterialConfig(SteelInput):
    """The ``[material]`` section: crystallography, elasticity, composition, thermodynamics
    (binary Fe–C of the given carbon, or a steel ``composition`` from a TDB)."""

    alloy: Literal[tuple(ALLOYS)] = Field("Fe-30Ni-0.3C", description="lattice-correspondence matrix of App. D Table 1")
    correspondence: list[list[float]] | None = Field(None, description="3x3 matrix H overriding `alloy`")
    poisson_ratio: float = Field(0.285, gt=0, lt=0.5, description="Poisson's ratio σ_p [-]")
    f1: float = Field(0.85, gt=0, lt=1, description="in-plane strain coefficient f₁ = f₂ [-]")
    temperature_K: float = Field(673.15, gt=0, description="isothermal transformation temperature [K]")
    shear_modulus_Pa: float | None = Field(None, gt=0, description="shear modulus μ [Pa]; default Eq. 3.32")
    carbon_mole_fraction: float | None = Field(None, gt=0, lt=0.2, description="mean carbon x̄ [mole fraction]")
    carbon_wt_percent: float | None = Field(None, gt=0, lt=4, description="mean carbon [wt%] (instead of the mole fraction)")
    molar_volume_m3: float = Field(7.1e-6, gt=0, description="molar volume per mole of Fe converting J/mol to J/m³ "
                                   "[m³/mol]; 1.0e-6 reproduces the thesis' numbers (docs/thesis-notes.md §1.4)")
    stored_energy_J_mol: float = Field(400.0, ge=0, description="stored energy E of bainitic ferrite: growth needs "
                                       "ΔG(γ→α) < −E (T0′) [J/mol of atoms]")

    @model_validator(mode="after")
    def _carbon(self):
        given = [self.carbon_mole_fraction, self.carbon_wt_percent, self.composition]
        if sum(v is not None for v in given) != 1:
            raise ValueError("give exactly one of material.carbon_mole_fraction, material.carbon_wt_percent "
                             "(binary Fe-C) and material.composition (a steel from the TDB)")
        return self

    @property
    def x_mean(self) -> float:
        if self.composition is not None:
            return steel_of(self).x_c
        if self.carbon_mole_fraction is not None:
            return float(self.carbon_mole_fraction)
        return wt_percent_to_mole_fraction(self.carbon_wt_percent)


class BainitePhaseFieldConfig(PhaseFieldConfig):
    """The ``[phase_field]`` section (as martensite; App. E: σ = 0.72 J/m²)."""

    interface_energy_J_m2: float = Field(0.72, gt=0, description="interface energy σ [J/m²] (App. E)")
    driving_force_scale: float = Field(96.0, gt=0, description="S: scale of the driving force relative to "
                                       "capillarity [-]; 96 grows a sub-unit at 400 °C, x = 0.0111 (48 does not)")
    gradient_bound: float = Field(0.5, gt=0, le=2, description="largest |∇φ| per cell assumed by the stability "
                                  "limit [-] (0.5 as martensite: a sub-unit against a boundary wall has ~0.5; "
                                  "docs/decisions.md)")
    stencil: Literal["isotropic"] = Field("isotropic", description="27-point isotropic stencils (only choice)")
    tile_cells: int = Field(4, ge=2, le=64, description="edge of a tile [cells] when active_tiles is on (4: the "
                            "expensive bainite cells make a finer active set pay, docs/performance.md)")


class CarbonConfig(StrictModel):
    """The ``[carbon]`` section: the carbon equation ∂c/∂t = ∇·(M_c ∇μ)."""

    mobility: Literal["atomic", "constant"] = Field(
        "atomic", description="'atomic': M_c = D(φ) x(1−x)/(RT) from the per-phase diffusivities (default, docs/thesis-notes.md §3.3); "
        "'constant': M_c = constant_mobility (the thesis' choice)")
    diffusivity_ferrite_m2_s: float | None = Field(None, gt=0, description="D_α [m²/s]; default Arrhenius "
                                                   "6.2e-7 exp(−80 kJ/mol/RT)")
    diffusivity_austenite_m2_s: float | None = Field(None, gt=0, description="D_γ [m²/s]; default Arrhenius "
                                                     "2.3e-5 exp(−148 kJ/mol/RT)")
    constant_mobility: float | None = Field(None, gt=0, description="M_c [mol m²/(J s)] when mobility = 'constant'")
    boundary: Literal["noflux", "periodic"] = Field("noflux", description="carbon boundary condition on the domain faces")
    x_floor: float = Field(1e-7, gt=0, lt=1e-2, description="smallest carbon mole fraction passed to the thermodynamic "
                           "kernels (c itself is never clipped) [-]")
    x_ceiling: float = Field(0.15, gt=0.02, lt=0.25, description="largest carbon mole fraction passed to the "
                             "thermodynamic kernels [-]")

    @model_validator(mode="after")
    def _c(self):
        if self.mobility == "constant" and self.constant_mobility is None:
            raise ValueError("carbon.mobility = 'constant' needs carbon.constant_mobility [mol m^2/(J s)]")
        return self


class SubunitConfig(StrictModel):
    """The ``[subunits]`` section: the life cycle of a sub-unit."""

    lifetime_steps: int = Field(7000, ge=1, description="steps a sub-unit grows before it stops (thesis: 7000)")
    stop_at_boundary: bool = Field(True, description="stop a sub-unit when it touches a grain boundary or face")
    boundary_clearance_cells: float = Field(6.0, ge=0, description="boundary contacts within this distance of the "
                                            "nucleation site do not stop the sub-unit (boundary nuclei) [cells]")
    max_subunits: int = Field(64, ge=1, description="size of the sub-unit table (all sheaves)")


class BSeedConfig(StrictModel):
    """One ``[[nucleation.seeds]]`` entry: a sub-unit placed at a given point (new sheaf)."""

    position: list[float] = Field(description="centre (unit: microstructure.coordinates)")
    variant: int | Literal["random"] = Field("random", description="1..24 or 'random'")
    step: int = Field(0, ge=0, description="step at which the sub-unit is placed")


class BNucleationConfig(StrictModel):
    """The ``[nucleation]`` section: given sub-units and grain-boundary nucleation."""

    seeds: list[BSeedConfig] = Field(default_factory=list, description="sub-units at given points (each a sheaf)")
    boundary_every: int | None = Field(None, ge=1, description="steps between grain-boundary nucleation trials")
    boundary_max: int = Field(0, ge=0, description="maximum number of grain-boundary nuclei (sheaves)")
    boundary_start: int = Field(0, ge=0, description="step of the first grain-boundary trial")
    ws_celsius: float = Field(550.0, description="W_s, highest temperature of displacive ferrite nucleation "
                              "[°C]: G_N = 3.6375·W_s − 2540 J/mol (Bhadeshia's universal nucleation function)")


class AutocatalysisConfig(StrictModel):
    """The ``[autocatalysis]`` section: new sub-units next to existing ones."""

    every: int | None = Field(None, ge=1, description="steps between autocatalytic trials (none: off)")
    trials: int = Field(20, ge=1, description="random trials per sheaf at each attempt")
    distance_cells: list[float] = Field([3.0, 6.0], description="range of the distance of a trial site from a random "
                                        "cell of the sheaf [cells]")
    sharpness: float = Field(4.0, gt=0, description="n in p = ((ΔG(c)+E)/(ΔG(x̄)+E))^n [-]")
    max_per_sheaf: int = Field(8, ge=1, description="sub-units per sheaf")
    sequential: bool = Field(True, description="a sheaf tries a new sub-unit only when all its sub-units have stopped")


class BainiteAnalysisConfig(AnalysisConfig):
    record_every: int = Field(100, ge=1, description="steps between records of fractions and mean compositions")


class BainiteConfig(CaseBase):
    model: Literal["bainite"] = "bainite"
    grid: MartensiteGridConfig
    material: BainiteMaterialConfig
    phase_field: BainitePhaseFieldConfig = Field(default_factory=BainitePhaseFieldConfig)
    carbon: CarbonConfig = Field(default_factory=CarbonConfig)
    microstructure: GrainsConfig = Field(default_factory=GrainsConfig)
    nucleation: BNucleationConfig = Field(default_factory=BNucleationConfig)
    autocatalysis: AutocatalysisConfig = Field(default_factory=AutocatalysisConfig)
    subunits: SubunitConfig = Field(default_factory=SubunitConfig)
    analysis: BainiteAnalysisConfig = Field(default_factory=BainiteAnalysisConfig)


# --------------------------------------------------------------------------------------
# model


class CellsById:
    """A list of cells (flat indices in C order) with an id each, grouped once so that the
    cells of a few ids come out in C order at a cost of their own number: the same as
    ``cells[np.isin(ids, wanted)]``, which costs the whole list for every call."""

    def __init__(self, cells: np.ndarray, ids: np.ndarray):
        self.cells = cells
        self.order = np.argsort(ids, kind="stable")  # grouped by id, C order within a group
        self.sorted_ids = ids[self.order]

    def of(self, wanted: np.ndarray) -> np.ndarray:
        """The cells whose id is in ``wanted``, in the list's order."""
        starts = np.searchsorted(self.sorted_ids, wanted, side="left")
        stops = np.searchsorted(self.sorted_ids, wanted, side="right")
        picked = [self.order[a:b] for a, b in zip(starts, stops)]
        return self.cells[np.sort(np.concatenate(picked + [self.order[:0]]))]


class Bainite(Martensite):
    """Bainitic sub-units and sheaves with carbon partitioning (see the module docstring).

    Reuses from :class:`~mesosteel.pf.martensite.Martensite`: the variant operators, the
    polycrystal ids, coordinates, boundary-cell picking, plate analysis and range checks.
    """

    Config = BainiteConfig

    def __init__(self, case: BainiteConfig):
        Model.__init__(self, case)  # not the martensite constructor: it builds a constant-K state
        from ..thermo import FeC
        from ..thermo import kernels as TK

        mat, pf, ms = case.material, case.phase_field, case.microstructure
        self.steel = steel_of(mat)
        self.db = FeC() if self.steel is None else self._steel_thermo(self.steel, mat.temperature_K)
        self.T = float(mat.temperature_K)
        self.RT = self.db.R * self.T if hasattr(self.db, "R") else 8.3145 * self.T
        self.Qa = TK.fixed_T_coeffs(self.db.bcc, self.T)
        self.Qg = TK.fixed_T_coeffs(self.db.fcc, self.T)
        self.fast_mu = fast_potential_ok(self.Qa, self.Qg)
        self.vm = float(mat.molar_volume_m3)
        self.E = float(mat.stored_energy_J_mol)
        self.x_mean = mat.x_mean
        cb = case.carbon
        self.xlo, self.xhi = float(cb.x_floor), float(cb.x_ceiling)

        lam, sig = pf.half_thickness_m, pf.interface_energy_J_m2
        self.dx = case.grid.spacing if case.grid.spacing is not None else 0.5 * lam
        self.grid = self._slab_grid(case)
        self.cgrid = self._slab_grid(case, cb.boundary)
        self.grid.check_memory(10)
        self.eps2 = 3 * lam * sig / 1.1
        self.omega = lam / (26.4 * sig)
        self.a_lap = self.eps2 / self.dx**2
        self.a_well = 1.0 / (2.0 * self.omega)
        self.S = pf.driving_force_scale
        self.stencil = 0

        self.H = np.array(mat.correspondence if mat.correspondence is not None else ALLOYS[mat.alloy], dtype=float)
        if self.H.shape != (3, 3) or abs(np.linalg.det(self.H)) < 1e-6:
            raise CaseError("material.correspondence: expected an invertible 3x3 matrix")
        self.mu = mat.shear_modulus_Pa if mat.shear_modulus_Pa is not None else th.shear_modulus(self.T)
        self.K = self.driving_force(self.x_mean)
        dg = float(self.db.delta_g(self.x_mean, self.T))
        if not dg + self.E < 0:
            raise CaseError(f"material: ΔG(γ→α) = {dg:.0f} J/mol at x = {self.x_mean:.4g}, {self.T} K is not below "
                            f"-{self.E:g} J/mol (T0'): no bainite can grow; lower the carbon or the temperature")
        self.aspect0 = self._aspect(self.K)
        self.sigma = np.zeros((3, 3))
        self.D_a = cb.diffusivity_ferrite_m2_s or arrhenius_ferrite(self.T)
        self.D_g = cb.diffusivity_austenite_m2_s or arrhenius_austenite(self.T)

        # --- microstructure (as martensite) ---------------------------------------------
        ids = self._build_grains(ms)
        self.base_ids = ids.copy()   # the austenite ids, to release untransformed cells

        # --- sub-unit table ---------------------------------------------------------------
        self.max_plates = int(case.subunits.max_subunits)
        n_ids = self.n_grains + 1 + self.max_plates
        self.parent = np.full(n_ids, -1, dtype=np.int64)
        self.Q = np.zeros((n_ids, 6))         # Q0 = Aᵀ diag(f₁/d, f₂/d, 1/d) A [J/m³]
        self.P = np.zeros((n_ids, 6))         # AᵀA [-]
        self.active = np.zeros(n_ids, dtype=np.int64)
        self.hit = np.zeros(n_ids, dtype=np.int64)
        self.centre_ids = np.zeros((n_ids, 3))
        self.plate_variant = np.zeros(self.max_plates, dtype=np.int64)
        self.plate_step = np.zeros(self.max_plates, dtype=np.int64)
        self.plate_stop = np.full(self.max_plates, -1, dtype=np.int64)
        self.plate_aspect = np.zeros(self.max_plates)
        self.plate_K = np.zeros(self.max_plates)
        self.plate_sheaf = np.full(self.max_plates, -1, dtype=np.int64)
        self.plate_sigma_N = np.zeros(self.max_plates)
        self.plate_tau = np.zeros(self.max_plates)
        self.plate_normal_pred = np.zeros((self.max_plates, 3))
        self.plate_centre = np.zeros((self.max_plates, 3))
        self.sheaf_variant = np.zeros(self.max_plates, dtype=np.int64)
        self.sheaf_grain = np.zeros(self.max_plates, dtype=np.int64)
        self.n_plates = 0
        self.n_sheaves = 0
        self.n_boundary_nuclei = 0
        self.counts = np.zeros(4, dtype=np.int64)  # boundary trials, accepted, autocatalytic trials, accepted

        # --- arrays -----------------------------------------------------------------------
        self.phi = self.grid.zeros()
        self.ids = np.full(self.grid.padded_shape, -1, dtype=np.int64)
        self.ids[1:-1, 1:-1, 1:-1] = ids
        self._phi2 = self.phi.copy()
        self._ids2 = self.ids.copy()
        self.dforce = self.grid.zeros()
        self.c = self.grid.zeros()
        self.c[1:-1, 1:-1, 1:-1] = self.x_mean
        self._c2 = self.c.copy()
        self._mu = self.grid.zeros()
        self._mob = self.grid.zeros()
        self.w = isotropic_weights()
        self.carbon0 = self.total_carbon()
        self.record.declare(self._SERIES, self._HIST, ints=("step", "n_subunits", "n_growing"),
                            legacy=("history", "columns"))

        # --- time step --------------------------------------------------------------------
        self.dt_limit_phi, self.dt_limit_carbon = self.stability_limits()
        self.dt_limit = min(self.dt_limit_phi, self.dt_limit_carbon)
        which = "phi" if self.dt_limit_phi <= self.dt_limit_carbon else "carbon"
        self.dt = choose_dt(case.run.dt, self.dt_limit, case.run.dt_safety,
                            what=f"the bainite model (limited by the {which} equation)")
        # tiles wrap along the axes where carbon is periodic (x only when one rank holds it)
        self._init_tiles(tuple(self.cgrid.boundary[ax] == "periodic" and (ax != "x" or not self.cgrid.distributed)
                               for ax in ("x", "y", "z")))
        self._nucleate(0)

    # ----------------------------------------------------------------------------------
    # thermodynamics
    @staticmethod
    def _steel_thermo(steel, T):
        """The steel in the FeC interface at T (its phases in the Fe–C kernels' layout)."""
        from ..thermo.steel import SteelAtTemperature
        from ..thermo.tdb import TDBError

        try:
            return SteelAtTemperature(steel, T)
        except TDBError as err:
            raise CaseError(f"material.composition: {err}") from None

    def driving_force(self, x) -> float:
        """K(x, T) = ΔG_{α−γ}/V_m [J/m³] (ΔG per mole of Fe)."""
        return float(self.db.driving_force(x, self.T, molar_volume=self.vm))

    def _aspect(self, K: float) -> float:
        mat = self.case.material
        try:
            return th.aspect_ratio(K, self.mu, mat.poisson_ratio, mat.f1)
        except ValueError as exc:
            raise CaseError(f"material: K = {K:g} J/m3 gives no sub-unit shape ({exc}); "
                            "lower the carbon or use a smaller molar_volume_m3") from None

    def stability_limits(self) -> tuple[float, float]:
        """Explicit-Euler limits of dt [s] of the φ and the carbon equation.

        φ: as :meth:`Martensite.stability_limit`, with the largest driving-force
        coefficient |f/d + K| (f = f₁, 1) over K from K(x_floor) to K(x_T0′) (the carbon
        range of growing sub-units) and 1/d over the aspect ratios of K(x̄)..K(x_T0′).

        carbon: Δx²/(2·3·D_eff,max), D_eff = M_c ∂μ/∂x, the largest over both phases and
        x in [x_floor, x_ceiling] (∂μ_C/∂x = (1 − x) G_m″); with the atomic mobility
        D_eff = D x(1 − x)(1 − x)G_m″/(RT) stays close to D, with a constant M_c it grows
        like RT/x as ferrite empties of carbon (docs/thesis-notes.md §3.3). With the atomic
        mobility a second bound keeps c positive where a cell turns to ferrite: the
        potential then jumps by up to Δμ = max|μ_C^α − μ_C^γ| (≈ RT ln of the partition
        ratio, ~7 RT at 400 °C), and the outflow over 6 faces, 12 D dt Δμ/(RT Δx²) of the
        cell's carbon, must stay below 1.
        """
        mat, pf, cb = self.case.material, self.case.phase_field, self.case.carbon
        # K of the cells a growing sub-unit sees: x_floor (emptied ferrite) to x_T0' (the
        # growth rule); 1/d of sub-units nucleated in austenite, whose carbon does not fall
        # below the mean (ferrite rejects carbon): aspect ratios up to that of K(x̄)
        x_t0p = float(self.db.t0(self.T, stored_energy=self.E))
        Kc = [self.driving_force(self.xlo), self.driving_force(x_t0p)]
        rs = [self.aspect0]
        try:
            rs.append(th.aspect_ratio(Kc[1], self.mu, mat.poisson_ratio, mat.f1))
        except ValueError:
            pass
        inv_ds = [r * self.mu * math.pi / (4.0 * (1.0 - mat.poisson_ratio)) for r in rs]
        # the diagonal entries f1/d + K and 1/d + K are linear in both: extremes at corners
        c = max(abs(f * v + K) for f in (mat.f1, 1.0) for v in inv_ds for K in Kc)
        lam_L = 52.0 / 9.0
        q = c * np.linalg.norm(self.H, 2) ** 2 / self.a_lap
        v = 2.0 * (30.0 / 16.0) * self.S * q * pf.gradient_bound
        dt_phi = min(2.0 / lam_L, 1.0 / v) / (pf.mobility * self.a_lap)

        xc = np.geomspace(self.xlo, self.xhi, 600)
        dmu = np.maximum((1 - xc) * self.db.d2gibbs("BCC_A2", xc, self.T),
                         (1 - xc) * self.db.d2gibbs("FCC_A1", xc, self.T))
        # potential step between a ferrite and an austenite cell of the same carbon
        jump = float(np.max(np.abs(self.db.chemical_potentials("BCC_A2", xc, self.T)[1]
                                   - self.db.chemical_potentials("FCC_A1", xc, self.T)[1])))
        if cb.mobility == "constant":
            deff = cb.constant_mobility * float(np.max(dmu))
            dt_pos = math.inf
        else:
            Dm = max(self.D_a, self.D_g)
            deff = Dm * float(np.max(xc * (1 - xc) * dmu)) / self.RT
            # positivity: a cell's outflow over 6 faces, M_face <= 2 M_cell (harmonic
            # mean), must not exceed its carbon: 12 D dt jump/(RT dx^2) < 1
            dt_pos = self.RT * self.dx**2 / (12.0 * Dm * jump)
        self.potential_jump_J_mol = jump
        dt_c = min(self.dx**2 / (6.0 * deff), dt_pos)
        return dt_phi, dt_c

    # ----------------------------------------------------------------------------------
    # nucleation
    def add_subunit(self, centre, grain: int, variant: int, sheaf: int | None = None) -> int:
        """Place an App. D nucleus of ``variant`` in ``grain`` at ``centre`` (cell
        coordinates), with the aspect ratio of Eq. 3.33 at the carbon of the nucleation
        site; a new sheaf unless ``sheaf`` is given. Returns the sub-unit's id."""
        if self.n_plates >= self.max_plates:
            raise RuntimeError("sub-unit table full")
        p = self.n_plates
        pid = self.n_grains + 1 + p
        x_site = float(np.clip(self._value_at(self.grid.interior(self.c), self._global_cell(centre)), self.xlo, self.xhi))
        K_site = self.driving_force(x_site)
        mat = self.case.material
        try:
            r = th.aspect_ratio(K_site, self.mu, mat.poisson_ratio, mat.f1)
        except ValueError:
            r = self.aspect0
        A = self.variant_operators(grain)[variant - 1]
        inv_d = r * self.mu * math.pi / (4.0 * (1.0 - mat.poisson_ratio))
        self.Q[pid] = _sym6(th.quadratic_form(A, np.array([mat.f1 * inv_d, mat.f1 * inv_d, inv_d])))
        self.P[pid] = _sym6(A.T @ A)
        self.parent[pid] = grain
        self.active[pid] = 1
        self.hit[pid] = 0
        self.centre_ids[pid] = centre
        if sheaf is None:
            sheaf = self.n_sheaves
            self.sheaf_variant[sheaf] = variant
            self.sheaf_grain[sheaf] = grain
            self.n_sheaves += 1
        self.plate_sheaf[p] = sheaf
        self.plate_variant[p] = variant
        self.plate_step[p] = self.step
        self.plate_aspect[p] = r
        self.plate_K[p] = K_site
        self.plate_centre[p] = centre
        self.plate_normal_pred[p] = th.predicted_normal(
            th.quadratic_form(A, th.plate_coefficients(K_site, self.mu, r, mat.poisson_ratio, mat.f1)))
        self._place_seed(centre, grain, pid)
        self.n_plates += 1
        return pid

    def growth_possible(self, x) -> np.ndarray:
        """ΔG(γ→α) < −E at carbon ``x`` (the T0′ rule)."""
        return np.asarray(self.db.delta_g(np.clip(x, self.xlo, self.xhi), self.T)) + self.E < 0

    def acceptance(self, x) -> np.ndarray:
        """Autocatalytic acceptance p = ((ΔG(x) + E)/(ΔG(x̄) + E))^n clipped to [0, 1]."""
        dg = np.asarray(self.db.delta_g(np.clip(x, self.xlo, self.xhi), self.T)) + self.E
        ref = float(self.db.delta_g(self.x_mean, self.T)) + self.E
        return np.clip(dg / ref, 0.0, 1.0) ** self.case.autocatalysis.sharpness

    def G_N(self) -> float:
        """Universal nucleation function G_N = 3.6375·W_s − 2540 J/mol, W_s in °C."""
        return 3.6375 * self.case.nucleation.ws_celsius - 2540.0

    def _nucleate(self, step: int) -> None:
        nuc = self.case.nucleation
        for s in nuc.seeds:
            if s.step == step and self.n_plates < self.max_plates:
                pos = self._to_cells(s.position)
                if len(pos) != 3:
                    raise CaseError(f"nucleation.seeds.position = {s.position}: expected 3 coordinates")
                grain = int(self._value_at(self.labels, self._global_cell(pos)))
                v = s.variant if isinstance(s.variant, int) else int(self.rng.integers(1, 25))
                self.add_subunit(pos, grain, v)
        if (nuc.boundary_every and self.n_boundary_nuclei < nuc.boundary_max and step >= nuc.boundary_start
                and (step - nuc.boundary_start) % nuc.boundary_every == 0 and self.n_plates < self.max_plates):
            self._boundary_trial()
        ac = self.case.autocatalysis
        if ac.every and step > 0 and step % ac.every == 0:
            self._autocatalysis()

    def _boundary_trial(self) -> None:
        """One grain-boundary nucleation trial: a random boundary cell next to austenite of
        its grain; accepted if ΔG_m(c) < G_N and growth is possible there (T0′)."""
        found = self._random_boundary_cell()
        self.counts[0] += 1
        if found is None:
            return
        cell, grain = found
        x = float(self._value_at(self.grid.interior(self.c), cell))
        dgm, _ = self.db.nucleation_driving_force(float(np.clip(x, self.xlo, self.xhi)), self.T)
        if float(dgm) < self.G_N() and bool(self.growth_possible(x)):
            self.add_subunit(np.array(cell, dtype=float), grain, int(self.rng.integers(1, 25)))
            self.n_boundary_nuclei += 1
            self.counts[1] += 1

    def _autocatalysis(self) -> None:
        """Random trials next to each sheaf (see the module docstring).

        Per trial: a random ferrite cell of the sheaf (from the list of the whole grid in
        global C order), a random direction and distance, and the acceptance number; a
        sheaf stops at its first accepted trial. Distributed, every rank draws all trials
        of a sheaf, the ranks owning the drawn cells supply them and test the trial sites,
        and the generator is rewound to just after the first accepted trial, as a serial
        loop leaves it."""
        ac = self.case.autocatalysis
        g = self.grid
        ids = g.interior(self.ids)
        cint = g.interior(self.c)
        # the ferrite cells (φ > 0.5) of all sub-units in C order, and their ids: one scan
        groups = None  # grouped by id (CellsById), made at the first sheaf that tries
        shape = np.array(g.global_shape)
        first = self.n_grains + 1
        lo, hi = ac.distance_cells
        for s in range(self.n_sheaves):
            members = np.flatnonzero(self.plate_sheaf[:self.n_plates] == s)
            if members.size >= ac.max_per_sheaf or self.n_plates >= self.max_plates:
                continue
            if ac.sequential and np.any(self.active[first + members]):
                continue
            if groups is None:
                groups = CellsById(*ferrite_cells(self.phi, self.ids, first))
            cells = groups.of(first + members)
            total, off = self._list_offset(cells)
            if total == 0:
                continue
            grain = int(self.sheaf_grain[s])
            state = self.rng.bit_generator.state

            def draw():
                k = int(self.rng.integers(total))
                d = self.rng.normal(size=3)
                d *= self.rng.uniform(lo, hi) / max(np.linalg.norm(d), 1e-12)
                return k, d, self.rng.random()

            trials = [draw() for _ in range(ac.trials)]
            bases = self._list_cells(cells, off, [t[0] for t in trials]).astype(float)
            accepted = None
            for t, ((_, d, u), base) in enumerate(zip(trials, bases)):
                pos = base + d
                cell = tuple(int(v) for v in np.rint(pos).astype(int))
                if any(ci < 1 or ci >= n - 1 for ci, n in zip(cell, shape)):
                    continue
                i = cell[0] - g.i0
                if not 0 <= i < g.shape[0]:
                    continue  # another rank's site
                loc = (i, cell[1], cell[2])
                if ids[loc] != grain:
                    continue
                x = float(cint[loc])
                if bool(self.growth_possible(x)) and u < float(self.acceptance(x)):
                    accepted = t
                    break
            accepted = self._first_index(accepted)
            if accepted is None:
                self.counts[2] += ac.trials
                continue
            self.counts[2] += accepted + 1
            self.rng.bit_generator.state = state
            for _ in range(accepted + 1):
                draw()
            self.add_subunit(bases[accepted] + trials[accepted][1], grain, int(self.sheaf_variant[s]), sheaf=s)
            self.counts[3] += 1

    # ----------------------------------------------------------------------------------
    _BUFFERS = (("phi", "_phi2"), ("ids", "_ids2"), ("c", "_c2"))
    _SPLIT_TILES = True  # φ is not stepped where only carbon moves (mesosteel.pf.tiles)

    def take_step(self, dt: float) -> None:
        pf, cb = self.case.phase_field, self.case.carbon
        hit_r2 = self.case.subunits.boundary_clearance_cells**2
        constant = 1 if cb.mobility == "constant" else 0
        Mc = float(cb.constant_mobility or 0.0)
        coef = dt / self.dx**2
        g, cg = self.grid, self.cgrid
        i0 = g.i0
        T = self.tiles
        tiled = pf.active_tiles

        def update(i_lo, i_hi, tiles):
            args = (self.phi, self.ids, self.c, self._phi2, self._ids2, self.dforce, self.parent, self.Q, self.P,
                    self.active, self.hit, self.centre_ids, hit_r2, self.n_grains, self.w, self.a_lap,
                    self.a_well, self.S, pf.mobility, dt, pf.claim_threshold, self.Qa, self.db.bcc, self.Qg,
                    self.db.fcc, self.vm, self.E, self.xlo, self.xhi, i0, i_lo, i_hi)
            if tiles is None:
                phi_step(*args)
                carbon_update(self.c, self._mu, self._mob, self._c2, coef, i_lo, i_hi)
            else:
                # the φ step on the tiles it needs; the planes next to a halo on all of
                # theirs (the neighbour slab's growing tiles are not known here)
                pt = T.phi_tiles if tiles is T.tiles else tiles
                phi_tiles(pt, pt.size, T.size, T.changed_phi.reshape(-1), T.growing.reshape(-1), *args)
                carbon_update_tiles(tiles, tiles.size, T.size, T.changed.reshape(-1), self.c, self._mu, self._mob,
                                    self._c2, coef, i_lo, i_hi)

        if self.step > 0:
            self._nucleate(self.step)
        self._tile_threads()
        reqs = g.exchange_begin(self.phi) + g.exchange_begin(self.ids)
        # carbon with the φ of the start of the step (explicit Euler for both); μ and M
        # are pointwise: computed while the φ/ids halos travel, then their ghosts
        # (boundary condition) and halos
        pot = (self.phi, self.c, self._mu, self._mob, self.Qa, self.db.bcc, self.Qg, self.db.fcc, constant, Mc,
               self.D_a, self.D_g, self.RT, self.xlo, self.xhi, self.fast_mu)
        if tiled:  # pointwise: only where φ or c changed in the last step
            carbon_potential_tiles(T.changed_tiles, T.changed_tiles.size, T.size, *pot)
        else:
            carbon_potential(*pot)
        reqs += cg.fill_begin(self._mu) + cg.fill_begin(self._mob)
        self._overlap_tiles(reqs, update, {"phi": self.phi, "ids": self.ids, "mu": self._mu, "mob": self._mob})
        self.phi, self._phi2 = self._phi2, self.phi
        self.ids, self._ids2 = self._ids2, self.ids
        self.c, self._c2 = self._c2, self.c

    def stepped(self) -> None:
        self._life_cycle()
        super().stepped()

    def _life_cycle(self) -> None:
        """Stop the sub-units that reached their lifetime or touched a boundary, and (every
        50 steps) the nuclei that dissolved; release their untransformed cells."""
        n = self.n_plates
        if not n:
            return
        g, sub = self.grid, self.case.subunits
        first = self.n_grains + 1
        if g.distributed:  # a sub-unit touched a boundary on some rank
            self.hit[first:first + n] = allreduce_array(self.comm, self.hit[first:first + n], "max")
        act = self.active[first:first + n]
        age = self.step - self.plate_step[:n]
        stop = (act == 1) & ((age >= sub.lifetime_steps) |
                             ((self.hit[first:first + n] == 1) if sub.stop_at_boundary else False))
        if self.step % 50 == 0:
            # a nucleus that has dissolved (no cell with φ > 0.5 after 50 steps) stops
            vol = allreduce_array(self.comm, plate_volumes(self.phi, self.ids, first, n))
            stop |= (act == 1) & (age >= 50) & (vol == 0)
        if stop.any():
            act[stop] = 0
            self.plate_stop[:n][stop] = self.step
            self._release(first + np.flatnonzero(stop))

    def _release(self, pids) -> None:
        """Return the cells of stopped sub-units ``pids`` that did not transform (φ ≤ 0.5:
        the diffuse rim, ~6 cells wide down to the claim threshold) to their austenite grain
        (or boundary), with φ = 0, so that later sub-units can nucleate and grow there."""
        ids = self.grid.interior(self.ids)
        phi = self.grid.interior(self.phi)
        mine = np.isin(ids, pids)
        free = mine & (phi <= 0.5)
        ids[free] = self.base_ids[free]
        phi[free] = 0.0
        # all of their cells: the next step writes S·g = 0 into the frozen ones
        self.tiles.mark_mask(mine)
        self._boundary_list = None  # released cells may return to id 0

    # ----------------------------------------------------------------------------------
    # analysis
    def _phase_sums(self) -> np.ndarray:
        """[ferrite cells, Σc ferrite, Σc austenite, Σc] over the grid, each added per
        x-plane in global plane order (the same bits on any number of ranks)."""
        planes = phase_planes(self.phi, self.c)
        return np.array([self.global_sum(np.ascontiguousarray(planes[:, k])) for k in range(4)])

    def total_carbon(self) -> float:
        """Σ c over the cells (moles of C per mole of atoms × cells; conserved)."""
        return float(self._phase_sums()[3])

    def phase_compositions(self) -> tuple[float, float, float]:
        """(bainite fraction (φ > 0.5), mean c of the austenite (φ ≤ 0.5), mean c of the
        ferrite (φ > 0.5)); NaN where a phase is absent."""
        nf, sf, sa, _ = self._phase_sums()
        n = self.grid.n_cells_global
        nf = int(nf)
        f = nf / n
        xa = float(sa / (n - nf)) if nf < n else math.nan
        xf = float(sf / nf) if nf else math.nan
        return f, xa, xf

    def bainite_fraction(self) -> float:
        return self.phase_compositions()[0]

    martensite_fraction = bainite_fraction

    def _record(self) -> None:
        f, xa, xf = self.phase_compositions()
        n = self.n_plates
        self.record.add(self._SERIES, (self.step, self.time, f, xa, xf, n,
                                       int(self.active[self.n_grains + 1:self.n_grains + 1 + n].sum()),
                                       self.total_carbon() / self.carbon0 - 1.0))

    def driving_force_map(self) -> np.ndarray:
        """K(c, T) [J/m³] of every cell (padded array)."""
        out = self.grid.zeros()
        driving_force_field(self.c, out, self.Qa, self.db.bcc, self.Qg, self.db.fcc, self.vm, self.xlo, self.xhi)
        return out

    def subunit_axes(self, p: int = 0):
        """(centroid, normal, length axis, half-thickness, half-length) of sub-unit ``p``
        from the second moments of its cells with φ > 0.5 (cell coordinates)."""
        from .martensite_analysis import second_moments

        cnt, mean, M = second_moments(self.grid.interior(self.ids), self.grid.interior(self.phi) > 0.5,
                                      self.n_grains + 1 + p, 1, self.comm, self.grid.i0)
        w, v = np.linalg.eigh(M[0])
        semi = np.sqrt(5 * np.maximum(w, 0))
        return mean[0], v[:, 0], v[:, 2], semi[0], semi[2]

    def line_profiles(self, p: int = 0, half_length_cells: int | None = None) -> dict[str, np.ndarray]:
        """c and K(c) along the normal and along the length axis of sub-unit ``p``,
        through its centroid (nearest-cell sampling); distances in cells."""
        centre, nrm, lng, _, _ = self.subunit_axes(p)
        g = self.grid
        L = half_length_cells or max(g.global_shape) // 2
        s = np.arange(-L, L + 1, dtype=float)
        c = g.interior(self.c)
        K = g.interior(self.driving_force_map())
        out = {"distance_cells": s}
        shape = np.array(g.global_shape)
        for name, ax in (("normal", nrm), ("length", lng)):
            pts = np.rint(centre[None] + s[:, None] * ax[None]).astype(int)
            ok = np.all((pts >= 0) & (pts < shape), axis=1)
            pts = np.clip(pts, 0, shape - 1)
            # each point from the rank that owns it (NaN outside the grid)
            mine = ok & (pts[:, 0] >= g.i0) & (pts[:, 0] < g.i0 + g.shape[0])
            vals = np.full((len(s), 2), np.nan)
            q = pts[mine]
            vals[mine, 0] = c[q[:, 0] - g.i0, q[:, 1], q[:, 2]]
            vals[mine, 1] = K[q[:, 0] - g.i0, q[:, 1], q[:, 2]]
            if self.comm.size > 1:
                owner = np.array([g.owner(int(i)) for i in pts[:, 0]])
                every = self.comm.allgather(vals)
                vals = np.array([every[r][k] for k, r in enumerate(owner)]).reshape(len(s), 2)
                vals[~ok] = np.nan
            out[f"c_{name}"] = vals[:, 0]
            out[f"driving_force_{name}_J_m3"] = vals[:, 1]
        return out

    def sheaves(self) -> dict[str, np.ndarray]:
        """Per-sheaf table: grain, variant and the number of its sub-units."""
        n = self.n_sheaves
        cnt = np.bincount(self.plate_sheaf[:self.n_plates], minlength=n)[:n] if self.n_plates else np.zeros(n, int)
        return {"sheaf": np.arange(n), "grain": self.sheaf_grain[:n].copy(), "variant": self.sheaf_variant[:n].copy(),
                "n_subunits": cnt.astype(np.int64)}

    # ----------------------------------------------------------------------------------
    def frame(self) -> GridFrame | None:
        g = self.grid
        return self._gathered_frame(
            {"phi": g.interior(self.phi).copy(), "c": g.interior(self.c).copy(),
             "grain_id": g.interior(self.ids).astype(np.float64),
             "driving_force": g.interior(self.driving_force_map()).copy()},
            {"phi": "1", "c": "mole fraction", "grain_id": "1", "driving_force": "J/m^3"})

    @property
    def fields(self) -> dict[str, np.ndarray]:
        return {"phi": self.phi, "ids": self.ids, "c": self.c, "dforce": self.dforce}

    _FIELDS = ("phi", "ids", "c", "labels", "base_ids")
    _TABLES = ("parent", "Q", "P", "active", "hit", "centre_ids", "plate_variant", "plate_step", "plate_stop",
               "plate_aspect", "plate_K", "plate_sheaf", "plate_normal_pred", "plate_centre", "sheaf_variant",
               "sheaf_grain", "counts")
    _RANGES = (("phi", -0.1, 1.1), ("c", -1e-6, 1.0))
    _SERIES = "history"  # the record's series (every analysis.record_every steps) and its columns
    _HIST = ("step", "time_s", "bainite_fraction", "x_austenite_mean", "x_ferrite_mean", "n_subunits", "n_growing",
             "carbon_rel_change")

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Global interior fields (gathered on rank 0), the sub-unit and sheaf tables."""
        out = {**self._gather_fields(), **{k: getattr(self, k) for k in self._TABLES}}
        out["grain_G"] = self.G
        out["scalars"] = np.array([self.n_plates, self.n_sheaves, self.n_boundary_nuclei], dtype=np.int64)
        out["carbon0"] = np.array([self.carbon0])
        return out

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore from a checkpoint written on any number of ranks."""
        self._load_fields(arrays)
        for k in self._TABLES:
            getattr(self, k)[...] = arrays[k]
        self.G = np.array(arrays["grain_G"])
        self.n_plates, self.n_sheaves, self.n_boundary_nuclei = (int(v) for v in arrays["scalars"])
        self.carbon0 = float(np.asarray(arrays["carbon0"])[0])
        self._init_tiles(self.tiles.wrap)

    def diagnostics(self) -> dict[str, float]:
        f, xa, xf = self.phase_compositions()
        return {"bainite_fraction": f, "x_austenite_mean": xa, "x_ferrite_mean": xf,
                "n_subunits": float(self.n_plates),
                "carbon_rel_change": self.total_carbon() / self.carbon0 - 1.0}

    def summary(self) -> dict:
        f, xa, xf = self.phase_compositions()
        n = self.n_plates
        return {
            "temperature_K": self.T, "x_mean": float(self.x_mean), "bainite_fraction": f,
            "x_austenite_mean": xa, "x_ferrite_mean": xf,
            "x_T0prime": float(self.db.t0(self.T, stored_energy=self.E)),
            "carbon_rel_change": self.total_carbon() / self.carbon0 - 1.0,
            "dt_s": float(self.dt), "dt_limit_phi_s": float(self.dt_limit_phi),
            "dt_limit_carbon_s": float(self.dt_limit_carbon), "driving_force_scale": float(self.S),
            "K_mean_J_m3": float(self.K), "aspect_ratio_mean_carbon": float(self.aspect0),
            "n_subunits": int(n), "n_sheaves": int(self.n_sheaves),
            "n_growing": int(self.active[self.n_grains + 1:self.n_grains + 1 + n].sum()),
            "boundary_trials": int(self.counts[0]), "boundary_nuclei": int(self.counts[1]),
            "autocatalytic_trials": int(self.counts[2]), "autocatalytic_nuclei": int(self.counts[3]),
        }

    def subunits(self) -> dict[str, np.ndarray]:
        """Per-sub-unit table: the martensite plate analysis plus sheaf, K at the
        nucleation site and the step growth stopped."""
        t = self.plates()
        n = self.n_plates
        for k in ("sigma_N_Pa", "tau_Pa"):
            t.pop(k, None)
        t["sheaf"] = self.plate_sheaf[:n].copy()
        t["K_site_J_m3"] = self.plate_K[:n].copy()
        t["stop_step"] = self.plate_stop[:n].copy()
        return t

    def tables(self) -> dict[str, dict[str, np.ndarray]]:
        out = {"history": self.record.table(self._SERIES),
               "subunits": self.subunits(), "sheaves": self.sheaves()}
        if self.n_plates:
            out["profiles"] = self.line_profiles(0)
        return out
