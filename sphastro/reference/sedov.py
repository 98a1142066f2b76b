r"""The Sedov-Taylor point blast: the self-similar solution and its shock radius.

An energy :math:`E` released at a point in a uniform gas of density :math:`\rho_0` and
negligible pressure drives a strong spherical shock of radius

.. math::

    R(t) = \xi_0 \left(\frac{E t^2}{\rho_0}\right)^{1/5},

with :math:`\xi_0` a number fixed by :math:`\gamma` through the energy integral (Sedov
1959; Taylor 1950; Landau & Lifshitz, Fluid Mechanics, section 106). With the shock speed
:math:`D = \dot R = \tfrac25 R/t` and :math:`\lambda = r/R`, write
:math:`v = D\,V(\lambda)`, :math:`\rho = \rho_0 G(\lambda)`, :math:`p = \rho_0 D^2
P(\lambda)`. Mass, momentum and entropy conservation become

.. math::

    (V-\lambda) G' + G V' = -\frac{2 G V}{\lambda}, \qquad
    (V-\lambda) V' + \frac{P'}{G} = \frac32 V, \qquad
    (V-\lambda)\left(\frac{P'}{P} - \gamma\frac{G'}{G}\right) = 3,

integrated inward from the strong-shock jump at :math:`\lambda = 1`
(:math:`V = P = 2/(\gamma+1)`, :math:`G = (\gamma+1)/(\gamma-1)`). The energy inside
the shock, :math:`E = 4\pi\rho_0 R^3 D^2 I` with
:math:`I = \int_0^1 (\tfrac12 G V^2 + P/(\gamma-1)) \lambda^2 d\lambda`, gives
:math:`\xi_0 = (25 / (16\pi I))^{1/5}`: 1.1517 for :math:`\gamma = 5/3`, 1.0328 for 1.4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["SedovSolution", "solve", "shock_radius", "xi0"]

#: The integration stops at this lambda; the centre holds a negligible energy (G -> 0).
_LAMBDA_MIN = 1e-4


@dataclass(frozen=True)
class SedovSolution:
    """Self-similar profiles :math:`V, G, P` of :math:`\\lambda = r/R` and :math:`\\xi_0`."""

    gamma: float
    xi0: float
    lam: np.ndarray
    V: np.ndarray
    G: np.ndarray
    P: np.ndarray

    def shock_radius(self, t, energy: float = 1.0, density: float = 1.0):
        """:math:`R(t) = \\xi_0 (E t^2/\\rho_0)^{1/5}`."""
        return self.xi0 * (energy * np.asarray(t, dtype=float) ** 2 / density) ** 0.2

    def profiles(self, r, t, energy: float = 1.0, density: float = 1.0):
        """Density, radial velocity and pressure at radii ``r`` and time ``t`` (the
        ambient gas, at rest with zero pressure, outside the shock)."""
        R = self.shock_radius(t, energy, density)
        D = 0.4 * R / t
        lam = np.asarray(r, dtype=float) / R
        inside = lam < 1.0
        order = np.argsort(self.lam)
        lo, gi, vi, pi = (a[order] for a in (self.lam, self.G, self.V, self.P))
        rho = np.where(inside, density * np.interp(lam, lo, gi), density)
        vel = np.where(inside, D * np.interp(lam, lo, vi), 0.0)
        pres = np.where(inside, density * D**2 * np.interp(lam, lo, pi), 0.0)
        return rho, vel, pres


def _rhs(lam, y, gamma):
    V, G, P = y
    w = V - lam
    # Solve the three linear equations for (G', V', P') at this lambda.
    a = np.array([[w, G, 0.0], [0.0, w, 1.0 / G], [-gamma * w / G, 0.0, w / P]])
    b = np.array([-2.0 * G * V / lam, 1.5 * V, 3.0])
    dG, dV, dP = np.linalg.solve(a, b)
    return [dV, dG, dP]


@lru_cache(maxsize=32)
def _solve(gamma: float) -> SedovSolution:
    y0 = [2.0 / (gamma + 1.0), (gamma + 1.0) / (gamma - 1.0), 2.0 / (gamma + 1.0)]
    sol = solve_ivp(
        _rhs, (1.0, _LAMBDA_MIN), y0, args=(gamma,), rtol=1e-10, atol=1e-13, dense_output=True
    )
    if not sol.success:  # pragma: no cover - the system is regular for 1 < gamma < 3
        raise RuntimeError(f"sedov: integration failed for gamma = {gamma}: {sol.message}")
    lam = np.concatenate([np.linspace(1.0, 0.2, 4001), np.geomspace(0.2, _LAMBDA_MIN, 2001)[1:]])
    V, G, P = sol.sol(lam)
    integrand = (0.5 * G * V**2 + P / (gamma - 1.0)) * lam**2
    # lam decreases: integrate with the sign flipped.
    I = -np.trapezoid(integrand, lam)
    return SedovSolution(gamma, (25.0 / (16.0 * math.pi * I)) ** 0.2, lam, V, G, P)


def solve(gamma: float = 5.0 / 3.0) -> SedovSolution:
    """The self-similar Sedov-Taylor solution in three dimensions for ``gamma``."""
    gamma = float(gamma)
    if not math.isfinite(gamma) or not 1.0 < gamma < 3.0:
        raise ValueError(f"gamma: must lie in (1, 3), got {gamma!r}")
    return _solve(gamma)


def xi0(gamma: float = 5.0 / 3.0) -> float:
    """:math:`\\xi_0(\\gamma)` of :math:`R = \\xi_0 (E t^2/\\rho_0)^{1/5}`."""
    return solve(gamma).xi0


def shock_radius(t, energy: float = 1.0, density: float = 1.0, gamma: float = 5.0 / 3.0):
    """Shock radius :math:`R(t) = \\xi_0 (E t^2/\\rho_0)^{1/5}` (any consistent units)."""
    return solve(gamma).shock_radius(t, energy, density)
