"""The contract between a physics module and the simulation loop.

The loop (:class:`sphastro.Simulation`) knows nothing of hydrodynamics or gravity: each
step it asks every module *in the scene* to add its accelerations and rates of change to
a :class:`Derivatives`, and to state its time-step limit. A module that is not in the
scene is never constructed into the loop and never called.

A module states its contract in class attributes, and nothing finds it by name:

- :attr:`PhysicsModule.PARAMETERS`: its parameters, declared once
  (:class:`~sphastro.parameters.Parameter`);
- :attr:`PhysicsModule.provides` / :attr:`PhysicsModule.requires`: capabilities
  (:data:`CAPABILITIES`), checked when a :class:`~sphastro.Scene` is built (a module's
  requirement must be provided by a module listed before it);
- :attr:`PhysicsModule.fields`: the per-particle fields it writes to outputs
  (:class:`~sphastro.fields.Field`), which reach snapshots and tables without editing
  ``io/``;
- :meth:`PhysicsModule.state` / :meth:`PhysicsModule.load_state`: its internal state as
  arrays and numbers, for checkpoints.

Every concrete module class registers under its :attr:`~PhysicsModule.name` in
:data:`MODULES`, the one registry that YAML scene files, the command line and
checkpoints use.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..fields import Field, register_fields
from ..parameters import Parameter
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

    def reorder(self, order: np.ndarray) -> None:
        """Permute the rows as the particles were (:meth:`Particles.reorder
        <sphastro.particles.Particles.reorder>`)."""
        self.acceleration = np.ascontiguousarray(self.acceleration[order])
        for name in self.rates:
            self.rates[name] = self.rates[name][order]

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

    def provider(self, capability: str, before=None):
        """The last module (before ``before``, if given) that provides ``capability``,
        or None."""
        found = None
        for m in self.modules:
            if m is before:
                break
            if capability in m.provides:
                found = m
        return found


#: What modules can provide and require (:attr:`PhysicsModule.provides`):
CAPABILITIES = {
    "density": "SPH densities in particles.fields['density'] at each evaluation",
    "smoothing_length": "smoothing lengths solved with the density",
    "neighbour_lists": (
        "CSR neighbour lists (start, index) of the current positions, holding every pair "
        "closer than kappa max(h_i, h_j) (attribute kappa)"
    ),
    "potential": "the gravitational potential of each particle (specific energy)",
    "gravity": "a gravitational acceleration (gas may be in hydrostatic equilibrium)",
    "kernel": "an SPH kernel (attribute kid: its id in sphastro.core.kernels)",
}

#: Module classes by :attr:`PhysicsModule.name` (filled as the classes are defined).
MODULES: dict[str, type] = {}


class PhysicsModule:
    """Base class of the physics modules.

    Subclasses set :attr:`name`, declare :attr:`PARAMETERS` (and call
    :meth:`_set_parameters` from ``__init__``), list in :attr:`evolves` the
    per-particle scalar fields whose time derivative they provide
    (``"internal_energy"`` is the particles' own; others live in
    ``particles.fields``), and implement :meth:`compute`.
    """

    name: str = "module"
    #: The declared parameters (see :mod:`sphastro.parameters`).
    PARAMETERS: tuple[Parameter, ...] = ()
    #: Capabilities this module provides to the modules after it (:data:`CAPABILITIES`).
    provides: tuple[str, ...] = ()
    #: Capabilities it needs from modules before it.
    requires: tuple[str, ...] = ()
    #: The per-particle fields it writes to outputs (values from :meth:`output_fields`).
    fields: tuple[Field, ...] = ()
    evolves: tuple[str, ...] = ()
    #: Whether :meth:`compute` honours ``ctx.active`` (fills only the rows of the
    #: particles due now, leaving the others as they were) and :meth:`timesteps` gives
    #: per-particle limits: then the module can run with individual time steps.
    individual_steps: bool = False
    #: Whether the module follows a re-sort of the particles during a run
    #: (:meth:`reorder`): a simulation re-sorts them only if every module does.
    reorderable: bool = False
    #: The attributes holding per-particle arrays (first axis: the particles) that the
    #: default :meth:`reorder` permutes.
    per_particle: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.name != "module" and "name" in cls.__dict__:
            for cap in (*cls.provides, *cls.requires):
                if cap not in CAPABILITIES:
                    raise ValueError(f"{cls.__name__}: unknown capability {cap!r}")
            register_fields(cls.fields, cls.__name__)
            # (A user's subclass never replaces a built-in module of the same name.)
            if cls.name not in MODULES or cls.__module__.startswith("sphastro."):
                MODULES[cls.name] = cls

    # -- parameters ----------------------------------------------------------------------
    def _set_parameters(self, **values) -> None:
        """Check the given values against :attr:`PARAMETERS` and keep them as given.

        Plain (dimensionless) values become attributes now; dimensional ones become
        code-unit attributes in :meth:`bind`, when the scene's unit system is known.
        """
        self._given = {}
        for p in self.PARAMETERS:
            value = p.check(values.pop(p.name, p.default), self.name)
            self._given[p.name] = value
            if not p.dimensional:
                setattr(self, p.store_as, value)
            elif not hasattr(self, p.store_as):
                setattr(self, p.store_as, None)  # (set by bind)
        if values:
            known = [p.name for p in self.PARAMETERS]
            raise TypeError(f"{self.name}: unknown parameter(s) {sorted(values)}; known: {known}")

    def bind(self, units: UnitSystem) -> None:
        """Convert the dimensional parameters to the code units of ``units`` (called by
        :class:`~sphastro.Scene`; raises before any work if a value does not fit)."""
        for p in self.PARAMETERS:
            if p.dimensional:
                setattr(self, p.store_as, p.to_code(self._given[p.name], units, self.name))
        self._units = units

    def config(self) -> dict:
        """The parameters as given (Quantities with their units): what rebuilds the
        module with :meth:`from_config`."""
        return dict(getattr(self, "_given", {}))

    @classmethod
    def from_config(cls, config: dict) -> PhysicsModule:
        """A module built from (parsed) parameter values, e.g. from a YAML file."""
        return cls(**config)

    @classmethod
    def parse_config(cls, raw: dict, owner: str = "") -> dict:
        """Parameter values from text (YAML or the command line) by their declarations;
        unknown names raise a :class:`KeyError` naming them."""
        params = {p.name: p for p in cls.PARAMETERS}
        out = {}
        for key, value in raw.items():
            if key not in params:
                raise KeyError(f"{owner or cls.name}: unknown parameter {key!r}; known: "
                               f"{sorted(params)}")  # fmt: skip
            out[key] = params[key].parse(value, owner or cls.name)
        return out

    # -- the loop ------------------------------------------------------------------------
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

    def timestep_limits(self, particles: Particles, derivs: Derivatives, ctx: Context):
        """The criteria behind :meth:`timesteps`, by name (``{name: array}``; their
        element-wise minimum is :meth:`timesteps`), or None for no limit. The simulation
        counts which criterion set each particle step
        (:attr:`Simulation.step_limits <sphastro.Simulation.step_limits>`). By default one
        criterion named after the module; a module with several may name each."""
        lim = self.timesteps(particles, derivs, ctx)
        return None if lim is None else {self.name: lim}

    def potential_energy(self, particles: Particles, ctx: Context) -> float:
        """This module's potential energy at the last evaluation (0 if it has none)."""
        return 0.0

    def parameters(self) -> dict:
        """The module's parameters, for run metadata (as given, with units)."""
        return self.config()

    def state(self) -> dict:
        """The module's internal state (arrays, numbers, strings, None) for a
        checkpoint: everything :meth:`load_state` needs, after :meth:`setup`, for the
        run to continue bit for bit."""
        return {}

    def load_state(self, state: dict) -> None:
        """Restore what :meth:`state` returned (called after :meth:`setup`)."""

    def output_fields(self, particles: Particles) -> dict[str, np.ndarray]:
        """Per-particle fields this module owns and writes to outputs."""
        return {}

    def reorder(self, order: np.ndarray, particles: Particles, ctx: Context) -> None:
        """Follow a permutation of the particles: ``particles`` (already permuted) now
        holds, in row ``k``, the particle that was in row ``order[k]``.

        Called by the simulation between steps, with every particle synchronised (its
        derivatives those of its current state); the module's state must afterwards be
        what it would be had the particles always been in the new order. The default
        permutes the arrays named in :attr:`per_particle`; a module with other
        per-particle state (indices of particles, such as neighbour lists) extends it.
        """
        n = order.size
        for name in self.per_particle:
            a = getattr(self, name, None)
            if isinstance(a, np.ndarray) and a.ndim and a.shape[0] == n:
                setattr(self, name, np.ascontiguousarray(a[order]))
