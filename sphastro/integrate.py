r"""Kick-drift-kick leapfrog with predicted velocities, and the global time step.

One step of length :math:`\Delta t`:

.. math::

    \mathbf{v}^{n+1/2} = \mathbf{v}^n + \tfrac{\Delta t}{2}\mathbf{a}^n, \quad
    \mathbf{x}^{n+1} = \mathbf{x}^n + \Delta t\, \mathbf{v}^{n+1/2}, \quad
    \mathbf{v}^{n+1} = \mathbf{v}^{n+1/2} + \tfrac{\Delta t}{2}\mathbf{a}^{n+1},

and likewise for every evolved scalar (internal energy, viscosity coefficient). Forces
that depend on velocity (artificial viscosity) are evaluated with the predicted
:math:`\tilde{\mathbf{v}}^{n+1} = \mathbf{v}^{n+1/2} + \tfrac{\Delta t}{2}\mathbf{a}^n`
(as in Phantom, Price et al. 2018), then corrected by the second kick.

The time step is the minimum of every module's limit and of the acceleration criterion
:math:`\Delta t \le C_a \sqrt{h_i / |\mathbf{a}_i|}` (for particles with a length scale h).
"""

from __future__ import annotations

import numpy as np

from .particles import Particles


def evolved_array(particles: Particles, name: str) -> np.ndarray:
    """The array holding an evolved scalar field."""
    if name == "internal_energy":
        return particles.internal_energy
    return particles.fields[name]


def kick(particles: Particles, derivs, dt: float) -> None:
    """v += dt a and f += dt df/dt for every evolved field, in place."""
    particles.velocities += dt * derivs.acceleration
    for name, rate in derivs.rates.items():
        evolved_array(particles, name)[...] += dt * rate


def acceleration_timestep(particles: Particles, acceleration: np.ndarray, factor: float) -> float:
    """:math:`C_a \\min_i \\sqrt{h_i/|a_i|}` over particles with a smoothing length."""
    h = particles.smoothing_length
    if h is None:
        return np.inf
    a = np.sqrt(np.sum(acceleration**2, axis=1))
    moving = a > 0
    if not moving.any():
        return np.inf
    return float(factor * np.sqrt(np.min(h[moving] / a[moving])))
