r"""Projected (column) density maps of SPH particles, for pictures.

Each particle spreads its mass over the image plane with the two-dimensional form of the
SPH kernel at its smoothing length,

.. math::

    \Sigma(X, Y) = \sum_j m_j\, W_{2D}(|\mathbf{R} - \mathbf{R}_j|, h_j),

normalised on the pixel grid so that each particle deposits exactly its mass (less the
part of its support outside the image). Particles smaller than a pixel deposit into
the pixel they fall in. This module imports only numpy and numba.
"""

import numpy as np
from numba import njit

from .kernels import KERNEL_SUPPORT, kernel_shape


@njit(cache=True)
def project(x, y, m, h, kid, lo_x, lo_y, pixel, nx, ny):
    """Surface density on an ``nx`` x ``ny`` grid of square pixels of side ``pixel``,
    lower-left corner (lo_x, lo_y); returns an (ny, nx) array (row = y)."""
    out = np.zeros((ny, nx))
    kappa = KERNEL_SUPPORT[kid]
    area = pixel * pixel
    for j in range(x.size):
        hj = max(h[j], 0.5 * pixel / kappa)
        fx = (x[j] - lo_x) / pixel
        fy = (y[j] - lo_y) / pixel
        reach = kappa * hj / pixel
        if fx + reach < 0 or fy + reach < 0 or fx - reach >= nx or fy - reach >= ny:
            continue
        a0 = int(np.floor(fx - reach))
        a1 = int(np.floor(fx + reach)) + 1
        b0 = int(np.floor(fy - reach))
        b1 = int(np.floor(fy + reach)) + 1
        # Normalise over the pixels of the whole support (not only those in the image),
        # so that each particle deposits exactly its mass, the pixelised kernel's own sum
        # standing in for the integral.
        total = 0.0
        for k in range(b0, b1):
            for i in range(a0, a1):
                dx = (i + 0.5 - fx) * pixel
                dy = (k + 0.5 - fy) * pixel
                total += kernel_shape(np.sqrt(dx * dx + dy * dy) / hj, kid, 2)[0]
        if total <= 0.0:
            i = int(np.floor(fx))
            k = int(np.floor(fy))
            if 0 <= i < nx and 0 <= k < ny:
                out[k, i] += m[j] / area
            continue
        scale = m[j] / area / total
        for k in range(max(b0, 0), min(b1, ny)):
            for i in range(max(a0, 0), min(a1, nx)):
                dx = (i + 0.5 - fx) * pixel
                dy = (k + 0.5 - fy) * pixel
                out[k, i] += scale * kernel_shape(np.sqrt(dx * dx + dy * dy) / hj, kid, 2)[0]
    return out
