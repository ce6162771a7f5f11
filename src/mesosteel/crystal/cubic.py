"""The 24 proper rotations of the cube (the rotation group O, order 24).

They are the signed permutation matrices of determinant +1. The thesis (§3.3) describes
them as "each of the 6 faces as the bottom face × 4 rotations about the axis through it";
the set is the same. The order used here is fixed and documented so that a case file's
``variant = k`` (1-based) always means the same matrix:

- variant 1 is the identity;
- the rest follow in lexicographic order of the flattened matrices (entries −1 < 0 < 1),
  which is reproducible and independent of how the group is generated.
"""
from __future__ import annotations

from functools import lru_cache
from itertools import permutations, product

import numpy as np


@lru_cache(maxsize=1)
def _rotations() -> np.ndarray:
    mats = []
    for perm in permutations(range(3)):
        for signs in product((-1, 1), repeat=3):
            m = np.zeros((3, 3))
            for row, (col, s) in enumerate(zip(perm, signs)):
                m[row, col] = s
            if round(np.linalg.det(m)) == 1:
                mats.append(m)
    mats.sort(key=lambda m: tuple(m.ravel()))
    ident = [i for i, m in enumerate(mats) if np.array_equal(m, np.eye(3))][0]
    mats.insert(0, mats.pop(ident))
    out = np.array(mats)
    out.setflags(write=False)
    return out


def cube_rotations() -> np.ndarray:
    """The 24 proper rotations of the cube, shape (24, 3, 3); index 0 is the identity.

    Returns a read-only array; ``variant k`` (1-based) of the martensite model uses
    ``cube_rotations()[k - 1]``.
    """
    return _rotations()
