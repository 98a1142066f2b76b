r"""The pair preamble of the SPH gather loops: inline Numba helpers.

:func:`pair_separation` gives :math:`\mathbf{x}_{ij} = \mathbf{x}_i - \mathbf{x}_j`
(minimum image on periodic axes). The symmetric sums of :mod:`sphastro.core.sph` (pressure
and viscosity) and :mod:`sphastro.core.navier_stokes` (viscous stress, conduction) need,
per pair, :math:`r_{ij}` and the kernel derivative at both smoothing lengths,

.. math::

    F_{ij}(h) = \frac{\partial W}{\partial r}(r_{ij}, h)
        = \frac{\sigma_d}{h^{d+1}} f'\!\left(\frac{r_{ij}}{h}\right),

zero beyond the support :math:`\kappa h`: :func:`pair_kernel_slopes` gives :math:`r_{ij}`
and the slopes :math:`f'`, :func:`gradient_factor` the factor :math:`\sigma_d / h^{d+1}`
of each particle. The helpers are inlined into the loops (``inline="always"``), so each
loop compiles as if written out.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit

from .kernels import kernel_shape


@njit(cache=True, inline="always")
def pair_separation(x, i, j, size, periodic, dx):
    """Fill ``dx`` with x_i - x_j (minimum image on periodic axes); return r^2."""
    r2 = 0.0
    for k in range(x.shape[1]):
        d = x[i, k] - x[j, k]
        if periodic[k]:
            L = size[k]
            if d > 0.5 * L:
                d -= L
            elif d < -0.5 * L:
                d += L
        dx[k] = d
        r2 += d * d
    return r2


@njit(cache=True, inline="always")
def gradient_factor(h, norm, dim):
    """``sigma_d / h^(d+1)`` (``norm`` is sigma_d), by divisions: no runtime-exponent pow."""
    g = norm / h
    for _ in range(dim):
        g /= h
    return g


@njit(cache=True, inline="always")
def pair_kernel_slopes(r2, hi, hj, kappa, kid, dim, test_q):
    """The pair ``(i, j)``, ``j != i``, of a symmetric sum at squared separation ``r2``
    (from :func:`pair_separation`): ``ok, r, f'(r / h_i), f'(r / h_j)``, each slope of
    the kernel shape zero beyond its support ``kappa h``; times the
    :func:`gradient_factor` of i and j, they are ``F_ij(h_i)`` and ``F_ij(h_j)``.
    ``ok`` is False for a pair to skip: coincident, or beyond both supports by the test
    on ``r2``; with ``test_q`` (a constant of the calling loop), also when both
    ``r / h >= kappa``, which rounding can make true for a pair that passed the ``r2``
    test (both slopes are then 0; only a loop that uses more than F, as the force loop's
    signal velocity, needs that test, and it costs the others time).

    Scalars in, scalars out, a flag to skip on: measured on the serial and parallel
    builds, a version that took the arrays (and called :func:`pair_separation` itself)
    updated reference counts per pair (3-5x slower serial loops), one that signalled a
    skip with ``r = 0`` kept a compare per pair, and one that took the gradient factors
    loaded them for every pair (the parallel force loop 4% slower)."""
    hmax = max(hi, hj)
    if r2 >= kappa * kappa * hmax * hmax or r2 == 0.0:
        return False, 0.0, 0.0, 0.0
    r = np.sqrt(r2)
    qi = r / hi
    qj = r / hj
    if test_q and qi >= kappa and qj >= kappa:
        return False, 0.0, 0.0, 0.0
    dfi = 0.0
    if qi < kappa:
        dfi = kernel_shape(qi, kid, dim)[1]
    dfj = 0.0
    if qj < kappa:
        dfj = kernel_shape(qj, kid, dim)[1]
    return True, r, dfi, dfj
