r"""Direct summation of self-gravity: every pair, for the chosen targets.

Each target sums all other particles, softened as
:func:`~sphastro.core.softening.softened_pair` (the equations of
:mod:`sphastro.core.gravity`): O(N) per target, exact to round-off. It is the reference
for the tree, and the method for small N.

This module imports only numpy and numba.
"""

from numba import prange

from .._jit import serial_and_parallel
from ..softening import softened_pair


def _direct_impl(x, m, eps, kid, kappa, mass_t, phi_t, dmass_t, central, G, targets, acc, pot):
    """Direct sum for the particles ``targets`` (row t of acc/pot is particle targets[t])."""
    n = x.shape[0]
    for t in prange(targets.size):
        i = targets[t]
        ax = 0.0
        ay = 0.0
        az = 0.0
        ph = 0.0
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        for j in range(n):
            if j == i:
                continue
            dx = xi0 - x[j, 0]
            dy = xi1 - x[j, 1]
            dz = xi2 - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            g, p = softened_pair(r2, eps[i], eps[j], kid, mass_t, phi_t, dmass_t, central, kappa)
            gm = m[j] * g
            ax -= gm * dx
            ay -= gm * dy
            az -= gm * dz
            ph -= m[j] * p
        acc[t, 0] = G * ax
        acc[t, 1] = G * ay
        acc[t, 2] = G * az
        pot[t] = G * ph


direct_serial, direct_parallel = serial_and_parallel(_direct_impl)
