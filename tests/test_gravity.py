"""Self-gravity: direct summation against rebound, the tree against direct summation, and
the potential energies of spheres against their analytic values."""

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest
from tests_helpers import plummer_sphere, uniform_sphere

from sphastro import gravity
from sphastro.core import softening
from sphastro.reference import rebound_gravity


def _rel(a, b):
    return np.linalg.norm(a - b, axis=1) / np.linalg.norm(b, axis=1)


@pytest.mark.parametrize("eps", [0.0, 0.02])
def test_direct_summation_agrees_with_rebound_basic(eps):
    """Same pair sums in another order and another code: agreement to round-off (the
    issue asks 1e-10; measured ~6e-15)."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=(400, 3)) * u.pc
    m = rng.uniform(0.5, 2.0, 400) * u.M_sun
    ours = gravity.accelerations(x, m, softening=eps * u.pc, method="direct")
    ref = rebound_gravity.accelerations(x, m, softening=eps * u.pc)
    assert ours.unit == u.pc / u.s**2
    assert _rel(ours.value, ref.to_value(ours.unit)).max() < 1e-10


def test_potential_energy_agrees_with_rebound():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(300, 3)) * u.au
    m = rng.uniform(0.1, 1.0, 300) * u.M_earth
    phi = gravity.potential(x, m, softening=0 * u.au, method="direct")
    w = 0.5 * np.sum(m * phi)
    ref = rebound_gravity.potential_energy(x, m, softening=0 * u.au)
    assert abs((w / ref).decompose().value - 1) < 1e-10


@pytest.fixture(scope="module")
def plummer_20k():
    x = plummer_sphere(20_000, seed=1)
    m = np.full(len(x), 1.0 / len(x))
    direct = gravity.accelerations(x, m, method="direct", softening=0.0, G=1.0)
    return x, m, direct


# Tree bounds at N = 2e4, theta = 0.5, no softening: the values measured at this N and
# theta with local expansions (median 1.13e-4, p99 5.81e-4, max 4.30e-3; the group walk
# alone: 1.12e-4, 5.77e-4, 4.24e-3; the walk is deterministic, so they move only when the
# code does) times 1.3 (1.4 for the max, set by one particle). An opening criterion 1.3x
# too loose (theta = 0.65) gives 3.2e-4 / 1.8e-3 / 1.4e-2 and fails all three.
TREE_BOUNDS = {"median": 1.13e-4 * 1.3, "p99": 5.81e-4 * 1.3, "max": 4.30e-3 * 1.4}


def _error_stats(err):
    return {"median": np.median(err), "p99": np.percentile(err, 99), "max": err.max()}


@pytest.mark.parametrize("local", [True, False])
def test_tree_matches_direct_on_a_plummer_sphere(plummer_20k, local):
    """theta = 0.5 with quadrupoles, with local expansions (the default) or the group walk
    alone, bounded at this N (above)."""
    x, m, direct = plummer_20k
    kw = dict(softening=0.0, G=1.0, local_expansions=local)
    tree = gravity.accelerations(x, m, method="tree", opening_angle=0.5, **kw)
    stats = _error_stats(_rel(tree, direct))
    for key, bound in TREE_BOUNDS.items():
        assert stats[key] < bound, (key, stats)
    # Smaller opening angles are more accurate (the knob works: measured median 1.8e-5
    # at 0.3, 6x below 0.5's).
    tight = _rel(gravity.accelerations(x, m, opening_angle=0.3, **kw), direct)
    assert np.median(tight) < 0.3 * stats["median"]


def test_tree_is_more_accurate_than_rebounds_at_equal_opening_angle(plummer_20k):
    """rebound's tree (monopoles) at theta = 0.5 on the same sphere and reference:
    measured median 1.4e-3 and p99 9.0e-3, 12x and 16x ours. Ours must stay 5x better in
    both: a tree that lost its quadrupoles, or opened too few nodes, would not."""
    from sphastro.studies.gravity import rebound_acc, rebound_force, rebound_rows, rebound_sim

    x, m, direct = plummer_20k
    ours = _error_stats(_rel(gravity.accelerations(x, m, method="tree", opening_angle=0.5,
                                                   softening=0.0, G=1.0), direct))  # fmt: skip
    sim = rebound_sim(x, m, "tree", 0.5)
    rows, _ = rebound_rows(sim, x)
    rebound_force(sim)
    theirs = _error_stats(_rel(rebound_acc(sim, rows), direct))
    for key in ("median", "p99"):
        assert ours[key] < 0.2 * theirs[key], (key, ours, theirs)


# The relative opening criterion (force_accuracy alpha = 1e-3, opening angle at most 1.0)
# on the same sphere, its |a| from the geometric pass: measured median 1.51e-4, p99
# 6.43e-4, max 1.57e-3 (the group walk alone: 1.44e-4, 6.23e-4, 1.61e-3); bounds 1.3x
# those. Without the relative test (the geometric criterion at theta = 1.0 alone) the
# errors are 1.7e-3 / 1.1e-2 / 5.8e-2 and fail all three.
RELATIVE_BOUNDS = {"median": 1.51e-4 * 1.3, "p99": 6.43e-4 * 1.3, "max": 1.57e-3 * 1.3}


def test_relative_opening_criterion_meets_its_accuracy(plummer_20k):
    """force_accuracy bounds the error where theta = 1.0 alone does not; a looser alpha
    (1e-2: measured p99 2.6e-3) is less accurate, the knob works."""
    x, m, direct = plummer_20k
    kw = dict(softening=0.0, G=1.0, opening_angle=1.0)
    stats = _error_stats(_rel(gravity.accelerations(x, m, force_accuracy=1e-3, **kw), direct))
    for key, bound in RELATIVE_BOUNDS.items():
        assert stats[key] < bound, (key, stats)
    loose = _error_stats(_rel(gravity.accelerations(x, m, force_accuracy=1e-2, **kw), direct))
    assert loose["p99"] > 2.5 * stats["p99"]
    with pytest.raises(ValueError, match="force_accuracy"):
        gravity.accelerations(x, m, force_accuracy=-1e-3, **kw)
    with pytest.raises(ValueError, match="force_accuracy: applies to method='tree'"):
        gravity.accelerations(x, m, force_accuracy=1e-3, method="direct", **kw)


def test_tree_with_kernel_and_plummer_softening_matches_direct():
    """Per-particle softening 0.02-0.06 on a uniform sphere of 5000, theta = 0.5. Measured
    (plummer / cubic / wendland4): median 1.8e-4 / 2.1e-4 / 2.1e-4, p99 1.01e-3 / 1.09e-3 /
    1.08e-3, max 5.4e-3 / 4.4e-3 / 3.6e-3; bounds 1.3x the largest of the three."""
    x = uniform_sphere(5000, seed=2)
    m = np.full(len(x), 1.0 / len(x))
    eps = np.random.default_rng(0).uniform(0.02, 0.06, len(x))  # per-particle softening
    bounds = {"median": 2.1e-4 * 1.3, "p99": 1.09e-3 * 1.3, "max": 5.4e-3 * 1.3}
    for kernel in ("plummer", "cubic", "wendland4"):
        kw = dict(softening=eps, G=1.0, kernel=kernel)
        err = _rel(
            gravity.accelerations(x, m, **kw), gravity.accelerations(x, m, method="direct", **kw)
        )
        stats = _error_stats(err)
        for key, bound in bounds.items():
            assert stats[key] < bound, (kernel, key, stats)


def test_build_tree_returns_a_named_tree():
    """build_tree returns a Tree whose root holds every particle and the total mass; it
    unpacks in field order, as the walk takes it (``*tree``)."""
    from sphastro.core.gravity import LEAF_SIZE, Tree, build_tree

    rng = np.random.default_rng(8)
    n = 3000
    x = rng.normal(size=(n, 3))
    m = rng.uniform(0.5, 2.0, n)
    tree = build_tree(x, m, rng.uniform(0.01, 0.1, n), LEAF_SIZE)
    assert isinstance(tree, Tree)
    assert tree.node[0, 3] == pytest.approx(m.sum(), rel=1e-13)
    assert np.allclose(tree.node[0, :3], m @ x / m.sum(), rtol=0, atol=1e-13)
    assert tree.start[0] == 0 and tree.count[0] == n
    assert np.array_equal(np.sort(tree.order), np.arange(n))
    leaf = tree.n_child == 0
    assert tree.count[leaf].sum() == n and tree.count[leaf].max() <= LEAF_SIZE
    assert np.all(tree.first[leaf] == -1) and np.all(tree.first[~leaf] > np.flatnonzero(~leaf))
    assert tree._fields == ("node", "first", "n_child", "start", "count", "order")
    node, *_, order = tree
    assert node is tree.node and order is tree.order


def test_tree_builds_agree_and_each_node_holds_its_particles_moments():
    """The parallel build (the top's splits shared out, the subtrees on their own threads)
    gives the serial build's tree, to the bit; every node's particles fit in its cube; and
    its mass, centre of mass, traceless quadrupole, b_max and softenings are theirs. The scene
    has a wide cloud (several subtrees) and, alone in one octant, five tight clusters of
    20 (one of coincident particles): their chains of one-child nodes need more rows than
    a subtree's share of the scratch (checked: 176 nodes for 100 particles, share 114), so
    the serial redo of such subtrees is tested too."""
    from sphastro.core.gravity import LEAF_SIZE, build_tree

    rng = np.random.default_rng(12)
    cloud = rng.normal(size=(6000, 3)) - 20.0
    clusters = [c + rng.normal(size=(20, 3)) * 1e-10 for c in rng.uniform(5, 10, (4, 3))]
    clusters.append(np.full((20, 3), 7.0))
    x = np.concatenate([cloud, *clusters])
    n = len(x)
    m = rng.uniform(0.5, 2.0, n)
    eps = rng.uniform(0.01, 0.1, n)
    serial = build_tree(x, m, eps, LEAF_SIZE, parallel=False)
    tree = build_tree(x, m, eps, LEAF_SIZE, parallel=True)
    for a, b in zip(serial, tree, strict=True):
        assert np.array_equal(a, b)
    node, first, n_child, start, count, order = tree
    assert np.array_equal(np.sort(order), np.arange(n))
    for nd in range(first.size):
        j = order[start[nd] : start[nd] + count[nd]]
        mt = m[j].sum()
        com = m[j] @ x[j] / mt
        d = x[j] - com
        d2 = np.sum(d * d, axis=1)
        q = [np.sum(m[j] * (3 * d[:, a] * d[:, b] - (a == b) * d2))
             for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]  # fmt: skip
        # The quadrupole to 1e-9 of m d^2, or to the round-off of the offsets d themselves
        # (the positions' ulp, summed over up to ~40 levels): the tight clusters' d is
        # 1e-10 of their coordinates.
        ulp = 2.2e-16 * (1 + np.abs(com).max())
        dmax = np.sqrt(d2.max()) + 100 * ulp  # coincident particles: d is round-off
        assert node[nd, 3] == pytest.approx(mt, rel=1e-12)
        assert np.allclose(node[nd, :3], com, rtol=0, atol=100 * ulp)
        assert np.allclose(
            node[nd, 8:14], q, rtol=0, atol=1e-9 * mt * dmax**2 + 100 * mt * dmax * ulp
        )
        assert node[nd, 5] >= np.sqrt(d2.max()) - 100 * ulp
        assert np.all(np.ptp(x[j], axis=0) <= node[nd, 4])  # inside the node's cube
        assert node[nd, 6] == eps[j].max()
        assert node[nd, 7] == pytest.approx(m[j] @ eps[j] ** 2 / mt, rel=1e-12)
        if n_child[nd]:
            kids = np.arange(first[nd], first[nd] + n_child[nd])
            assert np.all(kids > nd) and start[kids[0]] == start[nd]
            assert np.array_equal(start[kids[1:]], start[kids[:-1]] + count[kids[:-1]])
            assert count[kids].sum() == count[nd]
            assert np.all(node[kids, 4] == 0.5 * node[nd, 4])
        else:
            assert count[nd] <= LEAF_SIZE or node[nd, 4] < 1e-11 * node[0, 4]


def test_tree_walk_is_exact_within_one_group_and_thread_independent():
    """Up to GROUP_SIZE particles form one group whose walk opens every leaf: the tree is
    then the direct sum; and each target's sums do not depend on the threads."""
    rng = np.random.default_rng(6)
    for n in (30, 4000):
        x = rng.normal(size=(n, 3))
        m = rng.uniform(0.5, 2.0, n)
        eps = rng.uniform(0.05, 0.3, n)
        for kernel in ("plummer", "cubic", "quintic"):
            kw = dict(softening=eps, G=1.0, kernel=kernel)
            par = gravity.potential(x, m, parallel=True, **kw)
            ser = gravity.potential(x, m, parallel=False, **kw)
            assert np.array_equal(par, ser), (n, kernel)
            if n == 30:
                direct = gravity.potential(x, m, method="direct", **kw)
                assert np.abs(par / direct - 1).max() < 1e-13, kernel
                a = gravity.accelerations(x, m, **kw)
                a_direct = gravity.accelerations(x, m, method="direct", **kw)
                assert _rel(a, a_direct).max() < 1e-13, kernel


def test_branch_free_kernel_term_matches_softened_pair():
    """The walk's branch-free kernel interpolation is the one of softened_pair."""
    from numba import njit

    from sphastro.core.kernels import KERNEL_SUPPORT

    tables = (softening.MASS_TABLE, softening.PHI_TABLE, softening.DMASS_TABLE, softening.CENTRAL)

    @njit
    def pair_mean(r2, ei, ej, kid, mass_t, phi_t, dmass_t, central, kappa):
        r = np.sqrt(r2)
        inv_r = 1.0 / r if r > 0.0 else 0.0
        gi, pi = softening.kernel_term(
            r / ei, 1.0 / ei, inv_r, kid, mass_t, phi_t, dmass_t, central, kappa
        )
        gj, pj = softening.kernel_term(
            r / ej, 1.0 / ej, inv_r, kid, mass_t, phi_t, dmass_t, central, kappa
        )
        return 0.5 * (gi + gj), 0.5 * (pi + pj)

    rng = np.random.default_rng(7)
    for kid in range(len(KERNEL_SUPPORT)):
        kappa = float(KERNEL_SUPPORT[kid])
        r = np.concatenate([[0.0, 1e-9], rng.uniform(0.0, 1.5 * kappa, 2000)])
        ei = rng.uniform(0.5, 1.0, r.size)
        ej = rng.uniform(0.5, 1.0, r.size)
        for k in range(r.size):
            want = softening.softened_pair(r[k] ** 2, ei[k], ej[k], kid, *tables, kappa)
            got = pair_mean(r[k] ** 2, ei[k], ej[k], kid, *tables, kappa)
            assert np.allclose(got, want, rtol=1e-12, atol=0), (kid, r[k])


def test_direct_summation_conserves_momentum():
    """Pair forces are antisymmetric (also with unequal softening): sum m a = 0 to
    round-off relative to sum m |a|."""
    rng = np.random.default_rng(5)
    x = rng.normal(size=(1000, 3))
    m = rng.uniform(0.1, 1.0, 1000)
    eps = rng.uniform(0.01, 0.1, 1000)
    for kernel in ("plummer", "cubic"):
        a = gravity.accelerations(x, m, softening=eps, G=1.0, method="direct", kernel=kernel)
        net = np.linalg.norm((m[:, None] * a).sum(0))
        assert net / np.sum(m * np.linalg.norm(a, axis=1)) < 1e-13


def test_potential_energy_of_a_uniform_sphere():
    """W = -3/5 G M^2 / R within the issue's 1% at N = 1e4 (measured: 1e-4; the
    discreteness and softening of 1e-3 R are far below 1%)."""
    x = uniform_sphere(10_000, seed=7) * u.R_jup
    m = np.full(len(x), 1.0 / len(x)) * u.M_jup
    phi = gravity.potential(x, m, softening=1e-3 * u.R_jup)
    w = 0.5 * np.sum(m * phi)
    exact = -0.6 * const.G * u.M_jup**2 / u.R_jup
    assert abs((w / exact).decompose().value - 1) < 0.01


def test_potential_energy_of_a_plummer_sphere():
    """W = -3 pi / 32 G M^2 / a, at N = 1e4 within 1% (measured: 2e-4)."""
    x = plummer_sphere(10_000, seed=8)
    m = np.full(len(x), 1.0 / len(x))
    phi = gravity.potential(x, m, softening=1e-3, G=1.0)
    w = 0.5 * np.sum(m * phi)
    assert abs(w / (-3 * np.pi / 32) - 1) < 0.01


def test_kernel_softening_is_newtonian_outside_and_finite_inside():
    tables = (softening.MASS_TABLE, softening.PHI_TABLE, softening.DMASS_TABLE, softening.CENTRAL)
    for kid, kappa in ((0, 2.0), (1, 3.0), (3, 2.0)):
        for q in (kappa, 1.5 * kappa, 10.0):
            g, p = softening.softened_pair(q * q, 1.0, 1.0, kid, *tables, kappa)
            assert np.isclose(g, q**-3, rtol=1e-12) and np.isclose(p, 1 / q, rtol=1e-12)
        g0, p0 = softening.softened_pair(0.0, 1.0, 1.0, kid, *tables, kappa)
        assert np.isfinite(g0) and np.isfinite(p0) and p0 > 1 / kappa
    # The cubic spline: phi(0) = -7/5 G m / h (Price & Monaghan 2007).
    assert np.isclose(softening.PHI_TABLE[0, 0], 1.4, rtol=1e-10)


def test_bad_gravity_input_is_named():
    x = np.zeros((3, 3)) * u.m
    with pytest.raises(u.UnitConversionError, match="positions"):
        gravity.accelerations(np.zeros((3, 3)) * u.kg, [1, 1, 1] * u.kg, softening=0 * u.m)
    with pytest.raises(u.UnitConversionError, match="masses"):
        gravity.accelerations(x, [1, 1, 1] * u.m, softening=0 * u.m)
    with pytest.raises(ValueError, match="masses"):
        gravity.accelerations(x, [1, -1, 1] * u.kg, softening=0 * u.m)
    with pytest.raises(ValueError, match="method"):
        gravity.accelerations(x, [1, 1, 1] * u.kg, softening=0 * u.m, method="fmm")
    with pytest.raises(ValueError, match="zero particles"):
        gravity.accelerations(np.zeros((0, 3)) * u.m, [] * u.kg, softening=0 * u.m)
    with pytest.raises(ValueError, match="softening"):
        gravity.accelerations(x, [1, 1, 1] * u.kg, softening=0 * u.m, kernel="cubic")


_TREE_DIGEST = """
import hashlib
import numpy as np
from sphastro.gravity import accelerations
rng = np.random.default_rng(3)
x = rng.normal(size=(3000, 3))
m = rng.uniform(0.5, 1.5, 3000) / 3000
digest = hashlib.sha256()
for kernel, eps in (("plummer", 0.0), ("cubic", 0.05)):
    a = accelerations(x, m, softening=eps, G=1.0, kernel=kernel, parallel=False,
                      force_accuracy=1e-3)
    digest.update(np.ascontiguousarray(a).tobytes())
print(digest.hexdigest())
"""


def test_tree_forces_are_the_same_bits_compiled_afresh_or_from_the_cache(tmp_path):
    """The tree walk gives the same bits on a fresh install (kernels compiled in the
    process) as later (kernels loaded from Numba's cache). With the fast-math flag
    "contract" the two differed in the last bit (fused multiply-adds in one, not in the
    other), so a run killed on a fresh install and resumed did not end where it would have:
    tests/test_checkpoint.py's kill-and-resume tests, run from an empty cache, caught it."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [subprocess.run([sys.executable, "-c", _TREE_DIGEST], env=env, capture_output=True,
                           text=True, timeout=900, check=True) for _ in range(2)]  # fmt: skip
    assert "compiling the Numba kernels" in runs[0].stderr  # the first really compiled
    assert "compiling" not in runs[1].stderr  # and the second loaded the cache
    assert runs[0].stdout.split()[-1] == runs[1].stdout.split()[-1]


def _point_source(mass, position):
    """A multipole row (com xyz, mass, traceless quadrupole xx yy zz xy xz yz)."""
    ln = np.zeros((10, 1))
    ln[:3, 0] = position
    ln[3, 0] = mass
    return ln


def _expansion_errors(L, centre, offset, sources, masses):
    """Relative errors of a local expansion's force and potential at centre + offset,
    against the sum over point masses."""
    from sphastro.core.gravity.walk import _l2p

    r = centre + offset - sources
    d = np.linalg.norm(r, axis=1)
    grad = -(masses[:, None] * r / d[:, None] ** 3).sum(axis=0)
    psi = (masses / d).sum()
    *g, p = _l2p(*offset, L)
    return np.linalg.norm(np.array(g) - grad) / np.linalg.norm(grad), abs(p / psi - 1)


def test_local_expansion_of_a_point_mass_is_of_third_order():
    """M2L to total order 3 and L2P (:mod:`sphastro.core.gravity.walk`): the force error
    falls as (s/R)^3 and the potential's as (s/R)^4 with the target's offset s (measured
    ratios between s and s/2: 7.96 and 16.4; an expansion without the third-order term
    gives 4 and 8), and at s/R = 0.035 the force is within 7.2e-5 (bound 1e-4)."""
    from sphastro.core.gravity.walk import _m2l

    z, centre = np.array([3.0, 1.0, -2.0]), np.zeros(3)
    L = np.zeros(20)
    _m2l(*centre, _point_source(1.0, z), 1, L)
    s = np.array([1.0, -0.5, 0.7]) * 0.1
    force, pot = _expansion_errors(L, centre, s, z[None, :], np.ones(1))
    force2, pot2 = _expansion_errors(L, centre, s / 2, z[None, :], np.ones(1))
    assert force < 1e-4
    assert 7.0 < force / force2 < 9.0, force / force2
    assert 14.0 < pot / pot2 < 18.0, pot / pot2


def test_local_expansion_moves_exactly_and_takes_the_quadrupole():
    """L2L moves a local expansion to another centre exactly (it is a cubic polynomial:
    measured 1e-16 relative, bound 1e-12); a cluster's quadrupole enters it: at the
    expansion centre the error falls as b^3 with the cluster's size b (measured 7.7 from
    b to b/2), where the monopole alone gives b^2 (3.7)."""
    from sphastro.core.gravity.walk import _l2l, _l2p, _m2l

    rng = np.random.default_rng(5)
    z, centre = np.array([3.0, 1.0, -2.0]), np.array([0.1, -0.2, 0.3])
    y = rng.normal(size=(6, 3))
    mm = rng.uniform(1.0, 2.0, 6)
    errors = []
    for b in (0.2, 0.1):
        pos = z + b * y
        com = (mm[:, None] * pos).sum(axis=0) / mm.sum()
        d = pos - com
        q = 3 * np.einsum("k,ki,kj->ij", mm, d, d) - np.eye(3) * (mm * (d**2).sum(1)).sum()
        ln = _point_source(mm.sum(), com)
        ln[4:, 0] = q[0, 0], q[1, 1], q[2, 2], q[0, 1], q[0, 2], q[1, 2]
        L = np.zeros(20)
        _m2l(*centre, ln, 1, L)
        errors.append(_expansion_errors(L, centre, np.zeros(3), pos, mm)[0])
    assert 6.0 < errors[0] / errors[1] < 10.0, errors
    t, s = np.array([0.05, -0.1, 0.02]), np.array([-0.03, 0.04, 0.06])
    moved = np.zeros(20)
    _l2l(L, *t, moved)
    here, there = np.array(_l2p(*s, moved)), np.array(_l2p(*(t + s), L))
    assert np.all(np.abs(here - there) <= 1e-12 * np.abs(there)), (here, there)
