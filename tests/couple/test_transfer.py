"""Particle ↔ grid transfers (mesosteel.couple.transfer).

Independent checks: conservation of totals (a partition of unity on either side must give
the same sum to round-off: asserted at 1e-12 relative, the issue asks 1e-10), exact
reproduction of a constant by the normalised interpolation, second-order convergence of the
interpolation of a smooth field on a refined lattice, and a brute-force O(N·cells) NumPy
evaluation of the same sums (the binned kernels must agree with it to 1e-12).
"""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.couple import Transfer
from mesosteel.sph.kernels import get_kernel


def _random_particles(rng, n, box, dim):
    return rng.random((n, dim)) * np.asarray(box)[:dim]


@pytest.mark.parametrize("dim,periodic", [(2, True), (2, False), (3, True), (3, False)])
def test_round_trips_conserve_totals(dim, periodic):
    rng = np.random.default_rng(1)
    shape = (20, 16, 12)[:dim]
    dx = 0.5
    box = np.array(shape) * dx
    n = 900 if dim == 2 else 3000
    pos = _random_particles(rng, n, box, dim)
    vol = np.full(n, np.prod(box) / n) * (1 + 0.2 * rng.random(n))
    t = Transfer(shape, dx, h=1.2 * dx * (2 if dim == 3 else 1), lo=[0.0] * dim, periodic=[periodic] * dim)
    t.bind(pos, vol)
    solute = rng.random(n) * 1e-3  # mol per particle
    grid = t.deposit_to_grid(solute)
    assert grid.shape == shape
    assert abs(grid.sum() - solute.sum()) <= 1e-12 * solute.sum()
    back, lost = t.distribute_to_particles(grid)
    assert lost == 0.0  # random particles at this density reach every cell
    assert abs(back.sum() - solute.sum()) <= 1e-12 * solute.sum()
    # grid → particles → grid: energy in J per cell
    energy = 1e3 * (1 + rng.random(shape))
    on_p, lost = t.distribute_to_particles(energy)
    again = t.deposit_to_grid(on_p)
    assert abs(again.sum() - energy.sum()) <= 1e-12 * energy.sum()
    # a latent-heat change on a few cells only: also conserved
    dq = np.zeros(shape)
    dq[(3, 4, 5)[:dim]] = 7.0
    on_p, _ = t.distribute_to_particles(dq)
    assert abs(on_p.sum() - 7.0) <= 1e-12 * 7.0 and on_p.min() >= 0


def test_cells_without_particles_keep_their_amount():
    t = Transfer((10, 10), 1.0, h=1.0, periodic=[False, False])
    t.bind(np.array([[2.0, 2.0], [2.5, 2.2]]), np.array([1.0, 1.0]))
    q = np.ones((10, 10))
    on_p, lost = t.distribute_to_particles(q)
    reached = int((t.S_c > 0).sum())
    assert 0 < reached < 100
    assert abs(on_p.sum() - reached) < 1e-12 and lost == pytest.approx(100 - reached, abs=0)


def _brute(t, pos, vol, dim, periodic, shape, dx):
    k = get_kernel("wendland_c2")
    centres = np.stack(np.meshgrid(*[(np.arange(n) + 0.5) * dx for n in shape], indexing="ij"), -1).reshape(-1, dim)
    d = centres[:, None, :] - pos[None, :, :]
    if periodic:
        L = np.array(shape) * dx
        d -= L * np.round(d / L)
    r = np.sqrt((d ** 2).sum(-1))
    W = np.vectorize(lambda x: k.w(x, t.h, dim))(r)
    return W  # cells × particles


@pytest.mark.parametrize("periodic", [True, False])
def test_binned_sums_match_brute_force(periodic):
    rng = np.random.default_rng(5)
    shape, dx, dim = (12, 9), 0.25, 2
    n = 150
    pos = _random_particles(rng, n, np.array(shape) * dx, dim)
    vol = rng.random(n) * 0.01 + 0.005
    t = Transfer(shape, dx, h=0.3, periodic=[periodic] * 2)
    t.bind(pos, vol)
    W = _brute(t, pos, vol, dim, periodic, shape, dx)
    f = rng.random(n)
    want = (W * vol * f).sum(1) / (W * vol).sum(1)
    got, covered = t.interpolate_to_grid(f)
    ok = covered.ravel()
    assert np.allclose(got.ravel()[ok], want[ok], rtol=1e-12, atol=0)
    g = rng.random(shape)
    want_p = (W * g.reshape(-1, 1)).sum(0) / W.sum(0)
    assert np.allclose(t.interpolate_to_particles(g), want_p, rtol=1e-12, atol=0)
    assert np.allclose(t.S_c, (W * vol).sum(1), rtol=1e-12, atol=0)


def test_interpolation_constant_exact_and_smooth_field_second_order():
    errs = []
    for n in (16, 32, 64):
        dx = 1.0 / n
        shape = (n, n)
        # particles on a lattice offset from the cell centres, twice as fine
        s = dx / 2
        g = (np.arange(2 * n) + 0.25) * s
        pos = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
        t = Transfer(shape, dx, h=1.3 * s * 2, periodic=[True, True])
        t.bind(pos, np.full(len(pos), s * s))
        const, _ = t.interpolate_to_grid(np.full(len(pos), 3.25))
        assert np.max(np.abs(const - 3.25)) < 1e-13
        f = np.sin(2 * np.pi * pos[:, 0]) * np.cos(2 * np.pi * pos[:, 1])
        grid, _ = t.interpolate_to_grid(f)
        xc = (np.arange(n) + 0.5) * dx
        X, Y = np.meshgrid(xc, xc, indexing="ij")
        errs.append(np.max(np.abs(grid - np.sin(2 * np.pi * X) * np.cos(2 * np.pi * Y))))
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # a symmetric kernel with h ∝ spacing: O(h²) smoothing error
    assert np.all(orders > 1.8), (errs, orders)
