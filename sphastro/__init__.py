"""sphastro: Smoothed Particle Hydrodynamics with self-gravity for astronomy.

The public API: what the documentation documents.

- Scenes and runs: :class:`Scene`, :class:`Simulation`, the builders in :mod:`scenes`,
  the outputs in :mod:`outputs` (snapshots, diagnostics, maps, checkpoints) and the
  collision helpers :func:`run_collision` / :func:`resume_collision`.
- Physics modules: :class:`Hydrodynamics` (with :class:`ArtificialViscosity`),
  :class:`SelfGravity`, :class:`PointMasses`, :class:`Damping`, :class:`Viscosity`,
  :class:`HeatConduction`; equations of state :class:`IdealGas`, :class:`Polytrope`,
  :class:`Tillotson`.
- Units and data: :class:`UnitSystem`, :class:`Particles`, :class:`Box`, :mod:`io`
  (:func:`io.read_snapshot`, :func:`io.write_snapshot`), :mod:`gravity`.
"""

__version__ = "0.2.0"

from ._cache import warn_if_cold_cache  # noqa: E402

warn_if_cold_cache()  # before the imports below compile their first kernels

from . import gravity, io, outputs, scenes  # noqa: E402
from .eos import IdealGas, Polytrope, Tillotson  # noqa: E402
from .io import read_snapshot, write_snapshot  # noqa: E402
from .parameters import Parameter  # noqa: E402
from .particles import Box, Particles  # noqa: E402
from .physics import (  # noqa: E402
    ArtificialViscosity,
    Damping,
    HeatConduction,
    Hydrodynamics,
    PhysicsModule,
    PointMasses,
    SelfGravity,
    Viscosity,
)
from .runs import resume_collision, run_collision  # noqa: E402
from .simulation import Scene, Simulation  # noqa: E402
from .units import UnitSystem  # noqa: E402

__all__ = [
    "UnitSystem",
    "Particles",
    "Box",
    "IdealGas",
    "Polytrope",
    "Tillotson",
    "Parameter",
    "PhysicsModule",
    "Hydrodynamics",
    "ArtificialViscosity",
    "Damping",
    "PointMasses",
    "SelfGravity",
    "Viscosity",
    "HeatConduction",
    "Scene",
    "Simulation",
    "run_collision",
    "resume_collision",
    "read_snapshot",
    "write_snapshot",
    "scenes",
    "outputs",
    "io",
    "gravity",
]
