"""Lattice-correspondence (coordinate-transformation) matrices of martensite, App. D
Table 1, the 24 variant matrices and the sample-frame composition of Eq. D-25.

Sources: T. T. Arif, thesis App. D Table 1 (citing Kundu 2007 and Christian); values as
printed there.
"""
from __future__ import annotations

import numpy as np

from .cubic import cube_rotations

#: App. D Table 1, rows H_i as printed (alloy compositions in wt.%).
ALLOYS: dict[str, tuple[tuple[float, float, float], ...]] = {
    "Fe-30Ni": (
        (0.579632, 0.102883, 0.5426071),
        (-0.552075, 0.086760, 0.5732948),
        (-0.014871, 0.789220, -0.133758),
    ),
    "Fe-1.8C": (
        (0.575191, 0.542067, 0.097283),
        (-0.550660, 0.568276, 0.089338),
        (-0.008610, -0.131800, 0.785302),
    ),
    "Fe-30Ni-0.3C": (
        (0.575371, 0.542097, 0.097510),
        (-0.550726, 0.568476, 0.089244),
        (-0.008855, -0.131888, 0.785465),
    ),
    "Fe-8Cr-1C": (
        (0.584634, 0.519305, 0.119189),
        (-0.529661, 0.583719, 0.059597),
        (-0.046858, -0.118861, 0.813418),
    ),
    "Fe-18Cr-8Ni": (
        (0.579356, 0.542586, 0.102537),
        (0.014470, 0.133650, -0.788984),
        (-0.552000, 0.572979, 0.086936),
    ),
}


def correspondence_matrix(alloy: str) -> np.ndarray:
    """The 3×3 matrix ``H`` of App. D Table 1 for ``alloy`` (one of :data:`ALLOYS`)."""
    try:
        return np.array(ALLOYS[alloy], dtype=float)
    except KeyError:
        raise KeyError(f"alloy {alloy!r}: unknown; expected one of {sorted(ALLOYS)}") from None


def variant_matrices(H) -> np.ndarray:
    """The 24 variant matrices ``H·R_k`` (k = 1..24 ↔ index 0..23), shape (24, 3, 3).

    ``R_k`` are the proper rotations of the cube (:func:`cube_rotations`); variant 1 is
    ``H`` itself. Each acts on an austenite-frame gradient as in Eq. 3.31.
    """
    H = np.asarray(H, dtype=float)
    return H[None, :, :] @ cube_rotations()


def sample_frame_composition(G, H) -> np.ndarray:
    """Eq. D-25: ``(SJγ)(γJα′)``, the map from plate-frame to sample-frame components.

    Here ``(γJα′) = Hᵀ`` because the printed rows of ``H`` are the plate axes in austenite
    coordinates (that is how Eq. 3.31 applies ``H`` to the gradient), so the composition
    is ``G Hᵀ``. Its transpose :func:`sample_frame_operator` is what multiplies a
    sample-frame gradient in the driving force.
    """
    return np.asarray(G, dtype=float) @ np.swapaxes(np.asarray(H, dtype=float), -1, -2)


def sample_frame_operator(G, H) -> np.ndarray:
    """The matrix applied to a sample-frame gradient in Eq. 3.31 for a grain of
    orientation ``G``: ``(G Hᵀ)ᵀ = H Gᵀ`` (``∇_γφ = Gᵀ ∇_sφ``). Broadcasts over leading axes.

    With it, a plate in a grain rotated by ``G`` is the plate of the unrotated grain rotated
    by ``G``.
    """
    return np.swapaxes(sample_frame_composition(G, H), -1, -2)
