r"""The Tillotson (1962) equation of state, in code units, on particle arrays.

With :math:`\eta = \rho/\rho_0`, :math:`\mu = \eta - 1`, :math:`\nu = 1/\eta - 1` and
:math:`w = u/(u_0\eta^2) + 1`:

.. math::

    P_c &= \left(a + \frac{b}{w}\right)\rho u + A\mu + B\mu^2
        \quad\text{(compressed or cold)},\\
    P_e &= a\rho u + \left(\frac{b\rho u}{w} + A\mu e^{-\beta\nu}\right)
        e^{-\alpha\nu^2} \quad\text{(expanded and hot)},

:math:`P = P_c` where :math:`\eta > 1` or :math:`u < u_{iv}`, :math:`P = P_e` where
:math:`\eta < 1` and :math:`u > u_{cv}`, and in between the hybrid
:math:`P = [(u - u_{iv})P_e + (u_{cv} - u)P_c]/(u_{cv} - u_{iv})` (Melosh 1989). Below
:math:`\eta_{min}` the cold pressure :math:`P_c` falls linearly to zero at
:math:`\eta_{zero}` (for water and ice, which cannot hold tension), and the pressure has
a floor :math:`P_{min}`.

The sound speed is that of the pressure as evaluated,
:math:`c^2 = \partial P/\partial\rho|_u + (P/\rho^2)\,\partial P/\partial u|_\rho`, from
the analytic derivatives of each branch (the hybrid's including its
:math:`(P_e - P_c)/(u_{cv} - u_{iv})` term), with a floor :math:`c^2 \ge A/\rho_0` (the
bulk sound speed at the reference density) where the expanded branch or the pressure
floor make it small or negative.

Parameters are passed as one float array ``par`` in the order of :data:`PARAMETERS`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = ["PARAMETERS", "tillotson_state", "tillotson_update"]

#: The order of the parameters in ``par``.
PARAMETERS = ("rho_0", "a", "b", "A", "B", "u_0", "u_iv", "u_cv", "alpha", "beta", "eta_min",
              "eta_zero", "P_min")  # fmt: skip


@njit(cache=True, inline="always")
def _cold(rho, u, par):
    """P_c and its partial derivatives in rho and u (with the low-density ramp)."""
    rho_0, a, b, A, B, u_0 = par[0], par[1], par[2], par[3], par[4], par[5]
    eta_min, eta_zero = par[10], par[11]
    eta = rho / rho_0
    mu = eta - 1.0
    wm1 = u / (u_0 * eta * eta)  # w - 1
    w = wm1 + 1.0
    p = (a + b / w) * rho * u + A * mu + B * mu * mu
    dp_drho = (a + b / w) * u + 2.0 * b * u * wm1 / (w * w) + (A + 2.0 * B * mu) / rho_0
    dp_du = (a + b / w) * rho - b * rho * wm1 / (w * w)
    if eta < eta_zero:
        return 0.0, 0.0, 0.0
    if eta < eta_min:
        ramp = (eta - eta_zero) / (eta_min - eta_zero)
        dp_drho = ramp * dp_drho + p / (rho_0 * (eta_min - eta_zero))
        dp_du = ramp * dp_du
        p = ramp * p
    return p, dp_drho, dp_du


@njit(cache=True, inline="always")
def _expanded(rho, u, par):
    """P_e and its partial derivatives in rho and u."""
    rho_0, a, b, A, u_0, alpha, beta = par[0], par[1], par[2], par[3], par[5], par[8], par[9]
    eta = rho / rho_0
    mu = eta - 1.0
    nu = 1.0 / eta - 1.0
    wm1 = u / (u_0 * eta * eta)
    w = wm1 + 1.0
    x = b * rho * u / w
    e_beta = math.exp(-beta * nu)
    y = A * mu * e_beta
    e_alpha = math.exp(-alpha * nu * nu)
    dnu_drho = -1.0 / (eta * eta * rho_0)
    dx_drho = b * u / w + 2.0 * b * u * wm1 / (w * w)
    dy_drho = A * e_beta * (1.0 / rho_0 - beta * mu * dnu_drho)
    de_drho = -2.0 * alpha * nu * dnu_drho * e_alpha
    p = a * rho * u + (x + y) * e_alpha
    dp_drho = a * u + (dx_drho + dy_drho) * e_alpha + (x + y) * de_drho
    dp_du = a * rho + (b * rho / w - b * rho * wm1 / (w * w)) * e_alpha
    return p, dp_drho, dp_du


@njit(cache=True)
def tillotson_state(rho, u, par):
    """Pressure and squared sound speed at one state (see the module notes)."""
    eta = rho / par[0]
    u_iv, u_cv, p_min = par[6], par[7], par[12]
    if eta > 1.0 or u < u_iv:
        p, dp_drho, dp_du = _cold(rho, u, par)
    elif eta < 1.0 and u > u_cv:
        p, dp_drho, dp_du = _expanded(rho, u, par)
    else:
        pc, dc_drho, dc_du = _cold(rho, u, par)
        pe, de_drho, de_du = _expanded(rho, u, par)
        span = u_cv - u_iv
        p = ((u - u_iv) * pe + (u_cv - u) * pc) / span
        dp_drho = ((u - u_iv) * de_drho + (u_cv - u) * dc_drho) / span
        dp_du = ((u - u_iv) * de_du + (u_cv - u) * dc_du + pe - pc) / span
    if p < p_min:
        p, dp_drho, dp_du = p_min, 0.0, 0.0
    c_sq = dp_drho + p / (rho * rho) * dp_du
    return p, max(c_sq, par[3] / par[0])


@njit(cache=True, parallel=True)
def tillotson_update(rho, u, par, pressure, sound_speed):
    """Fill ``pressure`` and ``sound_speed`` for every particle (each thread writes its
    own rows)."""
    for i in prange(rho.size):
        p, c_sq = tillotson_state(rho[i], u[i], par)
        pressure[i] = p
        sound_speed[i] = math.sqrt(c_sq)


def as_parameters(values: dict) -> np.ndarray:
    """``par`` from a mapping of :data:`PARAMETERS` (code units)."""
    return np.array([float(values[name]) for name in PARAMETERS])
