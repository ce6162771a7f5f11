"""Particles as a structure of arrays (one contiguous float64/int array per quantity).

Positions and velocities always have three components (unused ones are zero), so the
same Numba kernels serve 1D, 2D and 3D; :meth:`Particles.positions` gives the (N, d)
view for output. Kinds: 0 fluid (moves), 1 fixed (takes part in every sum, does not
move), 2 virtual (wall particles that only repel; ``fluid_type = -1``).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

FLUID, FIXED, VIRTUAL = 0, 1, 2

#: the codes of the ``kind`` attribute of particle outputs (rigid: :data:`mesosteel.sph.bodies.RIGID`)
PARTICLE_KINDS = {0: "fluid", 1: "fixed", 2: "virtual", 3: "rigid"}


@dataclass
class Particles:
    """SPH particles, SI units: ``position`` [m] and ``velocity`` [m/s] of shape (N, 3);
    ``mass`` [kg; per unit area in 2D, per unit cross-section in 1D], ``density`` [kg/m^3], ``pressure`` [Pa], ``internal_energy`` [J/kg], ``temperature``
    [K], ``entropy`` [J/(kg K)], ``sound_speed`` [m/s]; ``fluid_type`` (index into the
    fluid table, −1 for virtual particles) and ``kind`` (0 fluid, 1 fixed, 2 virtual)."""

    dim: int
    position: np.ndarray
    velocity: np.ndarray
    mass: np.ndarray
    density: np.ndarray
    internal_energy: np.ndarray
    fluid_type: np.ndarray
    kind: np.ndarray
    pressure: np.ndarray | None = None
    temperature: np.ndarray | None = None
    entropy: np.ndarray | None = None
    sound_speed: np.ndarray | None = None

    def __post_init__(self):
        n = self.position.shape[0]
        self.position = np.ascontiguousarray(self.position, dtype=np.float64)
        self.velocity = np.ascontiguousarray(self.velocity, dtype=np.float64)
        if self.position.shape != (n, 3) or self.velocity.shape != (n, 3):
            raise ValueError("position and velocity must have shape (N, 3)")
        for name in ("mass", "density", "internal_energy"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float64))
        for name in ("pressure", "temperature", "entropy", "sound_speed"):
            if getattr(self, name) is None:
                setattr(self, name, np.zeros(n))
        self.fluid_type = np.ascontiguousarray(self.fluid_type, dtype=np.int64)
        self.kind = np.ascontiguousarray(self.kind, dtype=np.int8)
        for f in fields(self):
            a = getattr(self, f.name)
            if isinstance(a, np.ndarray) and a.shape[0] != n:
                raise ValueError(f"{f.name} has {a.shape[0]} entries, expected {n}")

    @property
    def n(self) -> int:
        return int(self.position.shape[0])

    @property
    def fixed(self) -> np.ndarray:
        """Boolean mask of the fixed particles."""
        return self.kind == FIXED

    @property
    def virtual(self) -> np.ndarray:
        """Boolean mask of the virtual (wall) particles."""
        return self.kind == VIRTUAL

    def positions(self) -> np.ndarray:
        """Positions as (N, dim) [m] (a copy)."""
        return self.position[:, : self.dim].copy()

    @staticmethod
    def concatenate(parts: list["Particles"]) -> "Particles":
        """One particle set from several (same dimension)."""
        dim = parts[0].dim
        kw = {f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(Particles) if f.name != "dim"}
        return Particles(dim=dim, **kw)


def lattice(lo: np.ndarray, hi: np.ndarray, spacing: np.ndarray, dim: int) -> np.ndarray:
    """Cartesian lattice points ``lo + (k + 1/2) spacing`` filling ``[lo, hi)`` on the first
    ``dim`` axes, as (M, 3) [m]; M = 0 if the region holds no point on some axis."""
    counts = [int(round((hi[a] - lo[a]) / spacing[a])) for a in range(dim)]
    if min(counts) < 1:
        return np.zeros((0, 3))
    axes = [lo[a] + (np.arange(counts[a]) + 0.5) * spacing[a] for a in range(dim)]
    grids = np.meshgrid(*axes, indexing="ij")
    pts = np.zeros((int(np.prod(counts)), 3))
    for a in range(dim):
        pts[:, a] = grids[a].ravel()
    return pts
