"""The contract between a physics module and the simulation loop.

The loop (:class:`sphastro.Simulation`) knows nothing of hydrodynamics or gravity: each
step it asks every module *in the scene* to add its accelerations and rates of change to
a :class:`Derivatives`, and to state its time-step limit. A module that is not in the
scene is never constructed into the loop and never called.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..particles import Box, Particles
from ..timers import Timers
from ..units import UnitSystem


@dataclass
class Derivatives:
    """What the modules add up: accelerations and the time derivatives of evolved fields."""

    acceleration: np.ndarray
    rates: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def zeros(cls, particles: Particles, evolved: tuple[str, ...]) -> Derivatives:
        return cls(
            np.zeros_like(particles.positions),
            {name: np.zeros(particles.n) for name in evolved},
        )

    def reset(self) -> None:
        self.acceleration[...] = 0.0
        for a in self.rates.values():
            a[...] = 0.0


@dataclass
class Context:
    """What a module may read besides the particles: box, units, time, timers, and the
    scene's modules in evaluation order (for a module that builds on another's results)."""

    box: Box
    units: UnitSystem
    timers: Timers
    time: float = 0.0
    dt_last: float = 0.0
    modules: list = field(default_factory=list)
    #: With individual time steps, the particles whose step ends now (a bool array):
    #: modules that support them compute these rows only. None: all particles.
    active: np.ndarray | None = None


class PhysicsModule:
    """Base class of the physics modules.

    Subclasses set :attr:`name`, list in :attr:`evolves` the per-particle scalar fields
    whose time derivative they provide (``"internal_energy"`` is the particles' own; others
    live in ``particles.fields``), and implement :meth:`compute`.
    """

    name: str = "module"
    evolves: tuple[str, ...] = ()
    #: Whether :meth:`compute` honours ``ctx.active`` (fills only the rows of the
    #: particles due now, leaving the others as they were) and :meth:`timesteps` gives
    #: per-particle limits: then the module can run with individual time steps.
    individual_steps: bool = False

    def setup(self, particles: Particles, ctx: Context) -> None:
        """Called once before the first evaluation (allocate fields, check inputs)."""

    def compute(self, particles: Particles, derivs: Derivatives, ctx: Context) -> None:
        """Add this module's accelerations and rates to ``derivs``."""
        raise NotImplementedError

    def timestep(self, particles: Particles, derivs: Derivatives, ctx: Context) -> float:
        """The largest stable time step this module allows (code units)."""
        return np.inf

    def timesteps(self, particles: Particles, derivs: Derivatives, ctx: Context):
        """Per-particle time-step limits (code units; an array), or None for no limit.
        Used with individual time steps; :meth:`timestep` is their minimum."""
        return None

    def potential_energy(self, particles: Particles, ctx: Context) -> float:
        """This module's potential energy at the last evaluation (0 if it has none)."""
        return 0.0

    def parameters(self) -> dict:
        """The module's parameters, for run metadata."""
        return {}

    def output_fields(self, particles: Particles) -> dict[str, np.ndarray]:
        """Per-particle fields this module owns and writes to outputs."""
        return {}
