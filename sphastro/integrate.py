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
from numba import njit

from .particles import Particles


def evolved_array(particles: Particles, name: str) -> np.ndarray:
    """The array holding an evolved scalar field."""
    if name == "internal_energy":
        return particles.internal_energy
    return particles.fields[name]


@njit(cache=True)
def _drift_predict(x, v, a, dt):
    """x += dt (v + dt/2 a) (the drift with v^{n+1/2}); v += dt a (the prediction)."""
    n, dim = x.shape
    for i in range(n):
        for k in range(dim):
            vh = v[i, k] + 0.5 * dt * a[i, k]
            x[i, k] += dt * vh
            v[i, k] = vh + 0.5 * dt * a[i, k]


@njit(cache=True)
def _axpy(y, c, x):
    """y += c x for 1D arrays."""
    for i in range(y.size):
        y[i] += c * x[i]


@njit(cache=True)
def _correct(y, c, new, old):
    """y += c (new - old) for arrays of the same shape (flat loop)."""
    yf = y.reshape(-1)
    nf = new.reshape(-1)
    of = old.reshape(-1)
    for i in range(yf.size):
        yf[i] += c * (nf[i] - of[i])


def drift_and_predict(particles: Particles, derivs, dt: float) -> None:
    """First half of a KDK step: half kick, drift, and the predicted full kick.

    Positions move with :math:`v^{n+1/2}`; velocities and evolved fields become their
    predictions at :math:`t^{n+1}` (to be corrected by :func:`correct`).
    """
    _drift_predict(particles.positions, particles.velocities, derivs.acceleration, dt)
    for name, rate in derivs.rates.items():
        _axpy(evolved_array(particles, name), dt, rate)


def correct(particles: Particles, new, old, dt: float) -> None:
    """Second half kick: replace the predicted dt/2 old-rate kick by the new rate."""
    _correct(particles.velocities, 0.5 * dt, new.acceleration, old.acceleration)
    for name, rate in new.rates.items():
        _correct(evolved_array(particles, name), 0.5 * dt, rate, old.rates[name])


@njit(cache=True)
def _acceleration_timestep(h, a, factor):
    dt = np.inf
    n, dim = a.shape
    for i in range(n):
        a2 = 0.0
        for k in range(dim):
            a2 += a[i, k] * a[i, k]
        if a2 > 0.0:
            dt = min(dt, factor * np.sqrt(h[i] / np.sqrt(a2)))
    return dt


def acceleration_timestep(particles: Particles, acceleration: np.ndarray, factor: float) -> float:
    """:math:`C_a \\min_i \\sqrt{h_i/|a_i|}` over particles with a smoothing length."""
    if particles.smoothing_length is None:
        return np.inf
    return _acceleration_timestep(particles.smoothing_length, acceleration, factor)


@njit(cache=True)
def drift_block(x, v, v0, a0, start, end, now, nxt, tick):
    """Individual time steps: drift every particle from tick ``now`` to ``nxt`` with its
    half-step velocity ``v0 + (end - start) tick / 2 a0`` and set ``v`` to the predicted
    ``v0 + (nxt - start) tick a0``."""
    n, dim = x.shape
    dt = (nxt - now) * tick
    for i in range(n):
        half = 0.5 * tick * (end[i] - start[i])
        since = tick * (nxt - start[i])
        for k in range(dim):
            x[i, k] += dt * (v0[i, k] + half * a0[i, k])
            v[i, k] = v0[i, k] + since * a0[i, k]


@njit(cache=True)
def predict_block(y, y0, rate, start, nxt, tick):
    """Individual time steps: the predicted field ``y0 + (nxt - start) tick rate``."""
    for i in range(y.size):
        y[i] = y0[i] + tick * (nxt - start[i]) * rate[i]


@njit(cache=True)
def close_block(v, v0, new, old, active, start, end, tick):
    """Individual time steps: keep the old accelerations of the particles not due, and
    close the steps of those due: ``v = v0 + (end - start) tick / 2 (a0 + a1)`` (from the
    predicted v, add the difference of the kicks); ``v0`` becomes the new v."""
    n, dim = v.shape
    for i in range(n):
        if not active[i]:
            for k in range(dim):
                new[i, k] = old[i, k]
            continue
        half = 0.5 * tick * (end[i] - start[i])
        for k in range(dim):
            v[i, k] += half * (new[i, k] - old[i, k])
            v0[i, k] = v[i, k]


@njit(cache=True)
def close_block_field(y, y0, new, old, active, start, end, tick):
    """:func:`close_block` for an evolved scalar field and its rate."""
    for i in range(y.size):
        if not active[i]:
            new[i] = old[i]
            continue
        y[i] += 0.5 * tick * (end[i] - start[i]) * (new[i] - old[i])
        y0[i] = y[i]


def check_step_limit(dt: float, time) -> None:
    """Refuse a step limit that is NaN or not positive (the state has gone NaN, or a
    module gave a non-positive limit); +inf (nothing limits the step) is allowed.

    Raises
    ------
    RuntimeError
    """
    if np.isnan(dt) or dt <= 0:
        raise RuntimeError(
            f"time step is {dt!r} at t = {time}: the run is unstable (a time-step "
            "criterion gave NaN or a non-positive value; look for NaN in the particles)"
        )
