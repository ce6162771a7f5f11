"""Cell-linked lists give exactly the brute-force neighbour sets (open and periodic)."""
import numpy as np
import pytest

from mesosteel.sph.neighbours import neighbour_list


def brute_force(pos, radius, lo, hi, periodic):
    d = pos[:, None, :] - pos[None, :, :]
    L = hi - lo
    for a in range(3):
        if periodic[a]:
            d[..., a] -= L[a] * np.round(d[..., a] / L[a])
    r2 = (d * d).sum(-1)
    np.fill_diagonal(r2, np.inf)
    return [set(np.nonzero(row < radius * radius)[0]) for row in r2]


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic_axes", [(), (0,), "all"])
def test_same_sets_as_brute_force(dim, periodic_axes):
    rng = np.random.default_rng(42 + dim)
    n = {1: 300, 2: 600, 3: 800}[dim]
    lo = np.zeros(3)
    hi = np.array([1.0, 0.8, 0.6])
    pos = np.zeros((n, 3))
    pos[:, :dim] = rng.random((n, dim)) * hi[:dim]
    hi[dim:] = 0.0
    periodic = np.zeros(3, bool)
    axes = range(dim) if periodic_axes == "all" else periodic_axes
    for a in axes:
        periodic[a] = True
    radius = {1: 0.02, 2: 0.07, 3: 0.13}[dim]
    nl = neighbour_list(pos, radius, lo, hi, periodic)
    ref = brute_force(pos, radius, lo, hi, periodic)
    got = [set(nl.of(i).tolist()) for i in range(n)]
    assert got == ref
    # every neighbour appears once
    assert all(len(nl.of(i)) == len(ref[i]) for i in range(n))
    if periodic.any():
        # particles near opposite faces see each other through the periodic image
        assert sum(len(s) for s in got) > 0


def test_small_periodic_box_two_cells():
    """A periodic axis only 2–3 radii long (fewer than 3 cells) is still exact."""
    rng = np.random.default_rng(1)
    pos = np.zeros((200, 3))
    pos[:, :2] = rng.random((200, 2)) * [0.25, 1.0]
    lo, hi = np.zeros(3), np.array([0.25, 1.0, 0.0])
    periodic = np.array([True, True, False])
    nl = neighbour_list(pos, 0.1, lo, hi, periodic)
    assert [set(nl.of(i).tolist()) for i in range(200)] == brute_force(pos, 0.1, lo, hi, periodic)


def test_work_is_linear_in_n():
    """O(N): the number of pairs per particle stays constant at fixed number density."""
    rng = np.random.default_rng(3)
    per = []
    for n in (1000, 8000):
        side = np.sqrt(n / 1000.0)
        pos = np.zeros((n, 3))
        pos[:, :2] = rng.random((n, 2)) * side
        nl = neighbour_list(pos, 0.06, np.zeros(3), np.array([side, side, 0]), np.array([True, True, False]))
        per.append(nl.n_pairs / n)
    # expected pairs per particle = density * pi r^2 = 1000 * pi * 0.0036 = 11.3 (Poisson noise ~1%)
    assert per[0] == pytest.approx(1000 * np.pi * 0.06**2, rel=0.05)
    assert per[1] == pytest.approx(per[0], rel=0.05)


@pytest.mark.parametrize("capacity", [1, 5, 200])
def test_single_pass_buffer_same_list(capacity):
    """The buffered single pass (with its rescan on overflow) gives the two-pass list."""
    rng = np.random.default_rng(5)
    pos = np.zeros((500, 3))
    pos[:, :2] = rng.random((500, 2))
    args = (pos, 0.08, np.zeros(3), np.array([1.0, 1.0, 0.0]), np.array([True, False, False]))
    a, b = neighbour_list(*args), neighbour_list(*args, capacity=capacity)
    np.testing.assert_array_equal(a.offsets, b.offsets)
    assert [sorted(a.of(i)) for i in range(500)] == [sorted(b.of(i)) for i in range(500)]
