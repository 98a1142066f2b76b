"""Physics modules: each one effect, evaluated only when a scene lists it."""

from .base import Context, Derivatives, PhysicsModule
from .damping import Damping
from .hydro import ArtificialViscosity, Hydrodynamics
from .navier_stokes import HeatConduction, Viscosity
from .point_masses import PointMasses
from .self_gravity import SelfGravity

__all__ = [
    "PhysicsModule",
    "Derivatives",
    "Context",
    "Hydrodynamics",
    "ArtificialViscosity",
    "Damping",
    "PointMasses",
    "SelfGravity",
    "Viscosity",
    "HeatConduction",
]
