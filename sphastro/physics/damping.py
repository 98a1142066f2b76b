"""Velocity damping, the relaxation tool for initial conditions."""

from __future__ import annotations

import numpy as np

from .base import Context, Derivatives, PhysicsModule


class Damping(PhysicsModule):
    r"""A drag force that removes kinetic energy on a time scale :math:`\tau`:

    .. math::

        \frac{d\mathbf{v}_i}{dt} \mathrel{+}= -\frac{\mathbf{v}_i}{\tau}.

    On its own it makes velocities decay as :math:`e^{-t/\tau}`. Used to relax particle
    distributions into equilibrium before a run.

    Parameters
    ----------
    timescale : float
        :math:`\tau` in code units (> 0); scenes convert a time Quantity once.
    """

    name = "damping"

    def __init__(self, timescale: float):
        if not np.isfinite(timescale) or timescale <= 0:
            raise ValueError(f"timescale: must be a positive finite time, got {timescale!r}")
        self.timescale = float(timescale)

    def compute(self, particles, derivs: Derivatives, ctx: Context) -> None:
        derivs.acceleration -= particles.velocities / self.timescale

    def timestep(self, particles, derivs, ctx) -> float:
        # The explicit drag is stable and accurate for dt well below tau.
        return 0.1 * self.timescale

    def parameters(self) -> dict:
        return {"timescale": self.timescale}
