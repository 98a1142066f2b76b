"""Point masses under their mutual Newtonian gravity (no hydrodynamics)."""

from __future__ import annotations

import numpy as np

from ..core import gravity as core
from ..core import softening as soft
from ..gravity import check_finite_gravity
from ..parameters import Parameter
from .base import Context, Derivatives, PhysicsModule
from .self_gravity import GRAVITATIONAL_CONSTANT, POTENTIAL_FIELD

_TABLES = (soft.MASS_TABLE, soft.PHI_TABLE, soft.DMASS_TABLE, soft.CENTRAL)


class PointMasses(PhysicsModule):
    r"""Mutual gravity of point masses by direct summation (Plummer-softened if asked):

    .. math::

        \frac{d\mathbf{v}_i}{dt} = -G \sum_{j\ne i}
            \frac{m_j (\mathbf{x}_i - \mathbf{x}_j)}{(r_{ij}^2 + \epsilon^2)^{3/2}} .

    A scene of point masses needs no neighbour search, density or equation of state, and
    runs none: this module is all it evaluates.

    Parameters
    ----------
    G : Quantity, optional
        The gravitational constant; by default the scene's (``UnitSystem.G``).
    softening : Quantity
        Plummer softening length; 0 for Newtonian point masses.
    timestep : Quantity, optional
        A fixed step, for symplectic runs and convergence studies. Otherwise the step
        is ``eta`` times the shortest two-body time scale,
        :math:`\min_{i<j} \sqrt{(r_{ij}^2 + \epsilon^2)^{3/2} / (G (m_i + m_j))}`.
    eta : float
        Accuracy parameter of the adaptive step.

    Dimensional values are Quantities; plain numbers only in a dimensionless scene.
    """

    name = "point_masses"
    reorderable = True
    per_particle = ("_eps", "_acc", "_pot")
    provides = ("potential", "gravity")
    fields = (POTENTIAL_FIELD,)
    PARAMETERS = (
        GRAVITATIONAL_CONSTANT,
        Parameter("softening", "length", 0.0, "Plummer softening length", minimum=0),
        Parameter(
            "timestep",
            "time",
            None,
            "a fixed time step (default: adaptive)",
            minimum=0,
            strict=True,
            attribute="fixed_timestep",
        ),  # fmt: skip
        Parameter("eta", None, 0.01, "accuracy of the adaptive step", minimum=0, strict=True),
    )

    def __init__(self, G=None, softening=0.0, timestep=None, eta: float = 0.01):
        self._set_parameters(G=G, softening=softening, timestep=timestep, eta=eta)

    def bind(self, units) -> None:
        super().bind(units)
        if self.G is None:
            self.G = units.G

    def setup(self, particles, ctx: Context) -> None:
        if particles.dim != 3:
            raise ValueError("positions: point masses need three dimensions")
        self._eps = np.full(particles.n, self.softening)
        self._targets = np.arange(particles.n)
        self._acc = np.zeros((particles.n, 3))
        self._pot = np.zeros(particles.n)

    def compute(self, particles, derivs: Derivatives, ctx: Context) -> None:
        try:
            core.direct_serial(
                particles.positions, particles.masses, self._eps, soft.PLUMMER, 0.0,
                *_TABLES, self.G, self._targets, self._acc, self._pot,
            )  # fmt: skip
        except ZeroDivisionError:  # coincident bodies without softening
            self._acc[:] = np.inf
        check_finite_gravity(particles.positions, self._eps, self._acc, self._pot, self.name,
                             particles.ids)  # fmt: skip
        derivs.acceleration += self._acc

    def potential_energy(self, particles, ctx: Context) -> float:
        """:math:`\\frac12 \\sum_i m_i \\phi_i` at the last evaluation."""
        return float(0.5 * np.sum(particles.masses * self._pot))

    def timestep(self, particles, derivs, ctx) -> float:
        if self.fixed_timestep is not None:
            return self.fixed_timestep
        x, m = particles.positions, particles.masses
        d = x[:, None, :] - x[None, :, :]
        s2 = (d**2).sum(-1) + self.softening**2
        mm = m[:, None] + m[None, :]
        iu = np.triu_indices(len(m), 1)
        return float(self.eta * np.sqrt(np.min(s2[iu] ** 1.5 / (self.G * mm[iu]))))

    def output_fields(self, particles) -> dict[str, np.ndarray]:
        return {"potential": self._pot}
