"""Per-particle fields: their names, SWIFT dataset names and physical types, in one place.

The particles' own quantities (positions, velocities, ...) are listed in
:data:`CORE_FIELDS`. Every other field is declared by the physics module that owns it
(:attr:`~sphastro.physics.PhysicsModule.fields`); declaring a field there is all it
takes for it to reach snapshots (:mod:`sphastro.io.snapshots`), tables
(:meth:`~sphastro.Particles.to_table`) and SWIFT exports, without editing ``io/``.
:func:`known_fields` collects both.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Field", "CORE_FIELDS", "known_fields", "register_fields"]

#: The adiabatic index in SWIFT's a-scale exponents of internal energy, pressure and sound
#: speed (SWIFT's default, 5/3). sphastro runs are not cosmological (a = 1), so these
#: exponents never change a value; they are written so that swiftsimio treats the data
#: as SWIFT's comoving data (it refuses to combine physical coordinates with its
#: comoving box size).
SWIFT_GAMMA = 5.0 / 3.0


@dataclass(frozen=True)
class Field:
    """How one per-particle quantity is named and written.

    Attributes
    ----------
    name : str
        Its name in :attr:`Particles.fields <sphastro.Particles>` and table columns.
    swift_name : str
        SWIFT's dataset name in ``PartType0`` (``Densities``).
    physical_type : str
        A name of :data:`sphastro.units.PHYSICAL_TYPES`.
    description : str
        SWIFT's ``Description`` attribute.
    a_exponent : float
        SWIFT's ``a-scale exponent`` (physical value = comoving value * a^exponent).
    """

    name: str
    swift_name: str
    physical_type: str
    description: str
    a_exponent: float = 0.0


#: The datasets every snapshot has (``SmoothingLengths`` only when the particles have
#: smoothing lengths), keyed by their column name in :attr:`Snapshot.table`.
CORE_FIELDS: dict[str, Field] = {
    f.name: f
    for f in (
        Field("position", "Coordinates", "length", "Co-moving positions of the particles", 1.0),
        Field("velocity", "Velocities", "velocity", "Peculiar velocities of the particles"),
        Field("mass", "Masses", "mass", "Masses of the particles"),
        Field(
            "internal_energy",
            "InternalEnergies",
            "specific energy",
            "Co-moving thermal energies per unit mass of the particles",
            -3.0 * (SWIFT_GAMMA - 1.0),
        ),
        Field(
            "smoothing_length",
            "SmoothingLengths",
            "length",
            "Co-moving smoothing lengths h of the particles (sphastro convention: the "
            "kernel vanishes beyond kappa h, kappa = 2 for the cubic spline and the "
            "Wendland kernels)",
            1.0,
        ),
        Field("id", "ParticleIDs", "dimensionless", "Unique IDs of the particles"),
    )
}

#: Fields that are not any module's but the integrator's.
_LOOP_FIELDS = (
    Field("acceleration", "Accelerations", "acceleration", "Accelerations of the particles", 1.0),
)

_REGISTRY: dict[str, Field] = {f.name: f for f in _LOOP_FIELDS}


def register_fields(fields, owner: str) -> None:
    """Add a module's declared fields to the registry (called for every module class).

    A field name declared twice must mean the same dataset and physical type (the
    potential of :class:`~sphastro.SelfGravity` and :class:`~sphastro.PointMasses`).
    """
    for f in fields:
        old = _REGISTRY.get(f.name)
        if old is not None and (old.swift_name, old.physical_type) != (
            f.swift_name,
            f.physical_type,
        ):
            raise ValueError(
                f"{owner}: field {f.name!r} is declared as {f.swift_name} "
                f"({f.physical_type}), but already as {old.swift_name} ({old.physical_type})"
            )
        if f.name in CORE_FIELDS:
            raise ValueError(f"{owner}: field {f.name!r} is one of the particles' own")
        _REGISTRY[f.name] = f


def known_fields() -> dict[str, Field]:
    """Every optional field any module declares (after importing the physics modules)."""
    from . import physics  # noqa: F401  (the built-in modules register their fields)

    return dict(_REGISTRY)
