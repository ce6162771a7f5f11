"""Plate analysis of the martensite model: volume, principal axes, aspect ratio and the
angle between the measured and the predicted habit-plane normal.

Each plate is the set of its cells with φ > 0.5. Its second-moment tensor
M = ⟨(x − x̄)(x − x̄)ᵀ⟩ (cell coordinates) has eigenvalues m₁ ≤ m₂ ≤ m₃; for a uniform
ellipsoid the semi-axes are √(5 mᵢ). The measured normal is the eigenvector of m₁ (the
thinnest axis), the measured aspect ratio √(m₁/m₃). The predicted normal is the
eigenvector of Q_k = A_kᵀ C A_k with the eigenvalue of smallest magnitude (NOTES).
"""
from __future__ import annotations

import numpy as np

from .martensite_theory import canonical_sign


def second_moments(ids_interior: np.ndarray, mask: np.ndarray, first_id: int, n: int):
    """Counts (n,), centroids (n, 3) and second-moment tensors (n, 3, 3) of the cells in
    ``mask`` grouped by id ``first_id .. first_id + n − 1`` (cell-index coordinates)."""
    idx = np.nonzero(mask)
    lab = ids_interior[idx] - first_id
    ok = (lab >= 0) & (lab < n)
    lab = lab[ok]
    x = np.column_stack([c[ok] for c in idx]).astype(float)
    cnt = np.bincount(lab, minlength=n).astype(float)
    safe = np.maximum(cnt, 1.0)
    mean = np.column_stack([np.bincount(lab, x[:, a], minlength=n) for a in range(3)]) / safe[:, None]
    d = x - mean[lab]
    M = np.empty((n, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            M[:, a, b] = M[:, b, a] = np.bincount(lab, d[:, a] * d[:, b], minlength=n) / safe
    return cnt, mean, M


def analyse_plates(model) -> dict[str, np.ndarray]:
    """Table of the plates of a :class:`~mesosteel.pf.martensite.Martensite` model."""
    n = model.n_plates
    g = model.grid
    ids = g.interior(model.ids)
    phi = g.interior(model.phi)
    cnt, mean, M = second_moments(ids, phi > 0.5, model.n_grains + 1, n)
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
