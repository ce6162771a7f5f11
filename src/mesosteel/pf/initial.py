"""Initial conditions of the generic phase-field models (the ``[initial]`` section)."""
from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..config import StrictModel
from .grid import Grid


class InitialConfig(StrictModel):
    """``[initial]``: how the order parameter / concentration starts.

    - ``constant``: ``value`` everywhere;
    - ``noise``: ``value`` + uniform noise in ±``amplitude`` (seeded by run.seed);
    - ``sphere``: a tanh-profiled sphere (circle in 2D) of ``radius`` at ``centre``,
      ``inside`` within and ``outside`` beyond, interface half-width ``width``;
    - ``pfhub_bm1``: the PFHub BM1 cosine initial condition with c0 = ``value``, ε = ``epsilon``;
    - ``pfhub_bm7``: the exact solution of PFHub BM7 at t = 0 (needs the BM7 source).
    Lengths in the grid's length unit.
    """

    type: Literal["constant", "noise", "sphere", "pfhub_bm1", "pfhub_bm7"] = "constant"
    value: float = Field(0.0, description="constant value, noise mean, or BM1 c0")
    amplitude: float = Field(0.0, ge=0, description="half-width of the uniform noise")
    radius: float = Field(10.0, gt=0, description="sphere radius [grid length unit]")
    centre: list[float] | None = Field(None, description="sphere centre [grid length unit]; default: domain centre")
    width: float = Field(1.0, gt=0, description="tanh half-width of the sphere's interface [grid length unit]")
    inside: float = 1.0
    outside: float = 0.0
    epsilon: float = Field(0.01, description="BM1 perturbation amplitude")


def bm1_initial(x, y, c0=0.5, eps=0.01):
    """PFHub BM1 initial condition (Jokisaari et al. 2017)."""
    return c0 + eps * (np.cos(0.105 * x) * np.cos(0.11 * y) + (np.cos(0.13 * x) * np.cos(0.087 * y)) ** 2
                       + np.cos(0.025 * x - 0.15 * y) * np.cos(0.07 * x - 0.02 * y))


def global_random(grid: Grid, rng: np.random.Generator) -> np.ndarray:
    """Uniform [0, 1) numbers for this rank's cells, drawn plane by plane over the global
    grid: the same numbers in every cell, and the same generator state afterwards, on any
    number of ranks (``rng.random((nx, ny, nz))`` draws the same sequence in C order)."""
    ny, nz = grid.global_shape[1], grid.global_shape[2]
    out = np.empty(grid.shape)
    for i in range(grid.global_shape[0]):
        plane = rng.random((ny, nz))
        if grid.i0 <= i < grid.i0 + grid.shape[0]:
            out[i - grid.i0] = plane
    return out[:, :, 0] if grid.ndim == 2 else out


def initial_field(grid: Grid, cfg: InitialConfig, rng: np.random.Generator, kappa: float = 0.0) -> np.ndarray:
    """The initial values on the grid's interior, shape (nx, ny) or (nx, ny, nz)."""
    coords = np.meshgrid(*grid.centres(), indexing="ij")
    shape = coords[0].shape
    if cfg.type == "constant":
        return np.full(shape, cfg.value)
    if cfg.type == "noise":
        return cfg.value + cfg.amplitude * (2.0 * global_random(grid, rng) - 1.0)
    if cfg.type == "sphere":
        lengths = [n * grid.spacing for n in grid.shape[: grid.ndim]]
        centre = cfg.centre or [0.5 * L for L in lengths]
        r = np.sqrt(sum((c - x0) ** 2 for c, x0 in zip(coords, centre)))
        s = 0.5 * (1.0 - np.tanh((r - cfg.radius) / cfg.width))
        return cfg.outside + (cfg.inside - cfg.outside) * s
    if cfg.type == "pfhub_bm1":
        return bm1_initial(coords[0], coords[1], cfg.value, cfg.epsilon)
    if cfg.type == "pfhub_bm7":
        from .verification import bm7_exact

        return bm7_exact(coords[0], coords[1], 0.0, kappa)
    raise AssertionError(cfg.type)
