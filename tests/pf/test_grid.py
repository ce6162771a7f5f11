"""Ghost layers and second-order stencils of the engine."""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.pf.grid import Grid


def test_periodic_ghosts_wrap():
    g = Grid((5, 4, 3), 1.0, "periodic")
    a = g.from_interior(np.arange(60.0).reshape(5, 4, 3))
    v = a[1:-1, 1:-1, 1:-1]
    assert np.array_equal(a[0, 1:-1, 1:-1], v[-1]) and np.array_equal(a[-1, 1:-1, 1:-1], v[0])
    assert a[0, 0, 0] == v[-1, -1, -1]  # corner: composition of the three wraps


def test_noflux_and_fixed_faces():
    g = Grid((4, 3), 0.5, {"x": "noflux", "y": "fixed"}, {"y": (2.0, -1.0)})
    a = g.from_interior(np.random.default_rng(1).random((4, 3)))
    assert np.array_equal(a[0, 1:-1, 1], a[1, 1:-1, 1])
    # fixed: the face value (mean of ghost and first cell) is the prescribed one
    assert np.allclose(0.5 * (a[1:-1, 0, 1] + a[1:-1, 1, 1]), 2.0)
    assert np.allclose(0.5 * (a[1:-1, -1, 1] + a[1:-1, -2, 1]), -1.0)


@pytest.mark.parametrize("ndim", [2, 3])
def test_heat_kernel_decay_rate(ndim):
    """A Fourier mode of the Allen–Cahn operator with no well decays at κ k² exactly
    in the continuum; the 7-point scheme gives κ (4/dx²) sin²(k dx/2) per axis, which it must
    reproduce to round-off, and the continuum rate to O((k dx)²)."""
    from mesosteel.pf.kernels import allen_cahn_step

    n = 32
    g = Grid((n,) * ndim, 1.0 / n, "periodic")
    x = g.centres()[0]
    k = 2 * np.pi * 2
    u0 = np.cos(k * x)
    shape = (n,) * ndim
    u = g.from_interior(np.broadcast_to(u0.reshape((n,) + (1,) * (ndim - 1)), shape))
    out = g.zeros()
    kappa, dt = 1.0, 1e-5
    allen_cahn_step(u, out, 1.0, kappa, 1e-300, 0.0, 1.0, 1.0 / g.spacing**2, dt, np.zeros((1, 1, 1)), False, 1, n + 1)
    ratio = g.interior(out)[..., ] / g.interior(u)
    discrete = 1 - dt * kappa * 4 / g.spacing**2 * np.sin(k * g.spacing / 2) ** 2
    assert np.allclose(ratio, discrete, rtol=0, atol=1e-13)
    continuum = 1 - dt * kappa * k**2
    assert abs(discrete - continuum) / (dt * kappa * k**2) < (k * g.spacing) ** 2 / 12 * 1.01
