r"""Equations of state of several materials in one particle set, in code units.

Each particle carries a material id (SWIFT's planetary numbering); a material is one
*slot* of the mixture, of one of three kinds:

* ``IDEAL_GAS``: :math:`P = (\gamma - 1)\rho u`, :math:`c^2 = \gamma(\gamma - 1)u`;
* ``TILLOTSON``: :func:`sphastro.core.tillotson.tillotson_state`;
* ``TABLE``: a table of :math:`P(\rho, u)` and :math:`c(\rho, u)` in SWIFT's planetary
  layout (:func:`table_state`).

One loop over the particles (:func:`mixed_update`) looks up each particle's slot and
calls that kind's state function: no Python-level work per particle or per material.

A slot may also hold a *profile* :math:`u(\rho)` (a barotrope, sampled in
:math:`\ln\rho`): the state is then evaluated at :math:`u(\rho)` instead of the
particle's own u. This is how a layered planet is relaxed at the entropy or temperature
profile it was built with, as :class:`~sphastro.eos.Polytrope` relaxes a polytrope.

Table interpolation
-------------------
A table holds, for ``nr`` densities :math:`\rho_i` (increasing) and ``nt`` columns
(temperatures), :math:`u_{ij}` (increasing in j along each row), :math:`P_{ij}` and
:math:`c_{ij}`, all as natural logarithms. At :math:`(\rho, u)`:

.. math::

    w_\rho = \frac{\ln\rho - \ln\rho_i}{\ln\rho_{i+1} - \ln\rho_i}, \qquad
    w_k = \frac{\ln u - \ln u_{k j_k}}{\ln u_{k, j_k+1} - \ln u_{k j_k}}
    \quad (k = i, i + 1),

    \ln P = (1 - w_\rho)\left[(1 - w_i)\ln P_{i j_i} + w_i \ln P_{i, j_i+1}\right]
          + w_\rho\left[(1 - w_{i+1})\ln P_{i+1, j_{i+1}}
          + w_{i+1}\ln P_{i+1, j_{i+1}+1}\right],

the bilinear interpolation in :math:`(\ln\rho, \ln u)` of SWIFT's planetary tables,
where each of the two bracketing density rows is searched for u on its own. The weights
are clamped to [0, 1]: outside the table the state is that of its edge. Below a row's
coldest energy (its lowest temperature) the pressure no longer depends on u, which sets
the energy floor of a tabulated material.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .tillotson import tillotson_state

__all__ = ["IDEAL_GAS", "TILLOTSON", "TABLE", "table_state", "mixed_update"]

IDEAL_GAS, TILLOTSON, TABLE = 0, 1, 2


@njit(cache=True, inline="always")
def _bracket(x, arr, lo, n):
    """The index i in [lo, lo + n - 2] with arr[i] <= x < arr[i + 1] (the edge pair
    outside): bisection over the increasing ``arr[lo:lo + n]``."""
    a, b = lo, lo + n - 1
    if x <= arr[a]:
        return a
    if x >= arr[b]:
        return b - 1
    while b - a > 1:
        mid = (a + b) // 2
        if arr[mid] <= x:
            a = mid
        else:
            b = mid
    return a


@njit(cache=True, inline="always")
def _weight(x, x0, x1):
    """Linear weight of x between x0 and x1, clamped to [0, 1] (1 where x0 == x1)."""
    if x1 <= x0:
        return 1.0
    w = (x - x0) / (x1 - x0)
    return min(max(w, 0.0), 1.0)


@njit(cache=True)
def table_state(rho, u, log_rho, log_u, log_p, log_c, r0, nr, g0, nt):
    """Pressure and squared sound speed from one table (see the module notes).

    The table's densities are ``log_rho[r0:r0 + nr]``; row i of its grids starts at
    ``g0 + i * nt`` in ``log_u``, ``log_p`` and ``log_c``.
    """
    lr = math.log(max(rho, 1e-300))
    lu = math.log(max(u, 1e-300))
    i = _bracket(lr, log_rho, r0, nr)
    wr = _weight(lr, log_rho[i], log_rho[i + 1])
    row = g0 + (i - r0) * nt
    j1 = _bracket(lu, log_u, row, nt)
    w1 = _weight(lu, log_u[j1], log_u[j1 + 1])
    j2 = _bracket(lu, log_u, row + nt, nt)
    w2 = _weight(lu, log_u[j2], log_u[j2 + 1])
    lp = (1.0 - wr) * ((1.0 - w1) * log_p[j1] + w1 * log_p[j1 + 1]) + wr * (
        (1.0 - w2) * log_p[j2] + w2 * log_p[j2 + 1]
    )
    lc = (1.0 - wr) * ((1.0 - w1) * log_c[j1] + w1 * log_c[j1 + 1]) + wr * (
        (1.0 - w2) * log_c[j2] + w2 * log_c[j2 + 1]
    )
    return math.exp(lp), math.exp(2.0 * lc)


@njit(cache=True, inline="always")
def _profile_u(rho, lr_prof, u_prof, b0, nb):
    """u on a slot's profile at density rho (linear in ln rho, the end values outside)."""
    lr = math.log(max(rho, 1e-300))
    k = _bracket(lr, lr_prof, b0, nb)
    w = _weight(lr, lr_prof[k], lr_prof[k + 1])
    return (1.0 - w) * u_prof[k] + w * u_prof[k + 1]


@njit(cache=True, parallel=True)
def mixed_update(rho, u, material_id, slot_of, kinds, par, tables, log_rho, log_u, log_p,
                 log_c, profiles, lr_prof, u_prof, pressure, sound_speed):  # fmt: skip
    """Fill ``pressure`` and ``sound_speed`` of every particle from its material's EOS
    (each thread writes its own rows).

    ``slot_of[id]`` is the slot of material ``id`` (-1: not in the mixture, which the
    caller has excluded); ``kinds[s]`` its kind, ``par[s]`` its parameters
    (``par[s, 0]`` is gamma for an ideal gas, the Tillotson parameters otherwise),
    ``tables[s] = (r0, nr, g0, nt)`` its table, and ``profiles[s] = (b0, nb)`` its
    profile (``nb = 0``: none).
    """
    for i in prange(rho.size):
        s = slot_of[material_id[i]]
        r = rho[i]
        e = u[i]
        if profiles[s, 1] > 1:
            e = _profile_u(r, lr_prof, u_prof, profiles[s, 0], profiles[s, 1])
        kind = kinds[s]
        if kind == IDEAL_GAS:
            gamma = par[s, 0]
            p = (gamma - 1.0) * r * e
            c_sq = gamma * (gamma - 1.0) * max(e, 0.0)
        elif kind == TILLOTSON:
            p, c_sq = tillotson_state(r, e, par[s])
        else:
            t = tables[s]
            p, c_sq = table_state(r, e, log_rho, log_u, log_p, log_c, t[0], t[1], t[2], t[3])
        pressure[i] = p
        sound_speed[i] = math.sqrt(c_sq)


def empty_profiles(n_slots: int):
    """No profiles for any of ``n_slots`` slots (the arrays :func:`mixed_update` takes)."""
    return np.zeros((n_slots, 2), dtype=np.int64), np.zeros(2), np.zeros(2)
