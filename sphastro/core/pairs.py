"""Pair geometry of the SPH gather loops: inline Numba helpers.

This module imports only numpy and numba.
"""

from numba import njit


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
