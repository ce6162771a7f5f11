"""The non-stencil pieces of the distributed martensite/bainite models, without MPI: slabs
of the grain labels and ids are the planes of the whole grid, plate moments summed per slab
are those of the whole grid (exact integers), and one-rank-only subclasses are refused
under mpiexec."""
from __future__ import annotations

import numpy as np
import pytest

from mesosteel.config import load_case
from mesosteel.errors import CaseError
from mesosteel.parallel.slab import split
from mesosteel.pf import martensite as martensite_module
from mesosteel.pf.martensite import Martensite
from mesosteel.pf.martensite_analysis import _moment_sums, second_moments
from mesosteel.pf.microstructure import grain_ids, slab_labels_and_ids, voronoi_labels


@pytest.mark.parametrize("n_seeds", [5, 70], ids=["kernel", "kdtree"])  # both paths of voronoi_labels
def test_slabs_of_labels_and_ids_are_planes_of_the_grid(n_seeds):
    shape = (13, 7, 6)
    seeds = np.random.default_rng(1).random((n_seeds, 3)) * np.array(shape)
    labels = voronoi_labels(shape, seeds)
    ids = grain_ids(labels)
    for size in (1, 2, 3, 4):
        parts = [slab_labels_and_ids(shape, seeds, i0, nx) for i0, nx in split(shape[0], size)]
        assert np.array_equal(np.concatenate([p[0] for p in parts]), labels), size
        assert np.array_equal(np.concatenate([p[1] for p in parts]), ids), size


def test_plate_moments_per_slab_add_up_exactly():
    rng = np.random.default_rng(2)
    ids = rng.integers(3, 6, size=(12, 9, 8))
    mask = rng.random(ids.shape) < 0.4
    whole = _moment_sums(ids, mask, 3, 3, 0)
    parts = sum(_moment_sums(ids[i0:i0 + nx], mask[i0:i0 + nx], 3, 3, i0) for i0, nx in split(12, 4))
    assert np.array_equal(whole, parts)
    # against the textbook float formula: mean and covariance of the masked coordinates;
    # both are exact to a few ulp of values O(10), hence 1e-12
    cnt, mean, M = second_moments(ids, mask, 3, 3)
    for p in range(3):
        x = np.argwhere(mask & (ids == 3 + p)).astype(float)
        assert cnt[p] == len(x)
        np.testing.assert_allclose(mean[p], x.mean(axis=0), rtol=0, atol=1e-12)
        np.testing.assert_allclose(M[p], np.cov(x.T, bias=True), rtol=0, atol=1e-12)


class _TwoRanks:
    size, rank = 2, 0


def test_one_rank_subclass_is_refused_under_mpiexec(monkeypatch):
    class OneRank(Martensite):
        distributed = False

    case = load_case({"model": "martensite", "grid": {"shape": [10, 10, 10]}})
    monkeypatch.setattr(martensite_module, "get_comm", lambda: _TwoRanks())
    with pytest.raises(CaseError, match="OneRank runs on one rank"):
        OneRank(case)
