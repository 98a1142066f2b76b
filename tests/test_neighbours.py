"""The cell-list neighbour search agrees with brute force, in 1, 2 and 3 D."""

import numpy as np
import pytest

from sphastro.core.neighbours import (
    brute_force_lists,
    choose_cell_size,
    neighbour_lists,
    pack_lists,
    row_lengths,
    unpack_lists,
)
from sphastro.core.neighbours.packed import MAX_PARTICLES, NEAR


def _plain(*args, **kwargs):
    """The lists of :func:`neighbour_lists` as plain 32-bit CSR rows."""
    return unpack_lists(*neighbour_lists(*args, **kwargs))


def _compare(x, radius, lo, size, periodic, parallel):
    start, index = _plain(x, radius, lo, size, periodic, parallel=parallel)
    ref = brute_force_lists(x, radius, size, periodic)
    for i, expected in enumerate(ref):
        got = np.sort(index[start[i] : start[i + 1]])
        np.testing.assert_array_equal(got, expected, err_msg=f"particle {i}")
    return start


def _record_grids(monkeypatch):
    """The cell sides of the grids the builds prepare (a list that fills as they run)."""
    from sphastro.core.neighbours import lists

    built = []
    prepare = lists._prepare

    def counted(k):
        def run(*args):
            built.append(args[5])  # the cell side
            return prepare[k](*args)

        return run

    monkeypatch.setattr(lists, "_prepare", (counted(0), counted(1)))
    return built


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
    start, index = _plain(x, radius, np.zeros(1), np.ones(1), np.ones(1, bool))
    assert sorted(index[start[0] : start[1]]) == [0, 1]
    start, index = _plain(x, radius, np.zeros(1), np.ones(1), np.zeros(1, bool))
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


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("periodic", [False, True])
def test_rows_of_small_radius_use_a_grid_of_finer_cells(monkeypatch, parallel, periodic):
    """A remnant and its debris: 2400 particles in a clump with R ~ 0.02, 600 around it
    with R 0.3-0.6. The 90th percentile sets the cells (a quarter of it, 0.12), 6x the
    clump's radius; its rows are then gathered on a second grid of cells of the median
    radius, the others on the first. Both grids are built, and every row is exact."""
    from sphastro.core.neighbours import lists

    rng = np.random.default_rng(11)
    clump = 0.75 + 0.05 * rng.random((2400, 3))
    debris = 1.5 * rng.random((600, 3))
    x = np.concatenate([clump, debris])
    radius = np.concatenate([rng.uniform(0.016, 0.024, 2400), rng.uniform(0.3, 0.6, 600)])
    size = np.full(3, 1.5)
    cell, _ = choose_cell_size(radius, size)
    assert cell > lists.FINE_RATIO * np.median(radius)
    built = _record_grids(monkeypatch)
    start = _compare(x, radius, np.zeros(3), size, np.full(3, periodic), parallel)
    np.testing.assert_allclose(built, [cell, np.median(radius)])
    assert start[-1] > 20 * x.shape[0]


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("periodic", [False, True])
def test_rows_of_large_radius_use_a_grid_of_wider_cells(monkeypatch, parallel, periodic):
    """A remnant, its debris and ejecta farther out with still larger h: 2400 particles
    in a clump (R ~ 0.02), 600 around it (R 0.3-0.6) and 300 in a box of side 8 (R 1-2,
    more than WIDE_SPLIT cells). The rows of the ejecta are gathered on a third grid, of
    cells WIDE_RATIO times the first grid's; the first grid is sparse and keeps the
    offsets of its columns of cells, and every row is exact."""
    from sphastro.core.neighbours import build_cells, lists

    rng = np.random.default_rng(12)
    clump = 3.75 + 0.05 * rng.random((2400, 3))
    debris = 3.0 + 1.5 * rng.random((600, 3))
    ejecta = 8.0 * rng.random((300, 3))
    x = np.concatenate([clump, debris, ejecta])
    radius = np.concatenate([rng.uniform(0.016, 0.024, 2400), rng.uniform(0.3, 0.6, 600),
                             rng.uniform(1.0, 2.0, 300)])  # fmt: skip
    size = np.full(3, 8.0)
    cell, sparse = choose_cell_size(radius, size)
    assert sparse and np.mean(radius > lists.WIDE_SPLIT * cell) > lists.WIDE_ROWS
    ncell, columns, _, keys = build_cells(x, np.zeros(3), size, np.full(3, periodic), cell,
                                          sparse)  # fmt: skip
    assert keys.size == x.shape[0] and columns.size == ncell[0] * ncell[1] + 1
    built = _record_grids(monkeypatch)
    start = _compare(x, radius, np.zeros(3), size, np.full(3, periodic), parallel)
    np.testing.assert_allclose(built, [cell, np.median(radius), lists.WIDE_RATIO * cell])
    assert start[-1] > 20 * x.shape[0]


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("dim,periodic_axes", [(1, "all"), (2, "first"), (3, "none"), (3, "all")])
def test_verlet_lists_reused_within_the_local_bound_miss_no_pair(dim, periodic_axes, parallel):
    """Lists built at x_ref stay complete for every h up to verlet_h_limit after the
    particles moved: two clumps moving towards each other by far more than the skin (as
    two planets on a collision course), plus random jitter, checked pair by pair against
    brute force."""
    from sphastro.core.sph import verlet_h_limit

    rng = np.random.default_rng(7 + dim)
    n = {1: 300, 2: 1000, 3: 3000}[dim]
    size = np.ones(dim)
    periodic = np.ones(dim, bool) if periodic_axes == "all" else np.arange(dim) == 0
    if periodic_axes == "none":
        periodic = np.zeros(dim, bool)
    kappa = 2.0
    h0 = 0.6 * (1.0 / n) ** (1.0 / dim) * rng.uniform(0.7, 1.3, n)
    r_build = 1.3 * kappa * h0
    # Huge radii (debris): in 3D, 2% cover more than 125 cells (the coarse grid's case),
    # one more than 125 coarse cells (the whole-box case).
    big = rng.random(n) < 0.02
    r_build[big] = 0.25
    r_build[0] = 0.45
    h0 = r_build / (1.3 * kappa)
    x_ref = rng.random((n, dim))
    x_ref[:, 0] = np.where(x_ref[:, 0] < 0.5, 0.6 * x_ref[:, 0], 0.4 + 0.6 * x_ref[:, 0])
    start, index = _plain(x_ref, r_build, np.zeros(dim), size, periodic)
    stream = np.where(x_ref[:, 0] < 0.5, 1.0, -1.0)[:, None] * np.eye(dim)[0]
    x = x_ref + 0.1 * stream + 0.01 * kappa * h0[:, None] * rng.standard_normal((n, dim))
    # A few fast particles (debris) crossing into the other clump: the pairs they form
    # were never listed, so only a local bound that sees them keeps the lists complete.
    fast = rng.choice(np.flatnonzero(x_ref[:, 0] < 0.5), 10, replace=False)
    x[fast, 0] = 0.75 + 0.1 * rng.random(10)
    for k in np.flatnonzero(periodic):
        x[:, k] %= 1.0
    for k in np.flatnonzero(~periodic):
        x[:, k] = np.clip(x[:, k], 1e-6, 1 - 1e-6)
    lo, box = np.zeros(dim), size.copy()
    h_limit = np.empty(n)
    lowest = verlet_h_limit(x, x_ref, r_build, kappa, lo, box, periodic,
                            float(np.median(r_build)), h_limit, parallel)  # fmt: skip
    assert lowest == h_limit.min()
    h = np.minimum(h_limit, 1.2 * h0)  # grow h as far as the lists allow
    # The bulk motion alone does not void the lists (the global bound delta_i + delta_max
    # would: 0.2 > the skin 0.3 kappa h everywhere); only particles whose cells reach
    # across the gap (0.2 wide after the motion) or near the debris lose their margin.
    assert np.mean(h_limit > h0) > 0.6
    assert 0.2 > 0.3 * kappa * h0.max()
    ref = brute_force_lists(x, kappa * h, size, periodic)
    for i, expected in enumerate(ref):
        if h[i] <= 0:
            continue
        listed = set(index[start[i] : start[i + 1]].tolist())
        missing = [j for j in expected if j not in listed and h[j] > 0]
        assert not missing, f"particle {i}: pairs {missing} missing from the reused list"


def test_displacement_spread_is_zero_for_a_rigid_translation_and_local():
    from sphastro.core.neighbours import displacement_spread

    rng = np.random.default_rng(3)
    x = rng.random((1000, 3)) * np.array([4.0, 1.0, 1.0])
    delta = np.zeros_like(x)
    delta[:, 0] = 0.7  # everything moved together
    radius = np.full(1000, 0.1)
    args = (np.zeros(3), np.array([4.0, 1.0, 1.0]), np.zeros(3, bool), 0.1)
    assert np.all(displacement_spread(x, delta, radius, *args) == 0.0)
    # One fast particle near x = 3.9 widens the spread only around itself.
    delta[np.argmax(x[:, 0])] = [0.0, 0.5, 0.0]
    spread = displacement_spread(x, delta, radius, *args)
    assert np.all(spread[x[:, 0] < 3.5] == 0.0)
    assert spread.max() == pytest.approx(np.hypot(0.7, 0.5))


def test_displacement_spread_bounds_every_relative_displacement_and_is_tight():
    """The spread bounds |delta_i - delta_j| for every j now within R_i (checked pair by
    pair), and it is tight where it can be: a random field plus a shear, as in a flow.

    Measured on this field: the largest ratio of the true maximum to the spread is
    0.9994, so a spread 20% too small fails the first assertion; the median ratio is
    0.635 with the farthest corner of the box (0.486 with the box's diagonal, the bound
    before it, which fails the second)."""
    from sphastro.core.neighbours import displacement_spread

    rng = np.random.default_rng(5)
    n = 2000
    x = rng.random((n, 3))
    radius = np.full(n, 0.1)
    delta = 0.01 * rng.standard_normal((n, 3))
    delta[:, 0] += 0.05 * x[:, 1]  # a shear
    spread = displacement_spread(x, delta, radius, np.zeros(3), np.ones(3), np.zeros(3, bool),
                                 0.1)  # fmt: skip
    ref = brute_force_lists(x, radius, np.ones(3), np.zeros(3, bool))
    true = np.zeros(n)
    for i, js in enumerate(ref):
        near = js[np.linalg.norm(x[js] - x[i], axis=1) < radius[i]]
        true[i] = np.linalg.norm(delta[near] - delta[i], axis=1).max()
    assert np.all(spread >= true)
    ok = true > 0  # (a particle alone within its radius has nothing to bound)
    assert np.median(true[ok] / spread[ok]) > 0.6


@pytest.mark.parametrize("parallel", [False, True])
def test_displacement_spread_shared_within_a_cell_still_bounds_each_particle(parallel):
    """A cell's particles share the merged box of the cells their cubes overlap only where
    those cells are the same: with radii from half to 1.6 times the cell side (cubes of
    2-4 cells a side, several per cell), a periodic axis and open ones, and thin slabs
    along z each displaced its own way, the spread still bounds |delta_i - delta_j| for
    every j within R_i, pair by pair."""
    from sphastro.core.neighbours import displacement_spread

    rng = np.random.default_rng(9)
    n = 3000
    x = rng.random((n, 3))
    cell = 0.08
    radius = cell * rng.uniform(0.5, 1.6, n)
    delta = 0.01 * rng.standard_normal((n, 3))
    # Slabs along z moving each its own way (10 times the noise): a missed cell shows.
    delta[:, 0] += 0.1 * rng.standard_normal(64)[(x[:, 2] * 64).astype(int)]
    periodic = np.array([True, False, False])
    spread = displacement_spread(x, delta, radius, np.zeros(3), np.ones(3), periodic, cell,
                                 parallel=parallel)  # fmt: skip
    ref = brute_force_lists(x, radius, np.ones(3), periodic)
    for i, js in enumerate(ref):
        d = x[js] - x[i]
        d[:, 0] -= np.round(d[:, 0])  # minimum image on the periodic axis
        near = js[np.linalg.norm(d, axis=1) < radius[i]]
        assert np.linalg.norm(delta[near] - delta[i], axis=1).max() <= spread[i], i


@pytest.mark.parametrize("parallel", [False, True])
def test_a_guess_of_the_list_lengths_gives_the_same_lists(parallel):
    """``room``: one pass filling rows of guessed length, the overflowed rows gathered
    again. Exact, too short (every row overflows), partly wrong and generous guesses all
    give the lists of the two-pass build, pair for pair and in the same order; so do
    builds in several blocks of rows (one-sided pairs then reach rows of earlier blocks,
    and blocks hold overflowed rows)."""
    rng = np.random.default_rng(11)
    x = np.concatenate([rng.normal(size=(800, 3)) * 0.3, rng.normal(size=(4, 3)) * 20.0])
    radius = np.concatenate([rng.uniform(0.05, 0.15, 800), np.full(4, 30.0)])
    lo, size = x.min(0) - 1e-9, np.ptp(x, 0) + 2e-9
    periodic = np.zeros(3, bool)
    ref = neighbour_lists(x, radius, lo, size, periodic, parallel=parallel)
    exact = np.diff(ref[0])
    guesses = {
        "exact": exact,
        "zero": np.zeros_like(exact),
        "half": exact // 2,
        "mixed": np.where(np.arange(exact.size) % 3 == 0, 0, 3 * exact),
    }
    # One-sided pairs (closer than one radius, not the other) for the symmetrisation.
    r = np.linalg.norm(x[:, None] - x[None], axis=-1)
    assert (
        np.sum((r < np.maximum.outer(radius, radius)) & (r >= np.minimum.outer(radius, radius)))
        > 100
    )
    for name, room in [*guesses.items(), ("none", None)]:
        for blocks in (1, 3, 7):
            got = neighbour_lists(x, radius, lo, size, periodic, parallel=parallel, room=room,
                                  blocks=blocks)  # fmt: skip
            np.testing.assert_array_equal(got[0], ref[0], err_msg=f"{name}, {blocks} blocks")
            np.testing.assert_array_equal(got[1], ref[1], err_msg=f"{name}, {blocks} blocks")
    _compare(x, radius, lo, size, periodic, parallel)


def test_packed_offsets_round_trip_at_the_edges_of_one_and_two_words():
    """Offsets of one word (|d| <= NEAR) and of two (beyond, either sign, up to the
    largest, 2^27 - 1 places) come back as the indices packed, in order; a one-word
    offset takes one word."""
    i = 40_000
    far = MAX_PARTICLES - 1 - i  # the largest offset ahead of row i
    row = np.array([i, i + NEAR, i - NEAR, i + NEAR + 1, i - NEAR - 1, i + 65_535, i + 65_536,
                    0, i + far, i + 1, i - 1, 3 * NEAR])  # fmt: skip
    offsets = np.zeros(i + 2, dtype=np.int64)
    offsets[i + 1] = row.size  # rows 0..i-1 empty, row i holds them all
    start, words = pack_lists(offsets, row)
    one = np.abs(row - i) <= NEAR
    assert start[-1] == one.sum() + 2 * (~one).sum()
    back_start, back = unpack_lists(start, words)
    np.testing.assert_array_equal(back_start, offsets)
    np.testing.assert_array_equal(back, row)
    assert row_lengths(start, words)[i] == row.size


@pytest.mark.parametrize("parallel", [False, True])
def test_lists_far_in_memory_match_brute_force(parallel):
    """Particles in random order (a quarter of the neighbours more than NEAR places
    away, two words each), varied radii and one-sided pairs: the packed lists hold the
    brute-force pairs (rows sampled), a build in blocks with a wrong guess of the lengths
    gives the same words, and packing the plain rows again gives them too."""
    rng = np.random.default_rng(5)
    n = 60_000
    x = rng.random((n, 3))
    radius = 0.045 * rng.uniform(0.6, 1.4, n)
    lo, size, periodic = np.zeros(3), np.ones(3), np.array([True, False, False])
    start, words = neighbour_lists(x, radius, lo, size, periodic, parallel=parallel)
    offsets, index = unpack_lists(start, words)
    rows = np.repeat(np.arange(n), np.diff(offsets))
    # The two-word path is exercised: (1 - NEAR / n)^2 = 0.27 of random pairs lie beyond
    # NEAR (measured 0.264), and each takes two words.
    far = np.mean(np.abs(index - rows) > NEAR)
    assert far > 0.2
    assert start[-1] == round((1 + far) * index.size)
    for i in rng.choice(n, 200, replace=False):
        d = x - x[i]
        d[:, 0] -= np.round(d[:, 0])
        near = np.flatnonzero(np.sqrt((d**2).sum(1)) < np.maximum(radius, radius[i]))
        np.testing.assert_array_equal(np.sort(index[offsets[i] : offsets[i + 1]]), near,
                                      err_msg=f"particle {i}")  # fmt: skip
    again = neighbour_lists(x, radius, lo, size, periodic, parallel=parallel,
                            room=np.diff(offsets) // 2, blocks=5)  # fmt: skip
    np.testing.assert_array_equal(again[0], start)
    np.testing.assert_array_equal(again[1], words)
    repacked = pack_lists(offsets, index)
    np.testing.assert_array_equal(repacked[0], start)
    np.testing.assert_array_equal(repacked[1], words)


def test_a_checkpoint_of_32_bit_lists_loads_packed(tiny_planet):
    """Hydrodynamics state written before the lists were packed (32-bit rows) loads as
    the packed lists of the same rows, and the run goes on with them."""
    import astropy.units as u

    from sphastro import Simulation

    sim = Simulation(tiny_planet.scene(), progress=False)
    hydro = sim.modules[0]
    state = hydro.state()
    old = dict(state)
    old["lists_start"], old["lists_index"] = unpack_lists(state["lists_start"],
                                                          state["lists_index"])  # fmt: skip
    old["_start"] = old["lists_start"]
    assert old["lists_index"].dtype == np.int32
    hydro.load_state(old)
    np.testing.assert_array_equal(hydro.neighbour_lists[0], state["lists_start"])
    np.testing.assert_array_equal(hydro.neighbour_lists[1], state["lists_index"])
    np.testing.assert_array_equal(hydro.neighbour_count, np.diff(old["lists_start"]))
    sim.run(sim.time + 0.1 * u.h)
    assert np.isfinite(sim.particles.positions).all()


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("dim,periodic_axes", [(1, "all"), (2, "first"), (3, "none"), (3, "all")])
def test_listed_within_tells_which_lists_still_hold_every_particle_in_reach(
    dim, periodic_axes, parallel
):
    """Lists built, then the particles moved by about the margin: for each particle,
    whether its row holds every particle now within a reach, against the pairs found by
    brute force; with reaches from inside the margin to past it (both answers occur),
    and one that covers most of the box (the scan of every particle)."""
    from sphastro.core.neighbours import listed_within

    rng = np.random.default_rng(5 + dim)
    n = {1: 200, 2: 600, 3: 1500}[dim]
    size = np.ones(dim)
    periodic = {"none": np.zeros(dim, bool), "all": np.ones(dim, bool),
                "first": np.arange(dim) == 0}[periodic_axes]  # fmt: skip
    lo = np.zeros(dim)
    spacing = (1.0 / n) ** (1.0 / dim)
    x_ref = rng.random((n, dim))
    r_build = 2.5 * spacing * rng.uniform(0.8, 1.2, n)
    r_build[0] = 0.4
    lists = neighbour_lists(x_ref, r_build, lo, size, periodic)
    start, index = unpack_lists(*lists)
    x = x_ref + 0.3 * spacing * rng.standard_normal((n, dim))
    for k in range(dim):
        x[:, k] = x[:, k] % 1.0 if periodic[k] else np.clip(x[:, k], 1e-6, 1 - 1e-6)
    queries = np.arange(n)
    reach = r_build * rng.uniform(0.5, 1.2, n)
    got = listed_within(x, queries, reach, *lists, lo, size, periodic, parallel=parallel)
    d = x[:, None, :] - x[None, :, :]
    d -= np.where(periodic, np.round(d), 0.0)
    r2 = np.einsum("ijk,ijk->ij", d, d)
    expected = np.array([set(np.flatnonzero(r2[i] < reach[i] ** 2)).issubset(
        index[start[i]:start[i + 1]].tolist()) for i in range(n)])  # fmt: skip
    np.testing.assert_array_equal(got, expected)
    assert 0 < expected.sum() < n, expected.mean()
