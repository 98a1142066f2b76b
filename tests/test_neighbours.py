"""The cell-list neighbour search agrees with brute force, in 1, 2 and 3 D."""

import numpy as np
import pytest

from sphastro.core.neighbours import brute_force_lists, choose_cell_size, neighbour_lists


def _compare(x, radius, lo, size, periodic, parallel):
    start, index = neighbour_lists(x, radius, lo, size, periodic, parallel=parallel)
    ref = brute_force_lists(x, radius, size, periodic)
    for i, expected in enumerate(ref):
        got = np.sort(index[start[i] : start[i + 1]])
        np.testing.assert_array_equal(got, expected, err_msg=f"particle {i}")
    return start


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("periodic_axes", ["none", "all", "first"])
def test_matches_brute_force_with_varied_radii(dim, periodic_axes, parallel):
    rng = np.random.default_rng(42 + dim)
    n = {1: 400, 2: 600, 3: 700}[dim]
    size = np.array([1.0, 0.8, 0.6][:dim])
    # Clustered particles: half in a small clump, radii varying by a factor ~10.
    x = rng.random((n, dim)) * size
    x[: n // 2] = 0.3 * size + 0.05 * rng.random((n // 2, dim)) * size
    radius = np.where(np.arange(n) < n // 2, 0.02, 0.15) * rng.uniform(0.5, 1.5, n)
    periodic = {
        "none": np.zeros(dim, bool),
        "all": np.ones(dim, bool),
        "first": np.arange(dim) == 0,
    }[periodic_axes]
    start = _compare(x, radius, np.zeros(dim), size, periodic, parallel)
    assert start[-1] > n  # found real neighbours, not only self


def test_periodic_wrap_finds_neighbours_across_the_boundary():
    x = np.array([[0.01], [0.99], [0.5]])
    radius = np.full(3, 0.05)
    start, index = neighbour_lists(x, radius, np.zeros(1), np.ones(1), np.ones(1, bool))
    assert sorted(index[start[0] : start[1]]) == [0, 1]
    start, index = neighbour_lists(x, radius, np.zeros(1), np.ones(1), np.zeros(1, bool))
    assert sorted(index[start[0] : start[1]]) == [0]


def test_small_periodic_box_covered_by_the_radius():
    rng = np.random.default_rng(1)
    x = rng.random((50, 2))
    radius = np.full(50, 0.45)  # the search covers nearly the whole box: no duplicates
    _compare(x, radius, np.zeros(2), np.ones(2), np.ones(2, bool), parallel=True)


def test_periodic_box_smaller_than_two_radii_is_refused():
    with pytest.raises(ValueError, match="periodic box"):
        neighbour_lists(np.array([[0.1], [0.2]]), np.full(2, 0.6), np.zeros(1), np.ones(1),
                        np.ones(1, bool))  # fmt: skip


@pytest.mark.parametrize("parallel", [False, True])
def test_cluster_with_distant_particles_uses_a_sparse_grid(parallel):
    """A planet next to vacuum: 3000 particles in a unit sphere plus a few far away with
    huge search radii. The cell size stays set by the cluster (outliers must not make
    the cells so large that the cluster lands in a few of them, O(N^2)), the grid goes
    sparse, the outliers fall back to a scan of all particles, and the lists are exact."""
    rng = np.random.default_rng(7)
    cluster = rng.normal(size=(3000, 3)) * 0.3
    far = rng.normal(size=(5, 3)) * 100.0
    x = np.concatenate([cluster, far])
    radius = np.concatenate([np.full(3000, 0.08), np.full(5, 150.0)])
    lo = x.min(0) - 1e-9
    size = np.ptp(x, 0) + 2e-9
    cell, sparse = choose_cell_size(radius, size)
    assert sparse and cell < 0.1
    _compare(x, radius, lo, size, np.zeros(3, bool), parallel)
