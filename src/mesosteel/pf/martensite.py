"""Single-order-parameter martensite phase-field model (thesis §3.3, App. D).

Evolution (Eq. 3.19 with the sign of the double-well term corrected, docs/thesis-notes.md §2.2)::

    φ_t = M_φ [ ε²∇²φ − (1/2ω) φ(1−φ)(1−2φ) − h′(φ) S g(∇φ) ],   h′ = 30φ²(1−φ)²

with ε² = 3λσ/1.1, ω = λ/(26.4σ), and the driving force of the cell's plate (Eq. 3.31 in
the sample frame, Eq. D-27 under applied stress)::

    g = ∇φᵀ Q_p ∇φ,   Q_p = A_pᵀ C_p A_p,   A_p = H R_k Gᵀ,
    C_p = diag((f₁+dK)/d − τ, (f₂+dK)/d − τ, (1+dK)/d − σ_N)   [J/m³]

H the lattice-correspondence matrix (App. D Table 1), R_k the cube rotation of the plate's
variant k, G = (SJγ) the orientation of its parent austenite grain (Euler angles),
1/d = (c/a)μπ/(4(1−σ_p)) with c/a from Eq. 3.33 (Eq. D-28 under stress).

**∇φ in g is the difference of φ per grid spacing** (dimensionless), the thesis'
phenomenological reading that makes the units of g J/m³ (docs/thesis-notes.md §2.4). ``S`` (case key
``phase_field.driving_force_scale``) is the documented scale of the driving force relative
to capillarity that the thesis does not print; S = (ℓ_g/Δx)² if ∇φ is made dimensionless
with a length ℓ_g instead of Δx. Without it (S = 1) no plate grows from the App. D seed
(docs/thesis-notes.md §2.9); the default S = 48 grows one across a 64³ grid in ~300 steps.

Ids (field ``grain_id``): 0 grain boundaries and domain faces, 1..n austenite grains,
n+1.. one id per plate. A plate grows only into its parent grain and only next to a cell
of its own id; it sees other ids as φ = 0 (see :mod:`mesosteel.pf.martensite_kernel`).

Time in s, lengths in m, energies in J/m³. Explicit Euler; the time step is
``run.dt_safety`` × the stability limit (:meth:`Martensite.stability_limit`).

Distributed runs (mpiexec, :mod:`mesosteel.parallel`): the grid is cut into slabs along x;
``phi``, ``ids``, ``dforce`` and ``labels`` hold this rank's planes (the whole grid on one
rank); the halos of φ and ids are exchanged each step while the interior planes are
updated; the plate tables, the random draws and every decision taken from the fields
(nucleation sites, fractions, plate moments) are the same on every rank, so the fields are
those of a serial run bit for bit (``docs/parallel.md``).
"""
from __future__ import annotations

import contextlib
from typing import Annotated, Literal

import numba
import numpy as np
from pydantic import Field, field_validator, model_validator

from ..config import CaseBase, StrictModel
from ..crystal import (
    ALLOYS,
    cube_rotations,
    euler_to_matrix,
    random_orientations,
    sample_frame_operator,
)
from ..errors import CaseError, ModelRangeError
from ..model import GridFrame, choose_dt
from ..parallel.comm import allreduce_array, get_comm
from . import martensite_theory as th
from .base import GridModel, kernel_threads
from .steel_input import SteelInput, martensite_start, steel_of
from .grid import Grid
from .martensite_kernel import boundary_cells, isotropic_weights, step_kernel, step_tiles, surviving
from .microstructure import slab_labels_and_ids
from .nucleation import seed_box, seed_profile
from .tiles import ActiveTiles

Matrix3 = list[list[float]]


# --------------------------------------------------------------------------------------
# configuration


class MartensiteGridConfig(StrictModel):
    """The ``[grid]`` section: a 3D grid; the domain faces are boundary cells (id 0)."""

    shape: list[int] = Field(description="cells along x, y, z (3 entries, each >= 9)")
    spacing: float | None = Field(None, gt=0, description="cell size Δx [m]; default 0.5 λ (thesis)")

    @field_validator("shape")
    @classmethod
    def _shape(cls, v):
        if len(v) != 3 or any(n < 9 for n in v):
            raise ValueError("expected 3 cell counts, each >= 9, e.g. [100, 100, 100]")
        return v


class MaterialConfig(SteelInput):
    """The ``[material]`` section: crystallography, elasticity and chemical driving force
    (K_J_m3, or K from binary Fe–C carbon_mole_fraction, or from a steel ``composition``)."""

    alloy: Literal[tuple(ALLOYS)] = Field("Fe-30Ni-0.3C", description="lattice-correspondence matrix of App. D Table 1")
    correspondence: Matrix3 | None = Field(None, description="3x3 matrix H overriding `alloy` (rows: plate axes)")
    poisson_ratio: float = Field(0.285, gt=0, lt=0.5, description="Poisson's ratio σ_p [-]")
    f1: float = Field(0.85, gt=0, lt=1, description="in-plane strain coefficient f₁ = f₂ [-]; thesis rounds (2−σ_p)/2 to 0.85")
    temperature_K: Annotated[float, Field(gt=0)] | Literal["Ms"] = Field(
        523.15, description="temperature [K] (shear modulus Eq. 3.32, thermodynamic K); 'Ms': the Ms of "
        "`composition` (mesosteel.thermo.Steel.martensite_start)")
    shear_modulus_Pa: float | None = Field(None, gt=0, description="shear modulus μ [Pa]; default Eq. 3.32 at temperature_K")
    K_J_m3: float | None = Field(-3.6e9, lt=0, description="chemical free-energy change K [J/m³], negative; "
                                 "set to none (omit, with carbon_mole_fraction) to compute it")
    carbon_mole_fraction: float | None = Field(None, gt=0, lt=0.2, description="carbon x: K from mesosteel.thermo "
                                               "(FeC().driving_force) at temperature_K [-]")
    molar_volume_m3: float = Field(7.1e-6, gt=0, description="molar volume converting J/mol to J/m³ [m³/mol]; "
                                   "1.0e-6 reproduces the thesis' numbers (docs/thesis-notes.md §1.4)")
    aspect_ratio: float | None = Field(None, gt=0, lt=1, description="c/a; default from Eq. 3.33 / D-28")

    @model_validator(mode="before")
    @classmethod
    def _k_computed(cls, data):
        # K comes from the thermodynamics: no default K (a resolved case then reloads)
        if isinstance(data, dict) and "K_J_m3" not in data and (
                data.get("composition") is not None or data.get("carbon_mole_fraction") is not None):
            data = {**data, "K_J_m3": None}
        return data

    @model_validator(mode="after")
    def _k(self):
        if self.carbon_mole_fraction is not None and "K_J_m3" in self.model_fields_set and self.K_J_m3 is not None:
            raise ValueError("give either material.K_J_m3 or material.carbon_mole_fraction, not both")
        if self.composition is not None and self.K_J_m3 is not None:
            raise ValueError("give either material.K_J_m3 or material.composition (K from the TDB), not both")
        if self.composition is not None and self.carbon_mole_fraction is not None:
            raise ValueError("give either material.carbon_mole_fraction (binary Fe-C) or material.composition, "
                             "not both")
        if self.temperature_K == "Ms" and self.composition is None:
            raise ValueError("material.temperature_K = 'Ms' needs material.composition (the steel whose Ms it is)")
        return self


class PhaseFieldConfig(StrictModel):
    """The ``[phase_field]`` section."""

    mobility: float = Field(100.0, gt=0, description="phase-field mobility M_φ [m³/(J s)]")
    interface_energy_J_m2: float = Field(0.6, gt=0, description="interface energy σ [J/m²]")
    half_thickness_m: float = Field(14.3e-9, gt=0, description="interface half-thickness λ [m]")
    driving_force_scale: float = Field(48.0, gt=0, description="S: scale of the driving force g relative to "
                                       "capillarity [-] (docs/thesis-notes.md §2.9; S = (ℓ_g/Δx)²)")
    stencil: Literal["isotropic", "central"] = Field("isotropic", description="27-point isotropic stencils, or "
                                                     "2-point gradient / 7-point Laplacian")
    claim_threshold: float = Field(1e-3, ge=0, lt=1, description="φ of a plate cell above which its austenite "
                                   "neighbours join the plate [-]")
    gradient_bound: float = Field(0.5, gt=0, le=2, description="largest |∇φ| per cell assumed by the stability limit [-]")
    active_tiles: bool = Field(True, description="update only the tiles that can change (the same bits as the dense "
                               "update, mesosteel.pf.tiles); false: every cell every step")
    tile_cells: int = Field(8, ge=2, le=64, description="edge of a tile [cells] when active_tiles is on")


class GrainsConfig(StrictModel):
    """The ``[microstructure]`` section: austenite grains (Voronoi)."""

    grains: int = Field(1, ge=1, description="number of austenite grains")
    coordinates: Literal["cells", "fraction"] = Field(
        "cells", description="unit of grain_seeds and nucleation.seeds positions: cell indices (cell i has its "
        "centre at i) or fractions of the domain (0.5 = the centre), so that a case scales with grid.shape")
    grain_seeds: list[list[float]] | None = Field(None, description="Voronoi seed points in cell coordinates; default random")
    orientations: list[list[float]] | Literal["random"] = Field(
        "random", description="Bunge Euler angles (φ1, Φ, φ2) [rad] per grain, or 'random'")


class SeedConfig(StrictModel):
    """One ``[[nucleation.seeds]]`` entry: an App. D nucleus."""

    position: list[float] = Field(description="centre in cell coordinates (cell i has its centre at i)")
    variant: int | Literal["random", "best"] = Field("random", description="1..24, 'random', or 'best' (largest "
                                                     "interaction U with the applied stress)")
    step: int = Field(0, ge=0, description="step at which the nucleus is placed")

    @field_validator("variant")
    @classmethod
    def _variant(cls, v):
        if isinstance(v, int) and not 1 <= v <= 24:
            raise ValueError("variant must be 1..24, 'random' or 'best'")
        return v


class NucleationConfig(StrictModel):
    """The ``[nucleation]`` section: given nuclei and/or random ones on boundary cells."""

    seeds: list[SeedConfig] = Field(default_factory=list, description="nuclei at given points")
    boundary_every: int | None = Field(None, ge=1, description="steps between nuclei at random boundary (id 0) cells")
    boundary_max: int = Field(0, ge=0, description="maximum number of random boundary nuclei")
    boundary_start: int = Field(0, ge=0, description="step of the first random boundary nucleus")
    boundary_variant: Literal["random", "best"] = Field("random", description="variant of random nuclei")


class StressConfig(StrictModel):
    """The ``[stress]`` section: applied stress (Eqs 3.34–3.36, D-26–D-28)."""

    sigma_Pa: Matrix3 = Field([[0.0] * 3] * 3, description="applied stress tensor in the sample frame [Pa]")
    tau: Literal[th.TAU_CHOICES] = Field("resolved_shear", description="τ on the habit plane: 'resolved_shear' "
                                         "(s·σ·n) or 'in_plane_normal' (s·σ·s)")
    self_consistent: bool = Field(True, description="re-solve c/a per plate with Eq. D-28 (thesis); else keep "
                                  "the unstressed c/a")

    @field_validator("sigma_Pa")
    @classmethod
    def _sym(cls, v):
        a = np.asarray(v, dtype=float)
        if a.shape != (3, 3) or not np.allclose(a, a.T):
            raise ValueError("expected a symmetric 3x3 tensor")
        return v


class AnalysisConfig(StrictModel):
    """The ``[analysis]`` section."""

    record_every: int = Field(100, ge=1, description="steps between records of the martensite volume fraction")


class MartensiteConfig(CaseBase):
    model: Literal["martensite"] = "martensite"
    grid: MartensiteGridConfig
    material: MaterialConfig = Field(default_factory=MaterialConfig)
    phase_field: PhaseFieldConfig = Field(default_factory=PhaseFieldConfig)
    microstructure: GrainsConfig = Field(default_factory=GrainsConfig)
    nucleation: NucleationConfig = Field(default_factory=NucleationConfig)
    stress: StressConfig = Field(default_factory=StressConfig)
    analysis: AnalysisConfig = Field(default_factory=AnalysisConfig)


def _sym6(Q):
    return np.array([Q[0, 0], Q[1, 1], Q[2, 2], Q[0, 1], Q[0, 2], Q[1, 2]])


# --------------------------------------------------------------------------------------
# model


class Martensite(GridModel):
    """Martensite plates growing in polycrystalline austenite (see the module docstring).

    State: ``phi``, ``ids``, ``dforce`` (padded arrays of this rank's slab), ``labels``
    (Voronoi grain of each interior cell of the slab), the plate tables (``parent``, ``Q``,
    ``plate_*``: the same on every rank) and the counters ``n_plates``,
    ``n_boundary_nuclei``.
    """

    Config = MartensiteConfig
    time_unit = "s"
    #: slab arrays saved in checkpoints (global interior arrays there)
    _FIELDS = ("phi", "ids", "labels")
    #: plate tables saved in checkpoints (the same on every rank)
    _TABLES = ("parent", "Q", "plate_variant", "plate_step", "plate_aspect", "plate_sigma_N", "plate_tau",
               "plate_normal_pred", "plate_centre")

    def __init__(self, case: MartensiteConfig):
        super().__init__(case)
        mat, pf, ms = case.material, case.phase_field, case.microstructure
        lam, sig = pf.half_thickness_m, pf.interface_energy_J_m2
        self.dx = case.grid.spacing if case.grid.spacing is not None else 0.5 * lam
        # ghosts are constants (φ 0, id −1), never filled: "noflux" only decides that the
        # x slabs do not wrap around; halos come from the neighbouring ranks
        self.grid = self._slab_grid(case)
        self.grid.check_memory(6)
        self.eps2 = 3 * lam * sig / 1.1          # J/m
        self.omega = lam / (26.4 * sig)           # m³/J
        self.a_lap = self.eps2 / self.dx**2       # J/m³ (Laplacian in grid units)
        self.a_well = 1.0 / (2.0 * self.omega)    # J/m³
        self.S = pf.driving_force_scale
        self.stencil = 0 if pf.stencil == "isotropic" else 1

        # --- material -----------------------------------------------------------------
        self.H = np.array(mat.correspondence if mat.correspondence is not None else ALLOYS[mat.alloy], dtype=float)
        if self.H.shape != (3, 3) or abs(np.linalg.det(self.H)) < 1e-6:
            raise CaseError("material.correspondence: expected an invertible 3x3 matrix")
        self.steel = steel_of(mat)
        self.T = martensite_start(self.steel) if mat.temperature_K == "Ms" else float(mat.temperature_K)
        self.mu = mat.shear_modulus_Pa if mat.shear_modulus_Pa is not None else th.shear_modulus(self.T)
        self.K = self._chemical_K(mat)
        try:
            self.aspect0 = mat.aspect_ratio if mat.aspect_ratio is not None else th.aspect_ratio(
                self.K, self.mu, mat.poisson_ratio, mat.f1)
        except ValueError as exc:
            raise CaseError(f"material.K_J_m3 = {self.K:g}: {exc}; use a more negative K") from None
        self.sigma = np.array(case.stress.sigma_Pa, dtype=float)
        uses_best = case.nucleation.boundary_variant == "best" and case.nucleation.boundary_every
        if not np.any(self.sigma) and (uses_best or any(s.variant == "best" for s in case.nucleation.seeds)):
            raise CaseError("nucleation: variant = 'best' picks the largest interaction with the applied stress; "
                            "set stress.sigma_Pa or use 'random' or a variant number")

        # --- microstructure -------------------------------------------------------------
        ids = self._build_grains(ms)

        # --- plates: table sized for every nucleus the case can make ---------------------
        nuc = case.nucleation
        self.max_plates = len(nuc.seeds) + (nuc.boundary_max if nuc.boundary_every else 0)
        n_ids = self.n_grains + 1 + self.max_plates
        self.parent = np.full(n_ids, -1, dtype=np.int64)
        self.Q = np.zeros((n_ids, 6))
        self.plate_variant = np.zeros(self.max_plates, dtype=np.int64)
        self.plate_step = np.zeros(self.max_plates, dtype=np.int64)
        self.plate_aspect = np.zeros(self.max_plates)
        self.plate_sigma_N = np.zeros(self.max_plates)
        self.plate_tau = np.zeros(self.max_plates)
        self.plate_normal_pred = np.zeros((self.max_plates, 3))
        self.plate_centre = np.zeros((self.max_plates, 3))
        self.n_plates = 0
        self.n_boundary_nuclei = 0

        # --- arrays ----------------------------------------------------------------------
        self.phi = self.grid.zeros()
        self.ids = np.full(self.grid.padded_shape, -1, dtype=np.int64)
        self.ids[1:-1, 1:-1, 1:-1] = ids
        self._phi2 = self.phi.copy()
        self._ids2 = self.ids.copy()
        self.dforce = self.grid.zeros()
        self.w = isotropic_weights()
        self.record.declare(self._SERIES, self._HIST, ints=("step", "n_plates"), legacy=("history", "columns"))

        # --- time step -------------------------------------------------------------------
        self.dt_limit = self.stability_limit()
        self.dt = choose_dt(case.run.dt, self.dt_limit, case.run.dt_safety, what="the martensite phase-field equation")
        self._init_tiles()
        self._nucleate(0)

    # ----------------------------------------------------------------------------------
    def _slab_grid(self, case, boundary: str = "noflux") -> Grid:
        """The run's grid, cut into x slabs over the ranks; a CaseError for a subclass that
        runs on one rank only (``distributed = False``: the CUDA models) under mpiexec."""
        comm = get_comm()
        if comm.size > 1 and not type(self).distributed:
            raise CaseError(f"{type(self).__name__} runs on one rank; remove mpiexec/--ranks or use "
                            "run.backend = 'cpu'")
        return Grid(case.grid.shape, self.dx, boundary, comm=comm)

    def _build_grains(self, ms) -> np.ndarray:
        """Voronoi austenite grains of ``[microstructure]`` (seeds and orientations given or
        drawn from ``self.rng``, in that order); sets ``n_grains``, ``G`` (orientation by
        grain id, 0 unused) and ``labels`` (this rank's planes); returns the interior ids of
        this rank's planes, 0 on boundaries."""
        shape = self.grid.global_shape
        n = ms.grains
        if ms.grain_seeds is not None:
            seeds = np.asarray(ms.grain_seeds, dtype=float)
            if seeds.shape != (n, 3):
                raise CaseError(f"microstructure.grain_seeds: expected {n} points of 3 coordinates")
            seeds = self._to_cells(seeds)
        else:
            seeds = self.rng.random((n, 3)) * np.array(shape)
        if ms.orientations == "random":
            G = random_orientations(self.rng, n)
        else:
            e = np.asarray(ms.orientations, dtype=float)
            if e.shape != (n, 3):
                raise CaseError(f"microstructure.orientations: expected {n} triples of Euler angles [rad] or 'random'")
            G = euler_to_matrix(e)
        self.n_grains = n
        self.G = np.concatenate([np.eye(3)[None], G])  # index by grain id (0 unused)
        # Voronoi grain of every cell of this slab (boundaries included) and the ids
        self.labels, ids = slab_labels_and_ids(shape, seeds, self.grid.i0, self.grid.shape[0])
        return ids

    def _to_cells(self, pos) -> np.ndarray:
        """Positions in the case's unit (microstructure.coordinates) → cell coordinates."""
        pos = np.asarray(pos, dtype=float)
        if self.case.microstructure.coordinates == "fraction":
            return pos * np.array(self.grid.global_shape) - 0.5
        return pos

    # --- values at global cells (the same on every rank) ---------------------------------
    def _global_cell(self, pos) -> tuple[int, int, int]:
        """The cell nearest to ``pos`` (cell coordinates), clipped to the grid."""
        return tuple(int(v) for v in np.clip(np.rint(pos).astype(int), 0, np.array(self.grid.global_shape) - 1))

    def _value_at(self, interior: np.ndarray, cell):
        """``interior[cell]`` at global ``cell`` of a slab array (an interior view or
        ``labels``), sent by the rank that owns the cell to every rank."""
        g = self.grid
        i = int(cell[0]) - g.i0
        v = interior[(i, int(cell[1]), int(cell[2]))].item() if 0 <= i < g.shape[0] else None
        return v if self.comm.size == 1 else self.comm.bcast(v, root=g.owner(int(cell[0])))

    def _list_offset(self, local_flat: np.ndarray) -> tuple[int, int]:
        """For cells listed by flat index into this slab's interior (C order): their
        number on all ranks and this rank's offset in the global list (the lists of the
        ranks in rank order are the C-order list of the whole grid)."""
        counts = [int(local_flat.size)] if self.comm.size == 1 else self.comm.allgather(int(local_flat.size))
        return sum(counts), sum(counts[:self.comm.rank])

    def _list_cells(self, local_flat: np.ndarray, offset: int, ks) -> np.ndarray:
        """Global cells (len(ks), 3) of entries ``ks`` of the global list of
        :meth:`_list_offset`, each from the rank that holds it (collective)."""
        ks = np.asarray(ks, dtype=np.int64)
        out = np.zeros((ks.size, 3), dtype=np.int64)
        mine = (ks >= offset) & (ks < offset + local_flat.size)
        if mine.any():
            out[mine] = np.column_stack(np.unravel_index(local_flat[ks[mine] - offset], self.grid.shape))
            out[mine, 0] += self.grid.i0
        return allreduce_array(self.comm, out)  # one owner per entry, zeros elsewhere: exact

    def _first_index(self, index_local: int | None) -> int | None:
        """The smallest of the ranks' indices (None: none on that rank)."""
        if self.comm.size == 1:
            return index_local
        got = [v for v in self.comm.allgather(index_local) if v is not None]
        return min(got) if got else None

    def _chemical_K(self, mat) -> float:
        if self.steel is not None:
            K = float(self.steel.driving_force(self.steel.x_c, self.T, molar_volume=mat.molar_volume_m3))
            if not K < 0:
                raise CaseError(f"material.composition: K = {K:g} J/m3 >= 0 at {self.T:.2f} K, martensite cannot "
                                "form; lower the temperature (or temperature_K = 'Ms')")
            return K
        if mat.carbon_mole_fraction is None:
            if mat.K_J_m3 is None:
                raise CaseError("material.K_J_m3: missing; give K [J/m3] or material.carbon_mole_fraction")
            return float(mat.K_J_m3)
        try:
            from ..thermo import FeC  # optional: written in parallel (lazy import)
        except ImportError as exc:
            raise CaseError(f"material.carbon_mole_fraction needs mesosteel.thermo ({exc}); give material.K_J_m3 instead") from None
        K = float(FeC().driving_force(mat.carbon_mole_fraction, mat.temperature_K, molar_volume=mat.molar_volume_m3))
        if not K < 0:
            raise CaseError(f"material.carbon_mole_fraction = {mat.carbon_mole_fraction}: K = {K:g} J/m3 >= 0 at "
                            f"{mat.temperature_K} K, martensite cannot form; lower the carbon or the temperature")
        return K

    def stability_limit(self) -> float:
        """Explicit-Euler limit of dt [s].

        In units of 1/(M_φ ε²/Δx²): min of 2/λ_L (λ_L the largest eigenvalue of the
        Laplacian stencil: 52/9 isotropic, 12 for 7-point) and 1/v, v the largest speed
        [cells per unit] of the driving term linearised in ∇φ,
        v = 2·max h′·S·max|eig Q|·|∇φ|_max / (ε²/Δx²), with |∇φ|_max =
        ``phase_field.gradient_bound`` per cell. The driving-term bound shrinks as 1/S.
        """
        lam_L = 52.0 / 9.0 if self.stencil == 0 else 12.0
        # the largest |C| any plate of this case can have: every variant of every grain
        # (the stressed coefficients depend on both through σ_N, τ and Eq. D-28)
        if np.any(self.sigma):
            c = max(np.abs(self._coefficients(A)[0]).max()
                    for g in range(1, self.n_grains + 1) for A in self.variant_operators(g))
        else:
            c = np.abs(self._coefficients_unstressed()).max()
        q = c * np.linalg.norm(self.H, 2) ** 2 / self.a_lap
        v = 2.0 * (30.0 / 16.0) * self.S * q * self.case.phase_field.gradient_bound
        tau = min(2.0 / lam_L, 1.0 / v)
        return tau / (self.case.phase_field.mobility * self.a_lap)

    def _coefficients(self, A):
        """(diag C [J/m³], c/a, σ_N, τ) of a plate with sample-frame operator A."""
        mat, st = self.case.material, self.case.stress
        sN, t = th.resolved_stress(A, self.sigma, st.tau)
        sN, t = float(sN), float(t)
        r = self.aspect0
        if np.any(self.sigma) and st.self_consistent and mat.aspect_ratio is None:
            try:
                r = th.aspect_ratio(self.K, self.mu, mat.poisson_ratio, mat.f1, sN, t)
            except ValueError:
                r = self.aspect0  # no consistent shape: keep the unstressed c/a (documented)
        c = th.plate_coefficients(self.K, self.mu, r, mat.poisson_ratio, mat.f1, sN, t)
        return c, r, sN, t

    def variant_operators(self, grain: int) -> np.ndarray:
        """The 24 sample-frame operators A_k = H R_k Gᵀ of grain ``grain`` (24, 3, 3)."""
        return sample_frame_operator(self.G[grain], self.H[None] @ cube_rotations())

    def _choose_variant(self, grain: int, how) -> int:
        if isinstance(how, int):
            return how
        if how == "best":
            sN, t = th.resolved_stress(self.variant_operators(grain), self.sigma, self.case.stress.tau)
            return int(np.argmax(th.interaction_energy(sN, t))) + 1
        return int(self.rng.integers(1, 25))

    def add_plate(self, centre, grain: int, variant: int) -> int:
        """Place an App. D nucleus of ``variant`` (1..24) in ``grain`` at ``centre`` (cell
        coordinates); returns its id. Cells of the grain within 4 cells take the plate's id
        and φ = max(φ, seed); boundary cells within 1 cell (the nucleus core) too."""
        if self.n_plates >= self.max_plates:
            raise RuntimeError("plate table full")
        p = self.n_plates
        pid = self.n_grains + 1 + p
        A = self.variant_operators(grain)[variant - 1]
        c, r, sN, t = self._coefficients(A)
        Qm = th.quadratic_form(A, c)
        self.Q[pid] = _sym6(Qm)
        self.parent[pid] = grain
        self.plate_variant[p] = variant
        self.plate_step[p] = self.step
        self.plate_aspect[p] = r
        self.plate_sigma_N[p] = sN
        self.plate_tau[p] = t
        self.plate_centre[p] = centre
        # the predicted normal of the unstressed plate (docs/thesis-notes.md §2.7): eigenvector of Q with the
        # eigenvalue of smallest magnitude
        self.plate_normal_pred[p] = th.predicted_normal(th.quadratic_form(A, self._coefficients_unstressed()))
        self._place_seed(centre, grain, pid)
        self.n_plates += 1
        return pid

    def _place_seed(self, centre, grain: int, pid: int) -> None:
        """Write the App. D seed of plate ``pid`` at ``centre`` (global cell coordinates)
        into this rank's planes: cells of ``grain`` within 4 cells take id ``pid`` and
        φ = max(φ, seed); boundary cells of that grain within 1 cell (the core) too."""
        g = self.grid
        sl, rr = seed_box(g.global_shape, centre)
        a, b = max(sl[0].start, g.i0), min(sl[0].stop, g.i0 + g.shape[0])
        if a >= b:
            return
        rr = rr[a - sl[0].start:b - sl[0].start]
        loc = (slice(a - g.i0, b - g.i0), sl[1], sl[2])
        inner = tuple(slice(s.start + 1, s.stop + 1) for s in loc)
        ids = self.ids[inner]
        phi = self.phi[inner]
        prof = seed_profile(rr)
        take = (prof > 0) & ((ids == grain) | ((ids == 0) & (rr <= 1.0) & (self.labels[loc] == grain)))
        ids[take] = pid
        phi[take] = np.maximum(phi[take], prof[take])
        self.tiles.mark_box([t.start for t in loc], [t.stop for t in loc])

    def _coefficients_unstressed(self):
        mat = self.case.material
        return th.plate_coefficients(self.K, self.mu, self.aspect0, mat.poisson_ratio, mat.f1)

    def _nucleate(self, step: int) -> None:
        """Place the nuclei scheduled for ``step``."""
        nuc = self.case.nucleation
        for s in nuc.seeds:
            if s.step == step:
                pos = self._to_cells(s.position)
                if len(pos) != 3:
                    raise CaseError(f"nucleation.seeds.position = {s.position}: expected 3 coordinates")
                grain = int(self._value_at(self.labels, self._global_cell(pos)))
                self.add_plate(pos, grain, self._choose_variant(grain, s.variant))
        if (nuc.boundary_every and self.n_boundary_nuclei < nuc.boundary_max and step >= nuc.boundary_start
                and (step - nuc.boundary_start) % nuc.boundary_every == 0):
            found = self._random_boundary_cell()
            if found is not None:
                cell, grain = found
                self.add_plate(np.array(cell, dtype=float), grain, self._choose_variant(grain, nuc.boundary_variant))
                self.n_boundary_nuclei += 1

    def _random_boundary_cell(self, tries: int = 200):
        """(global cell, its Voronoi grain) of a random boundary cell (id 0) with an
        untransformed neighbour of its own grain; None if ``tries`` draws find none.

        The draws pick from the boundary cells of the whole grid in global C order, the
        same numbers on every rank: all ``tries`` are drawn, the rank owning each drawn
        cell tests it, and the generator is rewound to just after the first success (the
        state a serial loop stopping there leaves)."""
        g = self.grid
        g.exchange(self.ids)  # the neighbour test reads the halo planes
        ids = g.interior(self.ids)
        # the boundary cells (id 0) in C order: cells leave id 0 only where a seed covers
        # them, so the list of the last call, filtered, is the list of a fresh scan (a
        # release or an outside write drops it: ``_boundary_list = None``)
        if self._boundary_list is None:
            self._boundary_list = boundary_cells(self.ids)
        else:
            self._boundary_list = surviving(self.ids, self._boundary_list)
        cand = self._boundary_list
        total, off = self._list_offset(cand)
        if total == 0:
            return None
        state = self.rng.bit_generator.state
        ks = [int(self.rng.integers(total)) for _ in range(tries)]
        first = None
        for t, kk in enumerate(ks):
            if off <= kk < off + cand.size:
                cell = np.unravel_index(int(cand[kk - off]), ids.shape)
                i, j, k = (c + 1 for c in cell)
                if np.any(self.ids[i - 1:i + 2, j - 1:j + 2, k - 1:k + 2] == self.labels[cell]):
                    first = t
                    break
        first = self._first_index(first)
        if first is None:
            return None
        self.rng.bit_generator.state = state
        for _ in range(first + 1):
            self.rng.integers(total)
        cell = tuple(int(v) for v in self._list_cells(cand, off, [ks[first]])[0])
        return cell, int(self._value_at(self.labels, cell))

    # ----------------------------------------------------------------------------------
    @contextlib.contextmanager
    def stepping(self):
        """A batch of steps: the step-0 record, the tiles rescanned (:meth:`_resume_tiles`),
        one thread on small grids (pf.base)."""
        if self.step == 0 and not self.record.n_rows(self._SERIES):
            self._record()
        self._resume_tiles()
        with kernel_threads(self.grid.n_cells):
            self._most_threads = numba.get_num_threads()
            yield

    def stepped(self) -> None:
        if self.step % self.case.analysis.record_every == 0:
            self._record()

    def _tile_threads(self) -> None:
        """Refresh the active tiles and size the thread count to them (active tiles only)."""
        if self.case.phase_field.active_tiles:
            self.tiles.refresh()
            n = self.tiles.threads(self._most_threads)
            if n != numba.get_num_threads():
                numba.set_num_threads(n)

    def take_step(self, dt: float) -> None:
        g = self.grid
        pf = self.case.phase_field
        T = self.tiles

        def update(i_lo, i_hi, tiles):
            args = (self.phi, self.ids, self._phi2, self._ids2, self.dforce, self.parent, self.Q, self.n_grains,
                    self.w, self.stencil, self.a_lap, self.a_well, self.S, pf.mobility, dt,
                    pf.claim_threshold, i_lo, i_hi)
            if tiles is None:
                step_kernel(*args)
            else:
                step_tiles(tiles, tiles.size, T.size, T.changed.reshape(-1), *args)

        if self.step > 0:
            self._nucleate(self.step)
        self._tile_threads()
        # halos of φ and ids in flight while the planes that need none are updated
        self._overlap_tiles(g.exchange_begin(self.phi) + g.exchange_begin(self.ids), update,
                            {"phi": self.phi, "ids": self.ids})
        self.phi, self._phi2 = self._phi2, self.phi
        self.ids, self._ids2 = self._ids2, self.ids

    # --- active tiles (mesosteel.pf.tiles) ---------------------------------------------
    #: (current, other) buffer pairs of the stepped fields, by attribute name
    _BUFFERS = (("phi", "_phi2"), ("ids", "_ids2"))

    #: split tile flags for φ and a second field (:mod:`mesosteel.pf.tiles`)
    _SPLIT_TILES = False

    def _init_tiles(self, wrap=(False, False, False)) -> None:
        """Tile flags of this slab (all changed: the first step is dense)."""
        self.tiles = ActiveTiles(self.grid.shape, self.case.phase_field.tile_cells, wrap, self._SPLIT_TILES)
        self._boundary_list = None

    def _resume_tiles(self) -> None:
        """Before a stretch of steps: flag the tiles where a write from outside the step
        (a test, an analysis tool) left the two buffers different, and rescan the boundary
        cells; O(cells) once per :meth:`advance` call."""
        self._boundary_list = None
        if self.case.phase_field.active_tiles:
            self.tiles.mark_differences([(getattr(self, a), getattr(self, b)) for a, b in self._BUFFERS])

    def _overlap_tiles(self, reqs: list, update, halos: dict[str, np.ndarray]) -> None:
        """:meth:`GridModel.overlap` with the tile list: ``update(i_lo, i_hi, tiles)``
        (``tiles`` None: dense). The planes next to a halo are updated on the active tiles
        and on those whose halo changed since the last step."""
        g = self.grid
        nx = g.shape[0]
        T = self.tiles if self.case.phase_field.active_tiles else None
        if not g.distributed:
            update(1, nx + 1, None if T is None else T.tiles)
            return
        update(2, nx, None if T is None else T.tiles)
        g.fill_end(reqs)
        update(1, 2, None if T is None else T.halo_tiles(halos, 0))
        update(nx, nx + 1, None if T is None else T.halo_tiles(halos, 1))

    #: the record's series (every ``analysis.record_every`` steps) and its columns
    _SERIES = "volume_fraction"
    _HIST = ("step", "time_s", "martensite_fraction", "n_plates")

    def _record(self) -> None:
        self.record.add(self._SERIES, (self.step, self.time, self.martensite_fraction(), self.n_plates))

    def martensite_fraction(self) -> float:
        """Fraction of the cells with φ > 0.5 (a count: exact on any number of ranks)."""
        n = np.array([np.count_nonzero(self.grid.interior(self.phi) > 0.5)], dtype=np.int64)
        return float(allreduce_array(self.comm, n)[0]) / self.grid.n_cells_global

    # ----------------------------------------------------------------------------------
    def _gathered_frame(self, fields: dict[str, np.ndarray], units: dict[str, str]) -> GridFrame | None:
        """A frame of interior slab arrays, gathered on rank 0 (None on the others)."""
        g = self.grid
        fields = {k: g.gather(np.ascontiguousarray(v)) for k, v in fields.items()}
        if self.comm.rank != 0:
            return None
        return GridFrame(fields=fields, spacing=(self.dx,) * 3, length_unit="m", units=units)

    def frame(self) -> GridFrame | None:
        g = self.grid
        return self._gathered_frame(
            {"phi": g.interior(self.phi).copy(), "grain_id": g.interior(self.ids).astype(np.float64),
             "driving_force": g.interior(self.dforce).copy()},
            {"phi": "1", "grain_id": "1", "driving_force": "J/m^3"})

    def _slab(self, name: str) -> np.ndarray:
        """Interior view of slab array ``name`` (``labels`` has no ghosts)."""
        a = getattr(self, name)
        return a if a.shape == self.grid.shape else self.grid.interior(a)

    def _gather_fields(self) -> dict[str, np.ndarray]:
        """The ``_FIELDS`` as global interior arrays (on rank 0; collective)."""
        return {k: self.grid.gather(np.ascontiguousarray(self._slab(k))) for k in self._FIELDS}

    def _load_fields(self, arrays: dict[str, np.ndarray]) -> None:
        """This rank's planes of the global ``_FIELDS`` (interior arrays; padded arrays of
        checkpoints written before the distributed version are accepted too)."""
        g = self.grid
        for k in self._FIELDS:
            glob = np.asarray(arrays[k])
            if glob.shape == tuple(n + 2 for n in g.global_shape):
                glob = glob[1:-1, 1:-1, 1:-1]
            if glob.shape != tuple(g.global_shape):
                raise ValueError(f"checkpoint field {k} has shape {glob.shape}, expected {tuple(g.global_shape)}")
            self._slab(k)[...] = g.scatter(glob)

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Global interior fields (gathered on rank 0) and the plate tables."""
        return {
            **self._gather_fields(), **{k: getattr(self, k) for k in self._TABLES},
            "counters": np.array([self.n_plates, self.n_boundary_nuclei], dtype=np.int64),
            "grain_G": self.G,
        }

    def load_state_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore from a checkpoint written on any number of ranks."""
        self._load_fields(arrays)
        for name in self._TABLES:
            getattr(self, name)[...] = arrays[name]
        self.G = np.array(arrays["grain_G"])
        self.n_plates, self.n_boundary_nuclei = (int(v) for v in arrays["counters"])
        self._init_tiles(self.tiles.wrap)

    @property
    def fields(self) -> dict[str, np.ndarray]:
        """The padded slab fields (for :meth:`GridModel.check`)."""
        return {"phi": self.phi, "ids": self.ids, "dforce": self.dforce}

    #: (field, low, high) ranges checked by :meth:`check`
    _RANGES = (("phi", -0.1, 1.1),)

    def check(self) -> None:
        """Finite fields and tables, and the fields within ``_RANGES`` (φ in [−0.1, 1.1]:
        an explicit step beyond its stability limit overshoots first); the same error on
        every rank, naming the global cell."""
        super().check()  # NaN/Inf of the fields (GridModel: global cell, every rank)
        for name in self._TABLES:  # the same on every rank
            a = getattr(self, name)
            if a.dtype.kind == "f" and not np.isfinite(a).all():
                idx = np.unravel_index(int(np.argmax(~np.isfinite(a))), a.shape)
                raise ModelRangeError(name, idx, self.step, value=float(a[idx]))
        bad_info = None
        for name, lo, hi in self._RANGES:
            v = self.grid.interior(getattr(self, name))
            bad = (v < lo) | (v > hi)
            if bad.any():
                idx = list(np.unravel_index(int(np.argmax(bad)), v.shape))
                val = float(v[tuple(idx)])
                idx[0] += self.grid.i0
                bad_info = (name, tuple(int(i) for i in idx), f"left [{lo:g}, {hi:g}]", val)
                break
        if self.comm.size > 1:
            bad_info = next((b for b in self.comm.allgather(bad_info) if b is not None), None)
        if bad_info is not None:
            name, idx, what, val = bad_info
            raise ModelRangeError(name, idx, self.step, what=what, value=val)

    def diagnostics(self) -> dict[str, float]:
        return {"martensite_fraction": self.martensite_fraction(), "n_plates": float(self.n_plates)}

    # ----------------------------------------------------------------------------------
    def plates(self) -> dict[str, np.ndarray]:
        """Per-plate analysis (see :func:`mesosteel.pf.martensite_analysis.analyse_plates`)."""
        from .martensite_analysis import analyse_plates

        return analyse_plates(self)

    def summary(self) -> dict:
        t = self.plates()
        grown = t["volume_cells"] > 0
        out = {
            "dt_s": float(self.dt), "dt_limit_s": float(self.dt_limit), "driving_force_scale": float(self.S),
            "K_J_m3": float(self.K), "shear_modulus_Pa": float(self.mu), "aspect_ratio_input": float(self.aspect0),
            "temperature_K": float(self.T),
            "martensite_fraction": self.martensite_fraction(), "n_plates": int(self.n_plates),
            "n_plates_grown": int(np.count_nonzero(t["volume_cells"] > 100)),
        }
        if grown.any():
            ang = t["normal_angle_deg"][grown]
            out["max_normal_angle_deg"] = float(np.nanmax(ang))
            out["mean_measured_aspect_ratio"] = float(np.nanmean(t["aspect_ratio"][grown]))
        return out

    def tables(self) -> dict[str, dict[str, np.ndarray]]:
        return {"plates": self.plates(),
                "volume_fraction": self.record.table(self._SERIES)}
