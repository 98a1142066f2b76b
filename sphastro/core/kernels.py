r"""SPH smoothing kernels, defined once for density, forces and plotting.

Every kernel is written as

.. math::

    W(r, h) = \frac{\sigma_d}{h^d} f(q), \qquad q = \frac{r}{h}, \qquad
    f(q) = 0 \ \text{for} \ q \ge \kappa ,

with :math:`\kappa` the support radius in units of :math:`h` and :math:`\sigma_d` the
normalisation in :math:`d` dimensions, so that :math:`\int W \, dV = 1`. The derivatives
used by the SPH loops are

.. math::

    \frac{\partial W}{\partial r} = \frac{\sigma_d}{h^{d+1}} f'(q), \qquad
    \frac{\partial W}{\partial h} = -\frac{\sigma_d}{h^{d+1}} \left[ d\, f(q) + q f'(q) \right].

Kernels (ids are the integers the Numba core dispatches on):

========== ==== ======== ========================================== =====================
name       id   kappa    f(q)                                       reference
========== ==== ======== ========================================== =====================
cubic      0    2        M4 B-spline                                Monaghan & Lattanzio 1985
quintic    1    3        M6 B-spline                                Morris 1996
wendland2  2    2        Wendland C2 (dimension dependent)          Dehnen & Aly 2012
wendland4  3    2        Wendland C4 (dimension dependent)          Dehnen & Aly 2012
wendland6  4    2        Wendland C6 (dimension dependent)          Dehnen & Aly 2012
========== ==== ======== ========================================== =====================

The Wendland functions are the ones of Dehnen & Aly (2012, their Table 1) with compact
support :math:`H = 2h`: :math:`\psi(s)`, :math:`s = q/2`. In one dimension they are the
:math:`\psi_{d=1}` functions, in two and three dimensions the :math:`\psi_{d=3}` ones
(positive definite up to three dimensions).

This module imports only numpy and numba.
"""

import math

import numpy as np
from numba import njit

KERNEL_IDS = {"cubic": 0, "quintic": 1, "wendland2": 2, "wendland4": 3, "wendland6": 4}
"""Kernel names and the integer ids the Numba core dispatches on."""

#: Support radius in units of h, indexed by kernel id.
KERNEL_SUPPORT = np.array([2.0, 3.0, 2.0, 2.0, 2.0])

#: Default ``eta`` in h = eta (m/rho)^(1/d), per kernel, for 1, 2 and 3 dimensions.
#: In 2D and 3D these are the values recommended by Price (2012) and Dehnen & Aly (2012)
#: (about 58 neighbours for the cubic spline in 3D), which keep particle noise low in
#: disordered distributions. In 1D the particles stay ordered and fewer neighbours do
#: better: on Sod's test the cubic spline at eta = 1.2 converges at only order 0.63 in
#: L1(density) between N = 250 and 4000 (the error plateaus), at eta = 1.1 at 0.85 with
#: 20% lower errors; the quintic at eta = 0.9 at 0.90 (see the validation docs).
DEFAULT_ETA = {
    "cubic": (1.1, 1.2, 1.2),
    "quintic": (0.9, 1.0, 1.0),
    "wendland2": (1.3, 1.3, 1.3),
    "wendland4": (1.3, 1.5, 1.5),
    "wendland6": (1.6, 1.6, 1.6),
}

# sigma_d for kernel id (row) and dimension 1, 2, 3 (column). For the Wendland kernels the
# constants of Dehnen & Aly (H = 1) are rescaled to H = 2h: sigma_d(h) = sigma_d(H) / 2^d.
_PI = math.pi
KERNEL_NORM = np.array(
    [
        [2.0 / 3.0, 10.0 / (7.0 * _PI), 1.0 / _PI],
        [1.0 / 120.0, 7.0 / (478.0 * _PI), 1.0 / (120.0 * _PI)],
        [5.0 / 4.0 / 2.0, 7.0 / _PI / 4.0, 21.0 / (2.0 * _PI) / 8.0],
        [3.0 / 2.0 / 2.0, 9.0 / _PI / 4.0, 495.0 / (32.0 * _PI) / 8.0],
        [55.0 / 32.0 / 2.0, 78.0 / (7.0 * _PI) / 4.0, 1365.0 / (64.0 * _PI) / 8.0],
    ]
)


def kernel_id(name: str) -> int:
    """Return the integer id of a kernel name, with a clear error for unknown names."""
    try:
        return KERNEL_IDS[name]
    except KeyError:
        known = ", ".join(KERNEL_IDS)
        raise ValueError(f"kernel: unknown kernel {name!r}; choose one of {known}") from None


@njit(cache=True, inline="always")
def kernel_shape(q, kid, dim):
    """Return ``(f(q), f'(q))``, the unnormalised kernel shape and its derivative.

    Parameters
    ----------
    q : float
        r / h (non-negative).
    kid : int
        Kernel id (see ``KERNEL_IDS``).
    dim : int
        Number of dimensions (the Wendland functions depend on it).
    """
    if kid == 0:  # cubic M4, support q < 2
        if q < 1.0:
            return 1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q
        if q < 2.0:
            t = 2.0 - q
            return 0.25 * t * t * t, -0.75 * t * t
        return 0.0, 0.0
    if kid == 1:  # quintic M6, support q < 3
        if q >= 3.0:
            return 0.0, 0.0
        t3 = 3.0 - q
        f = t3**5
        df = -5.0 * t3**4
        if q < 2.0:
            t2 = 2.0 - q
            f -= 6.0 * t2**5
            df += 30.0 * t2**4
            if q < 1.0:
                t1 = 1.0 - q
                f += 15.0 * t1**5
                df -= 75.0 * t1**4
        return f, df
    # Wendland functions of s = q / 2 (support H = 2h); df/dq = 0.5 df/ds
    s = 0.5 * q
    if s >= 1.0:
        return 0.0, 0.0
    t = 1.0 - s
    if dim == 1:
        if kid == 2:  # (1-s)^3 (1 + 3s)
            return t**3 * (1.0 + 3.0 * s), 0.5 * (-12.0 * s * t * t)
        if kid == 3:  # (1-s)^5 (1 + 5s + 8s^2)
            return (
                t**5 * (1.0 + 5.0 * s + 8.0 * s * s),
                0.5 * (-14.0 * s * (1.0 + 4.0 * s) * t**4),
            )
        # (1-s)^7 (1 + 7s + 19s^2 + 21s^3)
        return (
            t**7 * (1.0 + 7.0 * s + 19.0 * s * s + 21.0 * s**3),
            0.5 * (-6.0 * s * (3.0 + 18.0 * s + 35.0 * s * s) * t**6),
        )
    if kid == 2:  # (1-s)^4 (1 + 4s)
        return t**4 * (1.0 + 4.0 * s), 0.5 * (-20.0 * s * t**3)
    if kid == 3:  # (1-s)^6 (1 + 6s + 35/3 s^2)
        return (
            t**6 * (1.0 + 6.0 * s + 35.0 / 3.0 * s * s),
            0.5 * (-56.0 / 3.0 * s * (1.0 + 5.0 * s) * t**5),
        )
    # (1-s)^8 (1 + 8s + 25s^2 + 32s^3)
    return (
        t**8 * (1.0 + 8.0 * s + 25.0 * s * s + 32.0 * s**3),
        0.5 * (-22.0 * s * (1.0 + 7.0 * s + 16.0 * s * s) * t**7),
    )


@njit(cache=True)
def kernel_values(r, h, kid, dim, norm):
    """Vectorised W(r, h), dW/dr and dW/dh on arrays (for tests and plots).

    ``norm`` is ``KERNEL_NORM[kid, dim - 1]``.
    """
    n = r.size
    w = np.empty(n)
    dwdr = np.empty(n)
    dwdh = np.empty(n)
    for k in range(n):
        hk = h[k] if h.size == n else h[0]
        q = r[k] / hk
        f, df = kernel_shape(q, kid, dim)
        c = norm / hk**dim
        w[k] = c * f
        dwdr[k] = c * df / hk
        dwdh[k] = -c / hk * (dim * f + q * df)
    return w, dwdr, dwdh


def evaluate(name: str, r, h, dim: int):
    """W(r, h), dW/dr and dW/dh for a named kernel, as numpy arrays.

    Parameters
    ----------
    name : str
        Kernel name, one of ``KERNEL_IDS``.
    r : array_like
        Distances (code units, non-negative).
    h : float or array_like
        Smoothing length(s), same shape as ``r`` or scalar.
    dim : int
        1, 2 or 3.
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"dim: must be 1, 2 or 3, got {dim!r}")
    kid = kernel_id(name)
    r = np.ascontiguousarray(r, dtype=np.float64).ravel()
    h = np.ascontiguousarray(np.atleast_1d(np.asarray(h, dtype=np.float64))).ravel()
    return kernel_values(r, h, kid, dim, KERNEL_NORM[kid, dim - 1])
