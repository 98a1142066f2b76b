"""The density loop's solve for h (:func:`sphastro.core.sph.density`): wherever it
starts, it ends at the root of :math:`\\sum_j m_j W(r_{ij}, h) = m_i (\\eta/h)^d`, or
flags the particle when the root lies beyond what its neighbour list covers."""

import numpy as np
import pytest

from sphastro.core import kernels
from sphastro.core.neighbours import pack_lists
from sphastro.core.sph import density

DIM = 3
KID = kernels.kernel_id("cubic")
NORM = float(kernels.KERNEL_NORM[KID, DIM - 1])
KAPPA = float(kernels.KERNEL_SUPPORT[KID])
ETA = float(kernels.DEFAULT_ETA["cubic"][DIM - 1])


@pytest.fixture(scope="module")
def cloud():
    """300 random points in the unit cube, each listing all the others (so that the
    list never limits the sum; ``h_limit`` alone says how far h may go)."""
    n = 300
    x = np.random.default_rng(3).random((n, DIM))
    start = np.arange(n + 1, dtype=np.int64) * n
    index = np.tile(np.arange(n, dtype=np.int32), n)
    return x, *pack_lists(start, index)  # the packed form the density loop reads


def solve(cloud, h0, h_limit, tol):
    x, start, index = cloud
    n = x.shape[0]
    h = h0.copy()
    rho, omega, div_v = np.empty(n), np.empty(n), np.empty(n)
    status = np.zeros(n, dtype=np.int64)
    density(x, np.zeros_like(x), np.ones(n), h, start, index, np.ones(DIM),
            np.zeros(DIM, dtype=np.bool_), KID, NORM, KAPPA, ETA, tol, 50, h_limit, np.inf,
            rho, omega, div_v, np.empty(0), status, np.ones(n, dtype=np.bool_),
            parallel=False)  # fmt: skip
    return h, status


@pytest.fixture(scope="module")
def roots(cloud):
    h, status = solve(cloud, np.full(300, 0.1), np.full(300, 10.0), 1e-11)
    assert (status == 0).all()
    return h


def test_h_ends_at_the_root_from_any_first_guess_below_any_limit(cloud, roots):
    """First guesses from 0.2 to 5 times the root and limits from 1 to 1.3 times it
    (a Verlet list with a thin margin): every particle converges to its root, to well
    within the tolerance 1e-10 (bound 1e-6: Newton's last step is below 1e-10 h).
    Measured: none off. Before the fix, 396 of these 12000 solves (3%) stopped at the
    limit with too many neighbours there: a Newton step from the limit that fell below
    the bracket was taken for a search with no upper bound, which grew back to the limit
    and stopped at a step of zero. A first guess so small that the kernel held only the
    particle itself divided by Omega = 0."""
    rng = np.random.default_rng(4)
    off = 0
    for _ in range(40):
        limit = roots * rng.uniform(1.0, 1.3, roots.size)
        h0 = roots * np.exp(rng.uniform(np.log(0.2), np.log(5.0), roots.size))
        h, status = solve(cloud, h0, limit, 1e-10)
        off += int(np.count_nonzero((status != 0) | (np.abs(h - roots) > 1e-6 * roots)))
    assert off == 0


def test_a_root_beyond_the_limit_is_flagged_for_a_wider_search(cloud, roots):
    """Limits 0.7 to 0.95 times the root: every particle asks for a wider list
    (status 1), at h = its limit; none claims convergence."""
    rng = np.random.default_rng(5)
    limit = roots * rng.uniform(0.7, 0.95, roots.size)
    h0 = roots * np.exp(rng.uniform(np.log(0.2), np.log(5.0), roots.size))
    h, status = solve(cloud, h0, limit, 1e-10)
    assert (status == 1).all()
    np.testing.assert_allclose(h, limit, rtol=1e-5)
