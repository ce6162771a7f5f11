"""Boundaries (thesis §4.9).

- ``periodic``: positions are wrapped into the box; the neighbour search uses minimum
  images (:mod:`.neighbours`).
- ``reflective``: a fluid particle that leaves the box (or crosses a reflective obstacle
  segment) during a step is put back to its position at the start of the step and the
  velocity component normal to the wall is mirrored (§4.9). No energy is lost.
- ``virtual``: rows of virtual particles (kind 2, ``fluid_type = -1``) repel fluid
  particles with the Lennard-Jones force of Eq. 4.58 (see :mod:`.equations`); they can
  also act as friction through XSPH averaging with zero velocity (Fig. 4.12).
- ``none``: open (vacuum) boundaries.

Obstacles are 2D line segments (walls, walls with gaps, ramps) given in the case file.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, parallel=True)
def wrap_periodic(pos, lo, length, periodic):
    """Fold positions into ``[lo, lo + length)`` on periodic axes."""
    for i in nb.prange(pos.shape[0]):
        for a in range(3):
            if periodic[a]:
                x = pos[i, a] - lo[a]
                x -= length[a] * np.floor(x / length[a])
                if x >= length[a]:
                    x = 0.0
                pos[i, a] = lo[a] + x


@nb.njit(cache=True, inline="always")
def reflect_particle(i, pos_new, pos_old, vel, lo, hi, reflective, segments, nseg, mirror):
    """Reflective walls for fluid particle ``i``: box faces on ``reflective`` axes and the
    first ``nseg`` 2D ``segments`` (rows of x0, y0, x1, y1 [m]). If its step leaves the box
    or crosses a segment, its normal velocity is mirrored in ``vel`` and it goes back to
    ``pos_old`` (§4.9), or, with ``mirror``, to the mirror image of its new position across
    the wall (specular reflection, which keeps the distance travelled). Returns 1 if it was
    reflected, else 0. The CPU loop :func:`reflect` and the CUDA walls kernel
    (:mod:`mesosteel.gpu.sph_cuda`) both call it."""
    back = False
    mirrored = False
    for a in range(3):
        if reflective[a]:
            if pos_new[i, a] < lo[a] or pos_new[i, a] > hi[a]:
                # mirror only if the particle moves outwards
                if (pos_new[i, a] < lo[a] and vel[i, a] < 0.0) or (pos_new[i, a] > hi[a] and vel[i, a] > 0.0):
                    vel[i, a] = -vel[i, a]
                if mirror:
                    wall = lo[a] if pos_new[i, a] < lo[a] else hi[a]
                    pos_new[i, a] = 2.0 * wall - pos_new[i, a]
                    mirrored = True
                else:
                    back = True
    px = pos_old[i, 0]
    py = pos_old[i, 1]
    qx = pos_new[i, 0] - px
    qy = pos_new[i, 1] - py
    for s in range(nseg):
        ax = segments[s, 0]
        ay = segments[s, 1]
        sx = segments[s, 2] - ax
        sy = segments[s, 3] - ay
        ln = math.sqrt(sx * sx + sy * sy)
        nx = -sy / ln
        ny = sx / ln
        d_old = (px - ax) * nx + (py - ay) * ny
        d_new = (pos_new[i, 0] - ax) * nx + (pos_new[i, 1] - ay) * ny
        # a crossing starts strictly on one side and ends on the line or beyond it
        if not ((d_old > 0.0 and d_new <= 0.0) or (d_old < 0.0 and d_new >= 0.0)):
            continue
        t = d_old / (d_old - d_new)
        cx = px + t * qx - ax
        cy = py + t * qy - ay
        u = (cx * sx + cy * sy) / (ln * ln)
        if u < 0.0 or u > 1.0:
            continue
        vn = vel[i, 0] * nx + vel[i, 1] * ny
        if vn * (qx * nx + qy * ny) > 0.0:   # mirror the component towards the segment
            vel[i, 0] -= 2.0 * vn * nx
            vel[i, 1] -= 2.0 * vn * ny
        if mirror:
            pos_new[i, 0] -= 2.0 * d_new * nx
            pos_new[i, 1] -= 2.0 * d_new * ny
            mirrored = True
        else:
            back = True
    if back:
        for a in range(3):
            pos_new[i, a] = pos_old[i, a]
        return 1
    return 1 if mirrored else 0


@nb.njit(cache=True, parallel=True)
def reflect(pos_new, pos_old, vel, kind, lo, hi, reflective, segments, mirror):
    """:func:`reflect_particle` for every fluid particle; returns the number of
    reflections."""
    n = pos_new.shape[0]
    hits = np.zeros(n, np.int64)
    for i in nb.prange(n):
        if kind[i] == 0:
            hits[i] = reflect_particle(i, pos_new, pos_old, vel, lo, hi, reflective, segments, segments.shape[0],
                                       mirror)
    return hits.sum()


def segment_points(start: np.ndarray, end: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` [m] along a segment, both ends included: (M, 3)."""
    start = np.asarray(start, float)
    end = np.asarray(end, float)
    n = max(1, int(np.ceil(np.linalg.norm(end - start) / spacing)))
    t = np.linspace(0.0, 1.0, n + 1)
    pts = np.zeros((n + 1, 3))
    pts[:, : start.size] = start + t[:, None] * (end - start)
    return pts
