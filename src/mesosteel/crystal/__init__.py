"""Crystallography for the phase-field models: cubic symmetry, orientations and the
lattice-correspondence matrices of martensite (thesis §3.3, App. D).

This package owns

- the 24 proper rotations of the cube (:func:`cube_rotations`), which generate the 24
  martensite variants ``H·R_k`` (:func:`variant_matrices`);
- orientation matrices from Bunge (ZXZ) Euler angles and back (:func:`euler_to_matrix`,
  :func:`matrix_to_euler`) and uniformly random orientations (:func:`random_orientations`);
- the five lattice-correspondence matrices of App. D Table 1 by alloy name
  (:func:`correspondence_matrix`) and the sample-frame composition of Eq. D-25
  (:func:`sample_frame_composition`, :func:`sample_frame_operator`).

Conventions
-----------
An *orientation matrix* ``G = (SJγ)`` maps a vector's components in the austenite
(crystal) frame to its components in the sample frame: ``v_s = G v_γ``. For Bunge angles
``(φ1, Φ, φ2)`` it is ``G = Rz(φ1) Rx(Φ) Rz(φ2)`` (active rotations); Bunge's passive
matrix ``g`` (sample → crystal) is ``Gᵀ``. Angles are in radians.

The rows ``H_i`` of a correspondence matrix ``H`` (Table 1) are used as Eq. 3.31 uses
them: ``H·∇φ`` are the components of an austenite-frame gradient along the martensite
plate axes (x, y: shear plane, z: habit-plane normal), scaled by ≈0.7965 (every matrix of
Table 1 is 0.7965 × a rotation to 1e-6).
"""
from __future__ import annotations

from .cubic import cube_rotations
from .orientation import euler_to_matrix, matrix_to_euler, random_orientations, rotation_angle
from .correspondence import (
    ALLOYS,
    correspondence_matrix,
    variant_matrices,
    sample_frame_composition,
    sample_frame_operator,
)

__all__ = [
    "cube_rotations",
    "euler_to_matrix",
    "matrix_to_euler",
    "random_orientations",
    "rotation_angle",
    "ALLOYS",
    "correspondence_matrix",
    "variant_matrices",
    "sample_frame_composition",
    "sample_frame_operator",
]
