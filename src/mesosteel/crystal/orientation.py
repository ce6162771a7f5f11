"""Orientation matrices: Bunge (ZXZ) Euler angles ↔ rotation matrices, and uniformly
random orientations.

``G = Rz(φ1) Rx(Φ) Rz(φ2)`` maps crystal-frame components to sample-frame components
(see :mod:`mesosteel.crystal`). Angles in radians; φ1, φ2 ∈ [0, 2π), Φ ∈ [0, π].
"""
from __future__ import annotations

import numpy as np


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def euler_to_matrix(euler_rad) -> np.ndarray:
    """Orientation matrix ``G = Rz(φ1) Rx(Φ) Rz(φ2)`` from Bunge angles.

    Parameters
    ----------
    euler_rad : array_like, shape (3,) or (N, 3)
        (φ1, Φ, φ2) in radians.

    Returns
    -------
    ndarray, shape (3, 3) or (N, 3, 3)
    """
    e = np.asarray(euler_rad, dtype=float)
    if e.shape[-1] != 3:
        raise ValueError("Euler angles need 3 entries (phi1, Phi, phi2) in radians")
    return _rz(e[..., 0]) @ _rx(e[..., 1]) @ _rz(e[..., 2])


def matrix_to_euler(G) -> np.ndarray:
    """Bunge angles (φ1, Φ, φ2) in radians of orientation matrix ``G`` (inverse of
    :func:`euler_to_matrix`); φ1, φ2 in [0, 2π), Φ in [0, π].

    For Φ = 0 or π only φ1 ± φ2 is defined; φ2 = 0 is returned then.
    """
    G = np.asarray(G, dtype=float)
    phi = np.arccos(np.clip(G[..., 2, 2], -1.0, 1.0))
    sin_phi = np.sin(phi)
    regular = sin_phi > 1e-9
    # regular case: G[0,2] = s1 sΦ, G[1,2] = -c1 sΦ, G[2,0] = s2 sΦ, G[2,1] = c2 sΦ
    phi1 = np.where(regular, np.arctan2(G[..., 0, 2], -G[..., 1, 2]), np.arctan2(G[..., 1, 0], G[..., 0, 0]))
    phi2 = np.where(regular, np.arctan2(G[..., 2, 0], G[..., 2, 1]), 0.0)
    two_pi = 2 * np.pi
    return np.stack([np.mod(phi1, two_pi), phi, np.mod(phi2, two_pi)], -1)


def random_orientations(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` orientation matrices drawn uniformly (Haar measure) on SO(3), shape (n, 3, 3).

    Uses uniformly random unit quaternions (Shoemake's method) drawn from ``rng``.
    """
    u1, u2, u3 = rng.random((3, n))
    a, b = np.sqrt(1 - u1), np.sqrt(u1)
    w, x = a * np.sin(2 * np.pi * u2), a * np.cos(2 * np.pi * u2)
    y, z = b * np.sin(2 * np.pi * u3), b * np.cos(2 * np.pi * u3)
    R = np.empty((n, 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - z * w)
    R[:, 0, 2] = 2 * (x * z + y * w)
    R[:, 1, 0] = 2 * (x * y + z * w)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - x * w)
    R[:, 2, 0] = 2 * (x * z - y * w)
    R[:, 2, 1] = 2 * (y * z + x * w)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def rotation_angle(R) -> np.ndarray:
    """Rotation angle (rad, in [0, π]) of rotation matrix/matrices ``R``."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R, axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))
