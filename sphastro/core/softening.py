r"""Gravitational softening: Plummer, and kernel softening consistent with the SPH kernel.

Kernel softening (Price & Monaghan 2007) treats each particle as the mass distribution of
the SPH kernel, :math:`\rho(r) = m W(r, \epsilon)`, so the force between two particles is
Newtonian beyond the kernel support and smooth inside it:

.. math::

    \mathbf{a}_{ij} = -G m_j \frac{M(r/\epsilon)}{r^2}\hat{\mathbf{r}}_{ij},\qquad
    M(q) = 4\pi \sigma_3 \int_0^{q} f(q') q'^2\, dq',

the mass fraction inside :math:`r`, and the potential
:math:`\phi(r) = -G m\, \Phi(r/\epsilon) / \epsilon` with
:math:`\Phi(q) = M(q)/q + 4\pi\sigma_3\int_q^\kappa f(q') q'\, dq'` (which is :math:`1/q`
beyond the support). :math:`M` and :math:`\Phi` are tabulated once per kernel from
:func:`sphastro.core.kernels.kernel_shape`, the one kernel definition, by Simpson
quadrature on 4096 intervals, and interpolated (cubic Hermite, using
:math:`M' = 4\pi\sigma_3 f q^2`), which is exact to ~1e-12 relative.

For two particles with different softening lengths the pair force is the mean of the two
kernels' forces, which keeps it antisymmetric (momentum conserving).

Plummer softening uses :math:`\phi = -G m / \sqrt{r^2 + \epsilon^2}`, with
:math:`\epsilon_{ij}^2 = (\epsilon_i^2 + \epsilon_j^2)/2` for unequal softening.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit

from .kernels import KERNEL_NORM, KERNEL_SUPPORT, kernel_values

PLUMMER = -1
"""Softening id for Plummer softening (kernel ids are >= 0)."""

_N_TABLE = 4096


def _tables(kid: int):
    """Tabulate M(q) and Phi(q) for kernel ``kid`` on [0, kappa]."""
    kappa = float(KERNEL_SUPPORT[kid])
    q = np.linspace(0.0, kappa, _N_TABLE + 1)
    norm = KERNEL_NORM[kid, 2]
    w, _, _ = kernel_values(q, np.ones(1), kid, 3, norm)  # W at h = 1 in 3D
    dm = 4.0 * np.pi * w * q**2  # dM/dq
    dp = 4.0 * np.pi * w * q  # -d/dq of the outer integral
    # Cumulative Simpson on pairs of intervals, with a trapezoid correction for odd points.
    mass = np.zeros_like(q)
    outer = np.zeros_like(q)
    dq = q[1] - q[0]
    for arr, f in ((mass, dm), (outer, dp)):
        c = np.zeros_like(q)
        # Simpson for even indices, then fill odd ones with a half-interval Simpson.
        s_even = np.concatenate([[0.0], np.cumsum(dq / 3 * (f[0:-2:2] + 4 * f[1:-1:2] + f[2::2]))])
        c[0::2] = s_even
        mid = 0.5 * (q[0:-1:2] + q[1::2])
        wm, _, _ = kernel_values(mid, np.ones(1), kid, 3, norm)
        fm = 4.0 * np.pi * wm * (mid**2 if f is dm else mid)
        c[1::2] = s_even[:-1] + (dq / 6) * (f[0:-1:2] + 4 * fm + f[1::2])
        arr[:] = c
    total_outer = outer[-1]
    phi = np.empty_like(q)
    phi[1:] = mass[1:] / q[1:] + (total_outer - outer[1:])
    phi[0] = total_outer  # the limit q -> 0 (M(q)/q -> 0)
    total = mass[-1]
    central = 4.0 * np.pi / 3.0 * w[0] / total  # M(q) -> central q^3 as q -> 0
    return q, mass / total, phi / total, dm / total, central


_TABLES = [_tables(k) for k in range(len(KERNEL_SUPPORT))]
#: (N_kernels, N_TABLE + 1) arrays of M(q), Phi(q) and dM/dq on a uniform grid in q.
MASS_TABLE = np.array([t[1] for t in _TABLES])
PHI_TABLE = np.array([t[2] for t in _TABLES])
DMASS_TABLE = np.array([t[3] for t in _TABLES])
#: lim_{q->0} M(q)/q^3, the force per unit distance at the centre of each kernel.
CENTRAL = np.array([t[4] for t in _TABLES])


@njit(cache=True, inline="always")
def softened_pair(r2, eps_i, eps_j, kid, mass_t, phi_t, dmass_t, central, kappa):
    """Return ``(g, p)``: the pair acceleration is ``-G m_j g r_vec`` and the pair potential
    ``-G m_j p`` (for ``kid == PLUMMER``, Plummer softening; otherwise kernel ``kid``)."""
    if kid < 0:
        e2 = 0.5 * (eps_i * eps_i + eps_j * eps_j)
        s2 = r2 + e2
        inv = 1.0 / np.sqrt(s2)
        return inv * inv * inv, inv
    r = np.sqrt(r2)
    g = 0.0
    p = 0.0
    for e in (eps_i, eps_j):
        q = r / e
        if q >= kappa:
            inv_r = 1.0 / r
            g += inv_r * inv_r * inv_r
            p += inv_r
        else:
            # Cubic Hermite interpolation of M(q) on the uniform table; Phi linear-in-M form.
            t = q / kappa * (mass_t.shape[1] - 1)
            k = min(int(t), mass_t.shape[1] - 2)
            s = t - k
            hq = kappa / (mass_t.shape[1] - 1)
            m0 = mass_t[kid, k]
            m1 = mass_t[kid, k + 1]
            d0 = dmass_t[kid, k] * hq
            d1 = dmass_t[kid, k + 1] * hq
            s2 = s * s
            s3 = s2 * s
            mq = (
                (2 * s3 - 3 * s2 + 1) * m0
                + (s3 - 2 * s2 + s) * d0
                + (-2 * s3 + 3 * s2) * m1
                + (s3 - s2) * d1
            )
            # M(q)/r^3 = M(q) / (q e)^3; at q -> 0, M ~ q^3 so the ratio is finite.
            if q > 1e-6:
                g += mq / (r * r * r)
            else:
                g += central[kid] / (e * e * e)
            ph = phi_t[kid, k] + s * (phi_t[kid, k + 1] - phi_t[kid, k])
            p += ph / e
    return 0.5 * g, 0.5 * p


@njit(cache=True, error_model="numpy")
def kernel_term(q, inv_e, inv_r, kid, mass_t, phi_t, dmass_t, central, kappa):
    """One kernel's ``(g, p)`` at ``q = r / e`` (``inv_e = 1/e``, ``inv_r = 1/r``): the force
    factor ``M(q) / r^3`` and the potential ``Phi(q) / e``, Newtonian beyond the support.

    The same interpolation as :func:`softened_pair`, written with selects only and one
    return so that a loop over pairs calling it vectorises (LLVM inlines it and gathers the
    table entries). Numba-level inlining (``inline="always"``) would defeat that, and with
    branches in the loop would even leave reference counting of the tables in it.
    """
    n1 = mass_t.shape[1] - 1
    # Cubic Hermite interpolation of M(q) on the uniform table (the index clamped into it
    # beyond the support, where the result is replaced); Phi linear-in-M form.
    t = min(q, kappa) * (n1 / kappa)  # n1 / kappa and hq are hoisted out of callers' loops
    k = min(int(t), n1 - 1)
    s = t - k
    hq = kappa / n1
    m0 = mass_t[kid, k]
    m1 = mass_t[kid, k + 1]
    d0 = dmass_t[kid, k] * hq
    d1 = dmass_t[kid, k + 1] * hq
    f0 = phi_t[kid, k]
    f1 = phi_t[kid, k + 1]
    c = central[kid]
    s2 = s * s
    s3 = s2 * s
    mq = (
        (2 * s3 - 3 * s2 + 1) * m0
        + (s3 - 2 * s2 + s) * d0
        + (-2 * s3 + 3 * s2) * m1
        + (s3 - s2) * d1
    )
    inv_r3 = inv_r * inv_r * inv_r
    # M(q)/r^3 = M(q) / (q e)^3; at q -> 0, M ~ q^3 so the ratio is finite.
    g = mq * inv_r3 if q > 1e-6 else c * inv_e * inv_e * inv_e
    p = (f0 + s * (f1 - f0)) * inv_e
    if q >= kappa:
        g = inv_r3
        p = inv_r
    return g, p
