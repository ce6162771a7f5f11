"""Plate analysis of the martensite model: volume, principal axes, aspect ratio and the
angle between the measured and the predicted habit-plane normal.

Each plate is the set of its cells with φ > 0.5. Its second-moment tensor
M = ⟨(x − x̄)(x − x̄)ᵀ⟩ (cell coordinates) has eigenvalues m₁ ≤ m₂ ≤ m₃; for a uniform
ellipsoid the semi-axes are √(5 mᵢ). The measured normal is the eigenvector of m₁ (the
thinnest axis), the measured aspect ratio √(m₁/m₃). The predicted normal is the
eigenvector of Q_k = A_kᵀ C A_k with the eigenvalue of smallest magnitude (docs/thesis-notes.md §2.7).

The moments are accumulated as exact integer sums (count, Σx, Σxxᵀ over integer cell
coordinates), added over the ranks of a distributed run, and turned into centroids and
central moments with exact integer arithmetic rounded once: the same bits on any number of
ranks, and no cancellation between Σxxᵀ/n and x̄x̄ᵀ.
"""
from __future__ import annotations

import numba as nb
import numpy as np

from .martensite_theory import canonical_sign

_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


@nb.njit(cache=True)
def _moment_sums(ids, mask, first_id, n, i0):
    """int64 (n, 10): count, Σx, Σy, Σz, Σxx, Σyy, Σzz, Σxy, Σxz, Σyz of the cells in
    ``mask`` by id ``first_id + p`` (x = i + i0: global cell index)."""
    out = np.zeros((n, 10), dtype=np.int64)
    nx, ny, nz = ids.shape
    for i in range(nx):
        x = i + i0
        for j in range(ny):
            for k in range(nz):
                if mask[i, j, k]:
                    p = ids[i, j, k] - first_id
                    if p >= 0 and p < n:
                        out[p, 0] += 1
                        out[p, 1] += x
                        out[p, 2] += j
                        out[p, 3] += k
                        out[p, 4] += x * x
                        out[p, 5] += j * j
                        out[p, 6] += k * k
                        out[p, 7] += x * j
                        out[p, 8] += x * k
                        out[p, 9] += j * k
    return out


def second_moments(ids_interior: np.ndarray, mask: np.ndarray, first_id: int, n: int, comm=None, i0: int = 0):
    """Counts (n,), centroids (n, 3) and second-moment tensors (n, 3, 3) of the cells in
    ``mask`` grouped by id ``first_id .. first_id + n − 1`` (cell-index coordinates).

    Distributed: ``ids_interior``/``mask`` are this rank's slab starting at global x-plane
    ``i0``; the sums are added over ``comm`` (collective) and every rank gets the result."""
    from ..parallel.comm import allreduce_array

    S = _moment_sums(np.asarray(ids_interior), np.asarray(mask), first_id, n, i0)
    if comm is not None:
        S = allreduce_array(comm, S)
    cnt = S[:, 0].astype(float)
    safe = np.maximum(S[:, 0], 1)
    mean = S[:, 1:4] / safe[:, None]
    # n²·M_ab = n Σx_a x_b − Σx_a Σx_b, exact in Python integers, one rounding
    So = S.astype(object)
    no = safe.astype(object)
    M = np.empty((n, 3, 3))
    for c, (a, b) in enumerate(_PAIRS):
        num = no * So[:, 4 + c] - So[:, 1 + a] * So[:, 1 + b]
        M[:, a, b] = M[:, b, a] = np.array([u / (v * v) for u, v in zip(num, no)], dtype=float)
    return cnt, mean, M


def analyse_plates(model) -> dict[str, np.ndarray]:
    """Table of the plates of a :class:`~mesosteel.pf.martensite.Martensite` model."""
    n = model.n_plates
    g = model.grid
    ids = g.interior(model.ids)
    phi = g.interior(model.phi)
    cnt, mean, M = second_moments(ids, phi > 0.5, model.n_grains + 1, n, model.comm, g.i0)
    w, v = np.linalg.eigh(M) if n else (np.zeros((0, 3)), np.zeros((0, 3, 3)))
    measured = canonical_sign(v[:, :, 0]) if n else np.zeros((0, 3))
    pred = model.plate_normal_pred[:n]
    cosang = np.clip(np.abs(np.sum(measured * pred, axis=1)), 0, 1)
    ang = np.degrees(np.arccos(cosang))
    enough = cnt >= 10
    with np.errstate(invalid="ignore", divide="ignore"):
        aspect = np.where(enough, np.sqrt(np.maximum(w[:, 0], 0) / np.where(w[:, 2] > 0, w[:, 2], np.nan)), np.nan)
    ang = np.where(enough, ang, np.nan)
    semi = np.sqrt(5 * np.maximum(w, 0)) * model.dx
    return {
        "plate_id": np.arange(model.n_grains + 1, model.n_grains + 1 + n),
        "parent_grain": model.parent[model.n_grains + 1: model.n_grains + 1 + n].copy(),
        "variant": model.plate_variant[:n].copy(),
        "nucleation_step": model.plate_step[:n].copy(),
        "nucleus_x": model.plate_centre[:n, 0].copy(), "nucleus_y": model.plate_centre[:n, 1].copy(),
        "nucleus_z": model.plate_centre[:n, 2].copy(),
        "volume_cells": cnt.astype(np.int64),
        "volume_m3": cnt * model.dx ** 3,
        "centroid_x": mean[:, 0], "centroid_y": mean[:, 1], "centroid_z": mean[:, 2],
        "semi_axis_1_m": semi[:, 0], "semi_axis_2_m": semi[:, 1], "semi_axis_3_m": semi[:, 2],
        "aspect_ratio": aspect,
        "aspect_ratio_input": model.plate_aspect[:n].copy(),
        "measured_normal_x": measured[:, 0], "measured_normal_y": measured[:, 1], "measured_normal_z": measured[:, 2],
        "predicted_normal_x": pred[:, 0], "predicted_normal_y": pred[:, 1], "predicted_normal_z": pred[:, 2],
        "normal_angle_deg": ang,
        "sigma_N_Pa": model.plate_sigma_N[:n].copy(), "tau_Pa": model.plate_tau[:n].copy(),
    }
