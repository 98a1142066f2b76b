r"""SPH loops for the Navier-Stokes terms: viscous stress and heat conduction (Numba).

Viscous stress (Flebbe et al. 1994; Watkins et al. 1996)
--------------------------------------------------------
A first gather loop estimates the velocity gradient of every particle with the same SPH
derivative (and grad-h factor :math:`\Omega_i`) as the velocity divergence of
:mod:`sphastro.core.sph`,

.. math::

    G_i^{\alpha\beta} \equiv \left(\frac{\partial v^\alpha}{\partial x^\beta}\right)_i
    = -\frac{1}{\Omega_i \rho_i} \sum_j m_j\, v_{ij}^\alpha\,
      \frac{\partial W_{ij}(h_i)}{\partial x_i^\beta},

and from it the viscous stress of a Newtonian fluid with kinematic shear viscosity
:math:`\nu` and kinematic bulk viscosity :math:`\nu_b` (:math:`\mu = \rho\nu`,
:math:`\zeta = \rho\nu_b`) in :math:`d` dimensions,

.. math::

    \sigma_i^{\alpha\beta} = \rho_i \left[\nu \left(G_i^{\alpha\beta} + G_i^{\beta\alpha}
        - \frac{2}{d}\,\delta^{\alpha\beta} G_i^{\gamma\gamma}\right)
        + \nu_b\, \delta^{\alpha\beta} G_i^{\gamma\gamma}\right].

A second gather loop adds its divergence in the symmetric form that the pressure force
uses (the seed lecture's :math:`\frac{1}{\rho}\partial\sigma^{\alpha\beta}/\partial
x^\beta` with :math:`\sigma = -P\,\mathbb{1}` gives the pressure force back):

.. math::

    \frac{dv_i^\alpha}{dt} = \sum_j m_j \left[
        \frac{\sigma_i^{\alpha\beta}}{\Omega_i\rho_i^2}
        \frac{\partial W_{ij}(h_i)}{\partial x_i^\beta}
      + \frac{\sigma_j^{\alpha\beta}}{\Omega_j\rho_j^2}
        \frac{\partial W_{ij}(h_j)}{\partial x_i^\beta} \right],
    \qquad
    \frac{du_i}{dt} = \frac{\sigma_i^{\alpha\beta}}{\rho_i}\, G_i^{\alpha\beta}
      = 2\nu\, |\mathsf{S}_i^0|^2 + \nu_b\, (G_i^{\gamma\gamma})^2 \;\ge 0,

with :math:`\mathsf{S}^0` the traceless symmetric part of :math:`\mathsf{G}`. The heating
is the exact counterpart of the work the pair forces do (the same sum over the same
kernel gradients), so :math:`\sum_i m_i (v_i^2/2 + u_i)` is conserved to round-off by the
spatial discretisation and the entropy never decreases.

Heat conduction (Brookshaw 1985; Cleary & Monaghan 1999)
--------------------------------------------------------
The second-derivative form, with the pair conductivity
:math:`4 k_i k_j / (k_i + k_j)`, :math:`k = \rho\kappa`, and the symmetrised kernel
derivative :math:`\bar F_{ij} = \frac12[F_{ij}(h_i) + F_{ij}(h_j)]`,
:math:`F = \partial W/\partial r`:

.. math::

    \frac{du_i}{dt} = \sum_j m_j\, \frac{4\kappa}{\rho_i + \rho_j}\, (u_i - u_j)\,
        \frac{\bar F_{ij}}{r_{ij}} \;\approx\; \frac{1}{\rho}\nabla\cdot(\rho\kappa\nabla u).

Each pair term is antisymmetric, so :math:`\sum_i m_i u_i` is conserved to round-off.

All loops are gather loops (iteration ``i`` writes only row ``i``) built serial and
parallel from one source; the pair preamble of the symmetric loops (separation, kernel
slopes at both smoothing lengths) is that of :mod:`sphastro.core.pairs`.
This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from ._jit import serial_and_parallel
from .kernels import kernel_shape
from .neighbours.packed import next_neighbour
from .pairs import gradient_factor, pair_kernel_slopes, pair_separation


@njit(cache=True)
def _gradient_norm(h, norm, dim, out):
    """out[i] = sigma_d / h_i^(d+1), once per particle (no runtime-exponent pow per pair)."""
    for i in range(h.size):
        out[i] = gradient_factor(h[i], norm, dim)


def _viscous_stress_impl(
    x, v, m, h, rho, omega, start, index, size, periodic, kid, norm, kappa, nu, nu_bulk,
    grad, stress, heating,
):  # fmt: skip
    """Fill ``grad[i]`` (dv_a/dx_b), ``stress[i]`` (sigma_i / (Omega_i rho_i^2)) and
    ``heating[i]`` (sigma_i : G_i / rho_i) for every particle."""
    n, dim = x.shape
    for i in prange(n):
        dx = np.empty(dim)
        g = np.zeros((dim, dim))
        hi = h[i]
        cw = gradient_factor(hi, norm, dim)
        support2 = (kappa * hi) ** 2
        p = start[i]
        end = start[i + 1]
        while p < end:
            j, p = next_neighbour(index, p, i)
            if j == i:
                continue
            r2 = pair_separation(x, i, j, size, periodic, dx)
            if r2 >= support2 or r2 == 0.0:
                continue
            r = np.sqrt(r2)
            # m_j F_ij(h_i) / r: grad_i W_ij = (F / r) x_ij
            fr = m[j] * cw * kernel_shape(r / hi, kid, dim)[1] / r
            for a in range(dim):
                dva = fr * (v[i, a] - v[j, a])
                for b in range(dim):
                    g[a, b] += dva * dx[b]
        c = -1.0 / (omega[i] * rho[i])
        trace = 0.0
        for a in range(dim):
            for b in range(dim):
                g[a, b] *= c
            trace += g[a, a]
        # sigma / rho = nu (G + G^T) + (nu_b - 2 nu / d) tr(G) 1
        s_iso = (nu_bulk - 2.0 * nu / dim) * trace
        to_s = 1.0 / (omega[i] * rho[i])
        q = 0.0
        for a in range(dim):
            for b in range(dim):
                s = nu * (g[a, b] + g[b, a])
                if a == b:
                    s += s_iso
                q += s * g[a, b]
                grad[i, a, b] = g[a, b]
                stress[i, a, b] = s * to_s
        heating[i] = q


def _viscous_forces_impl(
    x, m, h, stress, start, index, size, periodic, kid, kappa, grad_norm, acc
):  # fmt: skip
    """Add sum_j m_j [S_i F_ij(h_i) + S_j F_ij(h_j)] . x_ij / r_ij to ``acc[i]``, with
    ``stress`` S = sigma / (Omega rho^2) from the stress loop and ``grad_norm`` from
    :func:`_gradient_norm`."""
    n, dim = x.shape
    for i in prange(n):
        dx = np.empty(dim)
        ai = np.zeros(dim)
        hi = h[i]
        p = start[i]
        end = start[i + 1]
        while p < end:
            j, p = next_neighbour(index, p, i)
            if j == i:
                continue
            r2 = pair_separation(x, i, j, size, periodic, dx)
            ok, r, dfi, dfj = pair_kernel_slopes(r2, hi, h[j], kappa, kid, dim, False)
            if not ok:
                continue
            fi = grad_norm[i] * dfi
            fj = grad_norm[j] * dfj
            c = m[j] / r
            for a in range(dim):
                t = 0.0
                for b in range(dim):
                    t += (stress[i, a, b] * fi + stress[j, a, b] * fj) * dx[b]
                ai[a] += c * t
        for a in range(dim):
            acc[i, a] += ai[a]


def _conduction_impl(
    x, u, m, h, rho, start, index, size, periodic, kid, kappa, diffusivity, grad_norm, du_dt
):  # fmt: skip
    """Add the Brookshaw / Cleary-Monaghan conduction rate to ``du_dt[i]``."""
    n, dim = x.shape
    for i in prange(n):
        dx = np.empty(dim)
        dui = 0.0
        hi = h[i]
        ui = u[i]
        rhoi = rho[i]
        p = start[i]
        end = start[i + 1]
        while p < end:
            j, p = next_neighbour(index, p, i)
            if j == i:
                continue
            r2 = pair_separation(x, i, j, size, periodic, dx)
            ok, r, dfi, dfj = pair_kernel_slopes(r2, hi, h[j], kappa, kid, dim, False)
            if not ok:
                continue
            fi = grad_norm[i] * dfi
            fj = grad_norm[j] * dfj
            # 0.5 (F_i + F_j) * 4 kappa / (rho_i + rho_j)
            dui += m[j] * 2.0 * diffusivity / (rhoi + rho[j]) * (ui - u[j]) * (fi + fj) / r
        du_dt[i] += dui


_stress_serial, _stress_parallel = serial_and_parallel(_viscous_stress_impl)
_vforces_serial, _vforces_parallel = serial_and_parallel(_viscous_forces_impl)
_conduction_serial, _conduction_parallel = serial_and_parallel(_conduction_impl)


def gradient_norm(h: np.ndarray, norm: float, dim: int, out: np.ndarray) -> None:
    """Fill ``out`` with :math:`\\sigma_d / h_i^{d+1}` (the factor of :math:`\\partial W /
    \\partial r` per particle)."""
    _gradient_norm(h, norm, dim, out)


def viscous_stress(*args, parallel=True):
    """Velocity gradient, viscous stress and viscous heating of every particle.

    Arguments: ``x, v, m, h, rho, omega, start, index, size, periodic, kid, norm, kappa,
    nu, nu_bulk, grad, stress, heating``; ``grad`` and ``stress`` are ``(N, d, d)`` outputs
    (:math:`G_i` and :math:`\\sigma_i / (\\Omega_i \\rho_i^2)`), ``heating`` the
    ``(N,)`` output :math:`\\sigma_i : G_i / \\rho_i`. ``kappa`` is the kernel support in
    units of h.
    """
    return (_stress_parallel if parallel else _stress_serial)(*args)


def viscous_forces(*args, parallel=True):
    """Add the divergence of the viscous stress to the accelerations.

    Arguments: ``x, m, h, stress, start, index, size, periodic, kid, kappa, grad_norm,
    acc``, with ``stress`` from :func:`viscous_stress` and ``grad_norm`` from
    :func:`gradient_norm`.
    """
    return (_vforces_parallel if parallel else _vforces_serial)(*args)


def conduction(*args, parallel=True):
    """Add the heat-conduction rate to ``du_dt``.

    Arguments: ``x, u, m, h, rho, start, index, size, periodic, kid, kappa, diffusivity,
    grad_norm, du_dt``; ``kappa`` is the kernel support in units of h, ``diffusivity`` the
    thermal diffusivity :math:`\\kappa` (code units).
    """
    return (_conduction_parallel if parallel else _conduction_serial)(*args)
