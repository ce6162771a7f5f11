"""The update kernel's stencils on polynomials (exact for linear gradients and quadratic
Laplacians), the masking of other ids and the claim rule."""
import numpy as np
import pytest

from mesosteel.pf.martensite_kernel import isotropic_weights, step_kernel

N = 10


def _setup(phi_fn, Q6, stencil):
    shp = (N + 2,) * 3
    x, y, z = np.indices(shp).astype(float)
    phi = phi_fn(x, y, z)
    ids = np.full(shp, 2, dtype=np.int64)  # one plate (id 2) everywhere, grain 1 is its parent
    parent = np.array([-1, -1, 1])
    Q = np.zeros((3, 6))
    Q[2] = Q6
    out = (phi.copy(), ids.copy(), np.zeros(shp))
    # a_lap = 1, a_well = 0, S = 1, M = 1, dt = 1: phi_new - phi = lap - h'(phi) g
    step_kernel(phi, ids, out[0], out[1], out[2], parent, Q, 1, isotropic_weights(), stencil,
                1.0, 0.0, 1.0, 1.0, 1.0, 1e-3)
    return phi, out


@pytest.mark.parametrize("stencil", [0, 1])
def test_gradient_exact_for_linear_field(stencil):
    phi, (pn, idn, df) = _setup(lambda x, y, z: 0.3 + 0.01 * (x + 2 * y + 3 * z), [1, 1, 1, 0, 0, 0], stencil)
    inner = (slice(1, -1),) * 3
    # g = |grad phi|^2 per cell = 1e-4 * 14 (exact for both stencils on a linear field)
    np.testing.assert_allclose(df[inner], 14e-4, rtol=1e-12)
    # off-diagonal Q: g = 2 Q_xy gx gy = 2 * 1e-4 * 2
    phi, (pn, idn, df) = _setup(lambda x, y, z: 0.3 + 0.01 * (x + 2 * y + 3 * z), [0, 0, 0, 1, 0, 0], stencil)
    np.testing.assert_allclose(df[inner], 4e-4, rtol=1e-12)


@pytest.mark.parametrize("stencil", [0, 1])
def test_laplacian_exact_for_quadratic_field(stencil):
    f = lambda x, y, z: 0.4 + 1e-3 * (x ** 2 - 2 * y ** 2 + 4 * z ** 2 + x * y - y * z)
    phi, (pn, idn, df) = _setup(f, [0, 0, 0, 0, 0, 0], stencil)
    inner = (slice(1, -1),) * 3
    np.testing.assert_allclose((pn - phi)[inner], 1e-3 * (2 - 4 + 8), rtol=1e-10)


def test_masking_and_claim():
    shp = (N + 2,) * 3
    phi = np.zeros(shp)
    ids = np.full(shp, -1, dtype=np.int64)
    ids[1:-1, 1:-1, 1:-1] = 1          # grain 1
    ids[1:-1, 1:-1, 6:-1] = 2          # grain 2 for k >= 6
    ids[5, 5, 5] = 3                   # plate 3 (parent grain 1) next to grain 2
    phi[5, 5, 5] = 0.9
    parent = np.array([-1, -1, -1, 1])
    Q = np.zeros((4, 6))
    pn, idn, df = phi.copy(), ids.copy(), np.zeros(shp)
    n = step_kernel(phi, ids, pn, idn, df, parent, Q, 2, isotropic_weights(), 0, 1.0, 0.0, 1.0, 1.0, 0.01, 1e-3)
    # the neighbours of the plate cell that lie in its parent grain 1 (k = 4, 5) join it
    joined = (idn == 3) & (ids != 3)
    assert n == joined.sum() == 17  # 3x3x2 block at k = 4, 5 minus the plate cell itself
    assert np.all(idn[:, :, 6] != 3)  # never into grain 2
    # the plate cell diffuses into the joined cells only: grain-2 cells keep phi = 0
    assert np.all(pn[4:7, 4:7, 6] == 0)
    assert pn[5, 5, 4] > 0
