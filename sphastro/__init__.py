"""sphastro: Smoothed Particle Hydrodynamics with self-gravity for astronomy."""

from . import gravity, scenes
from .eos import IdealGas, Polytrope
from .particles import Box, Particles
from .physics import (
    ArtificialViscosity,
    Damping,
    HeatConduction,
    Hydrodynamics,
    PhysicsModule,
    PointMasses,
    SelfGravity,
    Viscosity,
)
from .simulation import Scene, Simulation
from .units import UnitSystem

__version__ = "0.1.0"

__all__ = [
    "UnitSystem",
    "Particles",
    "Box",
    "IdealGas",
    "Polytrope",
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
    "scenes",
    "gravity",
]
