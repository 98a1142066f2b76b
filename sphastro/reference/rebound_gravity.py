"""rebound as the independent point-mass gravity reference.

:func:`accelerations` and :func:`potential_energy` take the same arguments as
:func:`sphastro.gravity.accelerations` and evaluate them with rebound's direct
``basic`` gravity (Rein & Liu 2012), so our direct sum and tree can be checked against a
code that shares nothing with ours. ``sim.G`` is set explicitly in the code units of the
input (rebound's own unit helper uses an older value of G).

:func:`integrate` integrates point masses with rebound's IAS15 (Rein & Spiegel 2015), the
reference for our leapfrog orbits.
"""

from __future__ import annotations

import ctypes

import astropy.constants as const
import astropy.units as u
import numpy as np
import rebound

from ..gravity import prepare

__all__ = ["accelerations", "potential_energy", "simulation", "integrate"]


def simulation(positions, masses, *, softening, G=const.G, velocities=None):
    """A rebound Simulation holding the particles (code units of the input), and the
    input's length and mass units."""
    x, m, eps, g, _, _, length, mass_unit = prepare(positions, masses, softening, G, "plummer")
    if np.ptp(eps) != 0:
        raise ValueError("softening: rebound supports one global softening length")
    sim = rebound.Simulation()
    sim.G = g
    sim.softening = float(eps[0])
    sim.gravity = "basic"
    if velocities is None:
        v = np.zeros_like(x)
    elif isinstance(velocities, u.Quantity):
        v = velocities.to_value(length / u.s)
    else:
        v = np.asarray(velocities, dtype=np.float64)
    for k in range(x.shape[0]):
        sim.add(m=m[k], x=x[k, 0], y=x[k, 1], z=x[k, 2], vx=v[k, 0], vy=v[k, 1], vz=v[k, 2])
    return sim, length, mass_unit


def accelerations(positions, masses, *, softening, G=const.G):
    """Accelerations from rebound's ``basic`` (direct) gravity, same units as ours."""
    sim, length, _ = simulation(positions, masses, softening=softening, G=G)
    rebound.clibrebound.reb_simulation_update_acceleration(ctypes.byref(sim))
    acc = np.array([[p.ax, p.ay, p.az] for p in sim.particles])
    return acc if length is None else acc * (length / u.s**2)


def potential_energy(positions, masses, *, softening, G=const.G):
    """Total (softened) potential energy from rebound, for particles at rest."""
    sim, length, mass_unit = simulation(positions, masses, softening=softening, G=G)
    e = sim.energy()
    return e if length is None else e * mass_unit * (length / u.s) ** 2


def integrate(sim: rebound.Simulation, times, *, epsilon: float = 1e-9):
    """Integrate ``sim`` with IAS15 and return positions (len(times), N, 3) and energies.

    ``epsilon`` is IAS15's precision parameter (rebound's default is 1e-9).
    """
    sim.integrator = "ias15"
    sim.integrator.epsilon = epsilon  # rebound 5: integrator fields live on sim.integrator
    n = sim.N
    xs = np.empty((len(times), n, 3))
    es = np.empty(len(times))
    for k, t in enumerate(times):
        sim.integrate(t, exact_finish_time=1)
        xs[k] = [[p.x, p.y, p.z] for p in sim.particles]
        es[k] = sim.energy()
    return xs, es
