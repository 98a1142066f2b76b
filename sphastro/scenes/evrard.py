r"""The Evrard (1988) collapse: a cold gas sphere falling in on itself and bouncing.

A sphere of mass :math:`M = 1` and radius :math:`R = 1` (G = 1) with
:math:`\rho = M / (2\pi R^2 r)`, so :math:`M(<r) = M r^2/R^2`, at rest with
:math:`u = 0.05\, GM/R` and :math:`\gamma = 5/3`. Its thermal energy is far too small to
hold it up: it collapses in about one free-fall time, a shock forms at the centre and
bounces out, and most of the kinetic energy becomes heat. At :math:`t = 0`

.. math::

    E = U + W = 0.05 - \frac23 = -0.6167,

the potential of the :math:`1/r` profile being :math:`W = -\int_0^R G M(r)\,dM / r
= -\tfrac23 GM^2/R`. Hydrodynamics and self-gravity act together; the total energy
stays constant through the bounce (SWIFT's and Gadget's classic test: within a 2% band).

**Softening.** Gravity is softened with the cubic-spline kernel at a *fixed* length
(0.02 by default, as SWIFT and Gadget soften gas with a fixed length). Softening at each
particle's h (``softening="smoothing_length"``) makes the potential depend on h, and
without the :math:`\partial\phi/\partial h` terms of Price & Monaghan (2007), which
this code does not have yet, energy is not conserved when h changes fast: through this
collapse it drifts by 4% at N = 1000, against 0.03% with the fixed length.

Particles sit on a stretched lattice (:func:`sphastro.scenes.planets.stretched_lattice`)
whose radius of rank :math:`k` encloses the mass fraction :math:`(k+1/2)/N`.
"""

from __future__ import annotations

import numpy as np

from ..eos import IdealGas
from ..particles import Particles
from ..physics.hydro import Hydrodynamics
from ..physics.self_gravity import SelfGravity
from ..simulation import Scene
from ..units import UnitSystem
from .planets import stretched_lattice

__all__ = ["evrard", "EVRARD_INITIAL_ENERGY"]

#: Total energy of the continuous sphere at t = 0: U + W = 0.05 - 2/3.
EVRARD_INITIAL_ENERGY = 0.05 - 2.0 / 3.0


class _InverseRProfile:
    """M(<r) = r^2 (M = R = 1): the radius enclosing a mass fraction q is sqrt(q)."""

    radius = 1.0

    @staticmethod
    def radius_of_mass_fraction(q):
        return np.sqrt(q)


def evrard(
    n_particles: int = 4000,
    *,
    internal_energy: float = 0.05,
    t_end: float = 1.5,
    kernel: str = "cubic",
    softening: float | str = 0.02,
    opening_angle: float = 0.5,
    courant: float = 0.5,
    parallel: bool = True,
) -> Scene:
    """The Evrard collapse in units G = M = R = 1.

    Parameters
    ----------
    n_particles : int
        Equal-mass particles (>= 100).
    internal_energy : float
        Specific internal energy of the gas (0.05 in Evrard 1988).
    t_end : float
        Default end time; maximum compression is near t = 0.8-1.0, so 1.5 covers the bounce.
    softening : float or "smoothing_length"
        Kernel-softening length of gravity (see above).
    kernel, opening_angle, courant, parallel
        Hydro kernel (also the gravitational softening kernel), tree opening angle,
        Courant factor, threads.
    """
    if isinstance(n_particles, bool) or int(n_particles) != n_particles or n_particles < 100:
        raise ValueError(f"n_particles: must be an integer >= 100, got {n_particles!r}")
    n = int(n_particles)
    x = stretched_lattice(n, _InverseRProfile())
    r = np.sqrt(np.sum(x**2, axis=1))
    rho = 1.0 / (2.0 * np.pi * np.maximum(r, 1e-3))
    hydro = Hydrodynamics(IdealGas(5.0 / 3.0), kernel=kernel, courant=courant, parallel=parallel)
    particles = Particles(
        x,
        np.zeros_like(x),
        masses=1.0 / n,
        internal_energy=float(internal_energy),
        smoothing_length=hydro.eta_for(3) * (1.0 / n / rho) ** (1.0 / 3.0),
    )
    gravity = SelfGravity(
        1.0, softening, kernel=kernel, opening_angle=opening_angle, parallel=parallel
    )
    return Scene(
        particles,
        [hydro, gravity],
        UnitSystem.dimensionless(),
        name="evrard",
        t_end=float(t_end),
        parameters={
            "n_particles": n,
            "internal_energy": float(internal_energy),
            "gamma": 5.0 / 3.0,
            "kernel": kernel,
            "opening_angle": float(opening_angle),
            "softening": softening,
        },
    )
