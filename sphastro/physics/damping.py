"""Velocity damping, the relaxation tool for initial conditions."""

from __future__ import annotations

from ..parameters import REQUIRED, Parameter
from .base import Context, Derivatives, PhysicsModule


class Damping(PhysicsModule):
    r"""A drag force that removes kinetic energy on a time scale :math:`\tau`:

    .. math::

        \frac{d\mathbf{v}_i}{dt} \mathrel{+}= -\frac{\mathbf{v}_i}{\tau}.

    On its own it makes velocities decay as :math:`e^{-t/\tau}`. Used to relax particle
    distributions into equilibrium before a run.

    Parameters
    ----------
    timescale : Quantity
        :math:`\tau`, a time (a plain number only in a dimensionless scene).
    """

    name = "damping"
    reorderable = True  # (no per-particle state)
    PARAMETERS = (
        Parameter("timescale", "time", REQUIRED, "the damping time tau", minimum=0, strict=True),
    )

    def __init__(self, timescale):
        self._set_parameters(timescale=timescale)

    def compute(self, particles, derivs: Derivatives, ctx: Context) -> None:
        derivs.acceleration -= particles.velocities / self.timescale

    def timestep(self, particles, derivs, ctx) -> float:
        # The explicit drag is stable and accurate for dt well below tau.
        return 0.1 * self.timescale
