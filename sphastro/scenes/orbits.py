"""Point-mass orbits: a Kepler two-body orbit and the figure-eight three-body orbit.

Both scenes list only :class:`~sphastro.physics.PointMasses`: no hydrodynamics, no
neighbour search. They take plain floats in units with G = 1 (documented as such), or, for
:func:`kepler`, astropy Quantities for the masses and the semi-major axis.
"""

from __future__ import annotations

import math

import astropy.units as u
import numpy as np

from ..particles import Particles
from ..physics.point_masses import PointMasses
from ..simulation import Scene
from ..units import UnitSystem
from .arguments import check_arguments

__all__ = ["kepler", "figure_eight", "FIGURE_EIGHT_PERIOD"]

#: Period of the figure-eight orbit for G = m = 1 (Chenciner & Montgomery 2000; Simo 2002).
FIGURE_EIGHT_PERIOD = 6.32591398


def kepler(
    eccentricity: float = 0.6,
    *,
    total_mass=1.0,
    mass_ratio: float = 1e-3,
    semi_major_axis=1.0,
    timestep: float | None = None,
    eta: float = 0.01,
) -> Scene:
    r"""Two point masses on a Kepler orbit, started at pericentre, centre-of-mass frame.

    Parameters
    ----------
    eccentricity : float
        In [0, 1).
    total_mass, semi_major_axis : float or Quantity
        Plain floats in units with G = 1, or a mass and a length Quantity (then the code
        units are those, with G = 1).
    mass_ratio : float
        m2 / m1, > 0.
    timestep : float or Quantity, optional
        Fixed step: a time Quantity, or a plain number in units of the orbital period;
        adaptive (``eta``) if omitted.

    Notes
    -----
    Pericentre :math:`r_p = a(1-e)`, relative speed there
    :math:`v_p = \sqrt{G M (1+e) / (a (1-e))}`, period :math:`P = 2\pi\sqrt{a^3/(G M)}`.
    """
    check_arguments("kepler", locals())
    if not np.isfinite(eccentricity) or not 0 <= eccentricity < 1:
        raise ValueError(f"eccentricity: must lie in [0, 1), got {eccentricity!r}")
    if not np.isfinite(mass_ratio) or mass_ratio <= 0:
        raise ValueError(f"mass_ratio: must be a positive number, got {mass_ratio!r}")
    if isinstance(total_mass, u.Quantity) or isinstance(semi_major_axis, u.Quantity):
        units = UnitSystem(length=semi_major_axis, mass=total_mass)
        M = a = 1.0
    else:
        units = UnitSystem.dimensionless()
        M = float(total_mass)
        a = float(semi_major_axis)
        if not (np.isfinite(M) and M > 0):
            raise ValueError(f"total_mass: must be positive, got {total_mass!r}")
        if not (np.isfinite(a) and a > 0):
            raise ValueError(f"semi_major_axis: must be positive, got {semi_major_axis!r}")
    G = units.G
    e = float(eccentricity)
    m1 = M / (1 + mass_ratio)
    m2 = M - m1
    rp = a * (1 - e)
    vp = math.sqrt(G * M * (1 + e) / (a * (1 - e)))
    period = 2 * math.pi * math.sqrt(a**3 / (G * M))
    x = np.array([[-m2 / M * rp, 0, 0], [m1 / M * rp, 0, 0]])
    v = np.array([[0, -m2 / M * vp, 0], [0, m1 / M * vp, 0]])
    if isinstance(timestep, u.Quantity):
        if units.is_dimensionless:
            raise TypeError(
                "timestep: a Quantity needs total_mass and semi_major_axis as Quantities; "
                "with plain numbers give the step in orbital periods"
            )
        dt = float(units.to_code(timestep, "time", "timestep"))
        if not dt > 0:
            raise ValueError(f"timestep: must be > 0, got {timestep}")
    else:
        dt = None if timestep is None else _fraction(timestep, "timestep") * period
    module = PointMasses(
        timestep=None if dt is None else units.from_code_display(dt, "time"), eta=eta
    )
    return Scene(
        Particles(x, v, masses=np.array([m1, m2])),
        [module],
        units,
        name="kepler",
        t_end=units.from_code_display(10 * period, "time"),
        parameters={
            "eccentricity": e,
            "mass_ratio": mass_ratio,
            "period": units.from_code_display(period, "time"),
            "semi_major_axis": units.from_code_display(a, "length"),
            "total_mass": units.from_code_display(M, "mass"),
        },  # fmt: skip
    )


def _fraction(value, name: str) -> float:
    """A plain positive number (a step in orbital periods)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise TypeError(f"{name}: a number (in orbital periods) or a time Quantity, got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a positive number of periods, got {value!r}")
    return float(value)


def figure_eight(*, timestep: float | None = None, eta: float = 0.01) -> Scene:
    """The figure-eight choreography of three equal masses (G = m = 1), the initial
    conditions of Chenciner & Montgomery (2000) as given by Simo (2002).

    ``timestep`` is a fixed step in units of the period (adaptive if omitted).
    """
    x1 = np.array([0.97000436, -0.24308753, 0.0])
    v3 = np.array([-0.93240737, -0.86473146, 0.0])
    x = np.array([x1, -x1, np.zeros(3)])
    v = np.array([-v3 / 2, -v3 / 2, v3])
    dt = None if timestep is None else _fraction(timestep, "timestep") * FIGURE_EIGHT_PERIOD
    return Scene(
        Particles(x, v, masses=np.ones(3)),
        [PointMasses(timestep=dt, eta=eta)],
        UnitSystem.dimensionless(),
        name="figure_eight",
        t_end=10 * FIGURE_EIGHT_PERIOD,
        parameters={"period": FIGURE_EIGHT_PERIOD},
    )
