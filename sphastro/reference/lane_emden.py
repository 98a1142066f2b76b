r"""Lane-Emden polytropes: the reference profiles of planets in hydrostatic equilibrium.

A polytrope :math:`P = K\rho^{1 + 1/n}` in hydrostatic equilibrium has
:math:`\rho = \rho_c\,\theta^n(\xi)`, :math:`r = a\xi`, where :math:`\theta` solves the
Lane-Emden equation

.. math::

    \frac{1}{\xi^2}\frac{d}{d\xi}\left(\xi^2 \frac{d\theta}{d\xi}\right) = -\theta^n,
    \qquad \theta(0) = 1,\ \theta'(0) = 0,

with its first zero :math:`\xi_1` at the surface, :math:`R = a\xi_1`, and

.. math::

    a^2 = \frac{(n + 1) K \rho_c^{1/n - 1}}{4\pi G}, \qquad
    M = 4\pi a^3 \rho_c\,\omega_n, \quad \omega_n = -\xi_1^2\,\theta'(\xi_1), \qquad
    M(<r) = 4\pi a^3 \rho_c\,\bigl(-\xi^2\theta'(\xi)\bigr).

For :math:`n = 1` it is analytic: :math:`\theta = \sin\xi/\xi`, :math:`\xi_1 = \pi`,
:math:`\rho_c = \pi M / (4R^3)`, :math:`K = 2GR^2/\pi`. Other :math:`0 \le n < 5` are
integrated with :func:`scipy.integrate.solve_ivp` (DOP853, rtol 1e-12) from a series
start at small :math:`\xi`.

Everything here works in any consistent units (plain floats): the planet scene passes
code units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["LaneEmden", "Polytrope", "polytrope", "solution"]


@dataclass(frozen=True)
class LaneEmden:
    """The dimensionless solution :math:`\\theta(\\xi)` of index ``n``, tabulated.

    Attributes
    ----------
    n : float
    xi1 : float
        First zero of :math:`\\theta` (the surface).
    omega : float
        :math:`-\\xi_1^2\\theta'(\\xi_1)`.
    xi, theta, dtheta : ndarray
        The solution on a fine grid from 0 to :math:`\\xi_1`.
    """

    n: float
    xi1: float
    omega: float
    xi: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray

    def theta_at(self, xi) -> np.ndarray:
        """:math:`\\theta(\\xi)`, 0 outside the surface (clipped at 0 inside, for n < 1)."""
        xi = np.asarray(xi, dtype=np.float64)
        if self.n == 1.0:
            with np.errstate(invalid="ignore", divide="ignore"):
                out = np.where(xi > 1e-8, np.sin(xi) / np.where(xi > 0, xi, 1.0), 1.0)
        else:
            out = np.interp(xi, self.xi, self.theta)
        return np.where(xi < self.xi1, np.maximum(out, 0.0), 0.0)

    def mass_fraction(self, xi) -> np.ndarray:
        """:math:`M(<\\xi)/M = \\xi^2\\theta'(\\xi) / (\\xi_1^2\\theta'(\\xi_1))`."""
        xi = np.minimum(np.asarray(xi, dtype=np.float64), self.xi1)
        if self.n == 1.0:
            m = np.sin(xi) - xi * np.cos(xi)  # -xi^2 theta' for theta = sin(xi)/xi
        else:
            m = -(xi**2) * np.interp(xi, self.xi, self.dtheta)
        return m / self.omega


@lru_cache(maxsize=16)
def solution(n: float) -> LaneEmden:
    """Solve the Lane-Emden equation of index ``0 <= n < 5``."""
    n = float(n)
    if not math.isfinite(n) or not 0.0 <= n < 5.0:
        raise ValueError(f"polytropic_index: must lie in [0, 5) for a finite star, got {n!r}")
    if n == 1.0:
        xi = np.linspace(0.0, math.pi, 4001)
        xs = np.where(xi > 0, xi, 1.0)
        theta = np.where(xi > 0, np.sin(xs) / xs, 1.0)
        dtheta = np.where(xi > 0, np.cos(xs) / xs - np.sin(xs) / xs**2, 0.0)
        return LaneEmden(1.0, math.pi, math.pi, xi, theta, dtheta)
    from scipy.integrate import solve_ivp

    # Series start: theta = 1 - xi^2/6 + n xi^4/120, theta' = -xi/3 + n xi^3/30.
    x0 = 1e-4
    y0 = [1.0 - x0**2 / 6 + n * x0**4 / 120, -x0 / 3 + n * x0**3 / 30]

    def rhs(x, y):
        return [y[1], -(max(y[0], 0.0) ** n) - 2.0 * y[1] / x]

    def surface(x, y):
        return y[0]

    surface.terminal = True
    surface.direction = -1
    sol = solve_ivp(
        rhs,
        (x0, 20.0),
        y0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-14,
        events=surface,
        dense_output=True,
    )
    if not sol.t_events[0].size:
        raise RuntimeError(f"Lane-Emden n = {n}: no surface found before xi = 20")
    xi1 = float(sol.t_events[0][0])
    xi = np.concatenate([[0.0], np.linspace(x0, xi1, 4000)])
    y = sol.sol(xi[1:])
    theta = np.concatenate([[1.0], y[0]])
    dtheta = np.concatenate([[0.0], y[1]])
    theta[-1] = 0.0
    return LaneEmden(n, xi1, float(-(xi1**2) * dtheta[-1]), xi, theta, dtheta)


@dataclass(frozen=True)
class Polytrope:
    """A polytropic sphere of given mass and radius (any consistent units, floats).

    Attributes
    ----------
    mass, radius, n, G : float
    central_density : float
        :math:`\\rho_c = M / (4\\pi a^3 \\omega_n)`.
    K : float
        :math:`K = 4\\pi G a^2 \\rho_c^{1 - 1/n} / (n + 1)`.
    gamma : float
        :math:`1 + 1/n`.
    """

    mass: float
    radius: float
    n: float
    G: float

    @property
    def le(self) -> LaneEmden:
        return solution(self.n)

    @property
    def scale(self) -> float:
        """:math:`a = R / \\xi_1`."""
        return self.radius / self.le.xi1

    @property
    def central_density(self) -> float:
        return self.mass / (4.0 * math.pi * self.scale**3 * self.le.omega)

    @property
    def K(self) -> float:
        if self.n == 0:
            raise ValueError("polytropic_index: n = 0 is incompressible (no finite K)")
        return (
            4.0
            * math.pi
            * self.G
            * self.scale**2
            * self.central_density ** (1.0 - 1.0 / self.n)
            / (self.n + 1.0)
        )

    @property
    def gamma(self) -> float:
        return 1.0 + 1.0 / self.n

    def density(self, r) -> np.ndarray:
        """:math:`\\rho(r) = \\rho_c\\theta^n(r/a)`, 0 outside R."""
        return self.central_density * self.le.theta_at(np.asarray(r) / self.scale) ** self.n

    def enclosed_mass(self, r) -> np.ndarray:
        """:math:`M(<r)`."""
        return self.mass * self.le.mass_fraction(np.asarray(r) / self.scale)

    def radius_of_mass_fraction(self, q) -> np.ndarray:
        """Inverse of :meth:`enclosed_mass`: the radius enclosing a fraction q of M."""
        xi = self.le.xi
        frac = self.le.mass_fraction(xi)
        return np.interp(q, frac, xi) * self.scale

    def potential_energy(self) -> float:
        """:math:`W = -\\frac{3}{5 - n} \\frac{GM^2}{R}`."""
        return -3.0 / (5.0 - self.n) * self.G * self.mass**2 / self.radius


def polytrope(mass: float, radius: float, n: float = 1.0, G: float = 1.0) -> Polytrope:
    """The polytropic sphere of index ``n`` with this mass and radius."""
    for name, val in (("mass", mass), ("radius", radius), ("G", G)):
        if not math.isfinite(val) or val <= 0:
            raise ValueError(f"{name}: must be a positive number, got {val!r}")
    solution(n)
    return Polytrope(float(mass), float(radius), float(n), float(G))
