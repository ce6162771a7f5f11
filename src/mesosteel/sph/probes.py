"""Water-height gauges, pressure probes and the leading edge of the liquid (``[probes]``).

The measured quantities of a dam break against an obstacle (SPHERIC Test 2, Kleefsman et
al. 2005): vertical wave probes, pressure sensors on a wall, and the arrival of the front.
Both are SPH interpolations of the fluid particles (kind = fluid) at fixed points, with
V_j = m_j/ρ_j and the case's kernel W(r, h):

fluid fraction  c(x) = Σ_j V_j W(|x − x_j|, h)   (≈ 1 inside the liquid, 0 in the air)
pressure        p(x) = Σ_j p_j V_j W / Σ_j V_j W (Shepard), where c(x) ≥ ``pressure_fraction``; else 0

A **height gauge** at (x, y) samples c on a vertical line every ``dz = spacing/4`` from the
floor to the domain top and reports the wet length Σ dz [c ≥ wet_fraction] [m] (the depth of
a single layer of water; a passing jet adds its thickness, as on a wire gauge). A lone
particle (c at most ~0.2 for h = 1.3 spacing) or a film thinner than about one spacing does
not count. A **pressure probe** is a point in the liquid next to a wall, placed by the case
(one particle spacing out of the face); next to a wall, and more so in a corner (a sensor
near the floor), the wall takes part of the kernel's support, so a wet sensor has c well
under 1 (~0.3 in a corner): the pressure counts from c ≥ 0.1. The **front** is the smallest x of the fluid
particles (``x_min_m``; a column released towards −x), and ``arrival_x_m`` reports the time
it first reaches that x.

Section::

    [probes]
    wet_fraction = 0.5          # heights; pressures count from pressure_fraction = 0.1
    arrival_x_m = 0.8245          # optional: report when the front reaches this x [m]
    [[probes.height]]
    name = "H2"
    x_m = 0.992
    y_m = 0.5                      # 3D only
    [[probes.pressure]]
    name = "P1"
    point_m = [0.8567, 0.471, 0.021]

The model samples every ``sph.record_every`` steps (with its energy series), on a
distributed run on rank 0 over the gathered particles in serial order, so the values are
the serial bits. :class:`Probes` owns the samples; the model owns nothing of this.
"""
from __future__ import annotations

import numba as nb
import numpy as np
from pydantic import Field

from ..config import StrictModel
from ..errors import CaseError
from .kernels import kernel_w
from .particles import FLUID


class HeightGauge(StrictModel):
    """A ``[[probes.height]]``: a vertical wave probe."""

    name: str = Field(description="column name in the probes table")
    x_m: float = Field(description="x of the gauge [m]")
    y_m: float | None = Field(None, description="y of the gauge [m] (3D cases; the vertical axis is the last)")


class PressureProbe(StrictModel):
    """A ``[[probes.pressure]]``: a pressure sensor (a point in the liquid next to a wall)."""

    name: str = Field(description="column name in the probes table")
    point_m: list[float] = Field(description="position of the sensor [m], one entry per dimension")


class ProbesConfig(StrictModel):
    """The ``[probes]`` section: height gauges, pressure probes and the front's arrival."""

    height: list[HeightGauge] = Field(default_factory=list, description="vertical water-height gauges")
    pressure: list[PressureProbe] = Field(default_factory=list, description="pressure sensors")
    wet_fraction: float = Field(0.5, gt=0, lt=1, description="height gauges: fluid fraction c = Σ V W above "
                                "which a point of the gauge counts as wet [-]")
    pressure_fraction: float = Field(0.1, gt=0, lt=1, description="pressure probes: fluid fraction from which "
                                     "the probe reads the liquid's pressure (else 0) [-]")
    spacing_m: float | None = Field(None, gt=0, description="particle spacing for the gauges' vertical sampling "
                                    "(dz = spacing/4) [m]; default: 1/1.3 of sph.h_m")
    arrival_x_m: float | None = Field(None, description="report the first time the front (smallest fluid x) "
                                      "reaches this x [m]")


@nb.njit(cache=True)
def _interpolate(points, offsets, idx, pos, vol, p, code, h, dim, frac, press):
    """Fluid fraction Σ V W and Shepard pressure Σ p V W / Σ V W at each point, over the
    candidate particles ``idx[offsets[k]:offsets[k+1]]`` (in increasing index order)."""
    for k in range(points.shape[0]):
        c = 0.0
        pw = 0.0
        for q in range(offsets[k], offsets[k + 1]):
            j = idx[q]
            r2 = 0.0
            for a in range(3):
                d = points[k, a] - pos[j, a]
                r2 += d * d
            w = vol[j] * kernel_w(code, np.sqrt(r2), h, dim)
            c += w
            pw += w * p[j]
        frac[k] = c
        press[k] = pw / c if c > 0.0 else 0.0


class Probes:
    """Samples of the ``[probes]`` of a case (rows: step, time, x_min, gauges, pressures)."""

    def __init__(self, cfg: ProbesConfig, dim: int, lo: np.ndarray, hi: np.ndarray, kernel, h: float, record):
        """``record``: the model's :class:`~mesosteel.record.Record`, which gets the series
        ``probes`` (one row per :meth:`sample`)."""
        self.cfg = cfg
        self.dim = dim
        self.kernel = kernel
        self.h = h
        self.support = kernel.support_radius(h)
        up = dim - 1
        names = [g.name for g in cfg.height] + [p.name for p in cfg.pressure]
        if len(set(names)) != len(names):
            raise CaseError(f"probes: probe names must differ; got {names}")
        spacing = cfg.spacing_m if cfg.spacing_m is not None else h / 1.3
        self.dz = 0.25 * spacing
        nz = max(1, int(np.floor((hi[up] - lo[up]) / self.dz)))
        zs = lo[up] + (np.arange(nz) + 0.5) * self.dz
        pts = []
        for i, g in enumerate(cfg.height):
            if dim == 3 and g.y_m is None:
                raise CaseError(f"probes.height[{i}] ({g.name}): a 3D gauge needs y_m")
            col = np.zeros((nz, 3))
            col[:, 0] = g.x_m
            if dim == 3:
                col[:, 1] = g.y_m
            col[:, up] = zs
            pts.append(col)
        self.nz = nz
        for i, pr in enumerate(cfg.pressure):
            if len(pr.point_m) != dim:
                raise CaseError(f"probes.pressure[{i}].point_m = {pr.point_m}: expected {dim} entries")
            pt = np.zeros((1, 3))
            pt[0, :dim] = pr.point_m
            pts.append(pt)
        self.points = np.concatenate(pts) if pts else np.zeros((0, 3))
        self.columns = ["step", "time_s", "x_min_m"] + [f"{g.name}_m" for g in cfg.height] + \
                       [f"{p.name}_Pa" for p in cfg.pressure]
        self.record = record
        record.declare("probes", self.columns, legacy=("probe_rows", "rows"))

    def sample(self, step: int, time: float, pos, mass, rho, p, kind) -> None:
        """Append one row from the whole particle set (serial order)."""
        fl = np.flatnonzero(kind == FLUID)
        row = [float(step), float(time), float(pos[fl, 0].min()) if fl.size else float("nan")]
        frac = np.zeros(self.points.shape[0])
        press = np.zeros(self.points.shape[0])
        if fl.size and self.points.shape[0]:
            from scipy.spatial import cKDTree

            tree = cKDTree(pos[fl])
            lists = tree.query_ball_point(self.points, self.support)
            counts = np.array([len(x) for x in lists], np.int64)
            offsets = np.zeros(len(lists) + 1, np.int64)
            np.cumsum(counts, out=offsets[1:])
            idx = np.concatenate([np.sort(np.asarray(x, np.int64)) for x in lists]) if counts.sum() else \
                np.zeros(0, np.int64)
            vol = mass[fl] / rho[fl]
            _interpolate(self.points, offsets, idx, np.ascontiguousarray(pos[fl]), vol, np.ascontiguousarray(p[fl]),
                         self.kernel.code, self.h, self.dim, frac, press)
        wet = frac >= self.cfg.wet_fraction
        ng = len(self.cfg.height)
        base = ng * self.nz
        wet[base:] = frac[base:] >= self.cfg.pressure_fraction
        for g in range(ng):
            row.append(float(self.dz * wet[g * self.nz:(g + 1) * self.nz].sum()))
        for k in range(len(self.cfg.pressure)):
            row.append(float(press[base + k]) if wet[base + k] else 0.0)
        self.record.add("probes", row)

    def table(self) -> dict[str, np.ndarray]:
        return self.record.table("probes")

    def summary(self) -> dict:
        """Peak of every probe with its time, and the front's arrival at ``arrival_x_m``."""
        a = self.record.array("probes")
        out: dict = {}
        if a.shape[0] == 0:
            return out
        t = a[:, 1]
        for k, c in enumerate(self.columns[3:], start=3):
            i = int(np.argmax(a[:, k]))
            out[c] = {"max": float(a[i, k]), "t_max_s": float(t[i]), "final": float(a[-1, k])}
        if self.cfg.arrival_x_m is not None:
            hit = np.flatnonzero(a[:, 2] <= self.cfg.arrival_x_m)
            out["front_arrival_s"] = float(t[hit[0]]) if hit.size else None
            out["front_arrival_x_m"] = self.cfg.arrival_x_m
        return out
