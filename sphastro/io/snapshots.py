"""HDF5 snapshots in SWIFT's layout, readable by swiftsimio.

A snapshot is one HDF5 file laid out as a SWIFT (Schaller et al. 2024, MNRAS 530, 2378)
snapshot of gas particles:

``Header``
    ``BoxSize``, ``NumPart_ThisFile``, ``NumPart_Total``, ``NumPart_Total_HighWord``,
    ``MassTable``, ``Time``, ``Redshift``, ``Scale-factor``, ``Dimension``,
    ``Flag_Entropy_ICs``, ``NumFilesPerSnapshot``, ``Code``, ``RunName``, ...
``Units``, ``InternalCodeUnits``
    The code units of mass, length, time, current and temperature in cgs.
``Cosmology``, ``Policy``, ``Code``, ``RuntimePars``
    Run metadata (``Cosmological run = 0``: sphastro runs are not cosmological).
``Parameters``
    The run parameters as strings, nested sections flattened as ``"Section:key"``.
``PartType0/``
    ``Coordinates``, ``Velocities``, ``Masses``, ``InternalEnergies``,
    ``SmoothingLengths``, ``ParticleIDs`` and the optional fields (``Densities``,
    ``Pressures``, ``Potentials``, ...), each in code units with SWIFT's unit attributes
    (``U_M exponent``, ..., ``Conversion factor to CGS (not including cosmological
    corrections)``, ``Description``, ...).
``Sphastro``
    What SWIFT's layout cannot say: the box's lower corner, size and periodicity per
    axis, and whether the unit system is dimensionless.

Arrays are written in code units as float64 (ids as given), so a write followed by
:func:`read_snapshot` is bit-for-bit. Positions, velocities and other vectors of 1D and
2D runs are padded with zeros to three columns, as SWIFT does, and ``Header/Dimension``
records the true dimension.

Notes
-----
*Open boxes.* SWIFT always has a box. On an open (non-periodic) axis ``BoxSize`` is the
particles' extent :math:`\\max x - \\min x` on that axis (1 where that is zero, e.g. one
particle), and on the padded axes of 1D and 2D runs it is 1. Coordinates are written as
they are, not shifted, so on open axes they lie in
:math:`[\\min x, \\min x + L]` rather than SWIFT's :math:`[0, L)`. The exact
:class:`~sphastro.Box` is kept in the ``Sphastro`` group.

*Dimensionless unit systems* (:meth:`~sphastro.UnitSystem.dimensionless`) are written
with cgs factors of 1, so swiftsimio reads them as cgs (cm, g, s); the ``Sphastro``
group marks them so that :func:`read_snapshot` returns plain numbers again.

*swiftsimio precision.* swiftsimio rounds each base unit to 5 significant figures in the
nearest of its own base units (``find_nearest_base_unit``: e.g. 1 Jupiter radius becomes
11.221 Earth radii). Its raw values are ours bit-for-bit, but its physical values are
off by up to a few times :math:`10^{-5}` per power of a base unit unless the code units
are round in its units (km, kg, yr, pc, Myr, ...). :func:`read_snapshot` uses the exact
cgs factors.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import astropy.units as u
import h5py
import numpy as np
from astropy.table import QTable

from ..fields import CORE_FIELDS, Field, known_fields
from ..particles import Box, Particles
from ..units import UnitSystem
from .tables import atomic_path

__all__ = ["Snapshot", "snapshot_fields", "read_snapshot", "write_snapshot"]

#: SWIFT's number of particle types (``swift_type_count``): the length of the header's
#: per-type arrays. Only type 0 (gas) is written.
_N_TYPES = 7


#: The datasets every snapshot has, keyed by their column name in :attr:`Snapshot.table`.
_CORE = CORE_FIELDS


def snapshot_fields() -> dict[str, Field]:
    """The optional per-particle fields a snapshot can hold: every field a physics module
    declares (:attr:`~sphastro.physics.PhysicsModule.fields`), keyed by name. A field
    must be declared to be written, because its unit exponents come from its physical
    type."""
    return known_fields()


#: Fields written by default, when present in ``particles.fields``.
_DEFAULT_FIELDS = ("density", "pressure", "potential", "material_id")


def _by_swift_name() -> dict:
    return {f.swift_name: (name, f) for name, f in {**_CORE, **snapshot_fields()}.items()}


_REQUIRED = ("Coordinates", "Velocities", "Masses", "InternalEnergies", "ParticleIDs")
_UNIT_NAMES = {
    "mass": "Unit mass in cgs (U_M)",
    "length": "Unit length in cgs (U_L)",
    "time": "Unit time in cgs (U_t)",
    "current": "Unit current in cgs (U_I)",
    "temperature": "Unit temperature in cgs (U_T)",
}
_SI = UnitSystem(u.m, u.kg, u.s)
#: The scale factor of every sphastro snapshot (not cosmological).
_SCALE_FACTOR = 1.0


def _s(text: str) -> np.bytes_:
    """A fixed-length string attribute, as SWIFT writes them (swiftsimio decodes bytes)."""
    return np.bytes_(str(text).encode("utf-8"))


def _exponents(physical: str) -> dict[str, float]:
    """Powers of mass, length and time of a physical type (SWIFT's ``U_* exponent``)."""
    dec = _SI.unit_of(physical).decompose()
    powers = dict(zip((b.name for b in dec.bases), dec.powers, strict=True))
    return {
        "M": float(powers.get("kg", 0)),
        "L": float(powers.get("m", 0)),
        "t": float(powers.get("s", 0)),
    }


def _cgs_expression(exps: dict[str, float], a_exponent: float) -> str:
    """SWIFT's ``Expression for physical CGS units`` (as ``units_general_cgs_conversion_
    string`` writes it), e.g. ``"a^-3  U_M U_L^-3  [ g cm^-3 ]"``."""
    order = (("M", "U_M", "g"), ("L", "U_L", "cm"), ("t", "U_t", "s"))
    if all(exps[k] == 0 for k, _, _ in order):
        return "[ - ] "

    def power(symbol: str, p: float) -> str:
        if p == 1:
            return f"{symbol} "
        if p == int(p):
            return f"{symbol}^{int(p)} "
        return f"{symbol}^{p:7.4f} "

    a = " " if a_exponent == 0 else power("a", a_exponent)
    internal = "".join(power(s, exps[k]) for k, s, _ in order if exps[k] != 0)
    cgs = "".join(power(s, exps[k]) for k, _, s in order if exps[k] != 0)
    return f"{a} {internal} [ {cgs}]"


def _dataset_attributes(spec: Field, factors: dict[str, float]) -> dict:
    """The unit and description attributes SWIFT writes on each particle dataset."""
    exps = _exponents(spec.physical_type)
    cgs = 1.0
    for key, base in (("M", "mass"), ("L", "length"), ("t", "time")):
        if exps[key] != 0:
            cgs *= factors[base] ** exps[key]
    return {
        "U_M exponent": np.array([exps["M"]], dtype=np.float32),
        "U_L exponent": np.array([exps["L"]], dtype=np.float32),
        "U_t exponent": np.array([exps["t"]], dtype=np.float32),
        "U_I exponent": np.array([0.0], dtype=np.float32),
        "U_T exponent": np.array([0.0], dtype=np.float32),
        # As SWIFT: comoving values with a-factors, no h-factors. Here a = 1, so the
        # comoving and physical values are the same numbers.
        "h-scale exponent": np.array([0.0], dtype=np.float32),
        "a-scale exponent": np.array([spec.a_exponent], dtype=np.float32),
        "Value stored as physical": np.array([0], dtype=np.int32),
        "Property can be converted to comoving": np.array([1], dtype=np.int32),
        "Expression for physical CGS units": _s(_cgs_expression(exps, spec.a_exponent)),
        "Conversion factor to CGS (not including cosmological corrections)": np.array([cgs]),
        "Conversion factor to physical CGS (including cosmological corrections)": np.array(
            [cgs * _SCALE_FACTOR**spec.a_exponent]
        ),
        "Description": _s(spec.description),
        "Lossy compression filter": _s("None"),
        "Is Compressed": np.False_,
    }


def _flatten(params: Mapping, prefix: str = "") -> dict[str, str]:
    """Nested parameters as SWIFT's flat ``"Section:key"`` strings."""
    out = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{name}:"))
        else:
            out[name] = value if isinstance(value, str) else _text_of(value)
    return out


def _text_of(value) -> str:
    """A parameter as SWIFT-style text: Quantities with their units (``20.0 h``)."""
    if isinstance(value, u.Quantity):
        return value.to_string()
    if isinstance(value, (list, tuple)) and any(isinstance(v, u.Quantity) for v in value):
        return "[" + ", ".join(_text_of(v) for v in value) + "]"
    return repr(_plain(value))


def _plain(value):
    """numpy scalars and arrays as Python numbers and lists (for a readable repr)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def _pad3(arr: np.ndarray) -> np.ndarray:
    """(N, d) as (N, 3), zero-padded, as SWIFT stores vectors of 1D and 2D runs."""
    if arr.ndim == 1 or arr.shape[1] == 3:
        return arr
    out = np.zeros((arr.shape[0], 3), dtype=arr.dtype)
    out[:, : arr.shape[1]] = arr
    return out


def _extra_fields(particles: Particles, fields: Mapping | None) -> dict[str, np.ndarray]:
    """The optional fields to write, validated (known name, one value per particle)."""
    if fields is None:
        fields = {k: particles.fields[k] for k in _DEFAULT_FIELDS if k in particles.fields}
    out = {}
    known = snapshot_fields()
    for name, values in fields.items():
        if name not in known:
            raise ValueError(
                f"field {name!r}: unknown snapshot field, so its units are unknown; known "
                f"fields are {sorted(known)} (a physics module declares its fields, with "
                "their physical types, in its `fields` attribute)"
            )
        arr = np.asarray(values)
        if arr.shape not in ((particles.n,), (particles.n, particles.dim)):
            raise ValueError(
                f"field {name!r}: expected shape ({particles.n},) or "
                f"({particles.n}, {particles.dim}), got {arr.shape}"
            )
        out[name] = arr
    return out


def _box_size(box: Box, x: np.ndarray) -> np.ndarray:
    """SWIFT's BoxSize: the box on periodic axes, the particles' extent on open axes (1
    where that is zero) and 1 on the axes a 1D or 2D run does not have."""
    size = np.ones(3)
    for k in range(box.dim):
        if box.periodic[k]:
            size[k] = box.size[k]
        else:
            extent = float(x[:, k].max() - x[:, k].min())
            size[k] = extent if extent > 0 else 1.0
    return size


def _write_particles(group: h5py.Group, columns: dict, factors: dict[str, float]) -> None:
    """Write each ``(spec, values)`` of ``columns`` as a dataset with SWIFT's attributes."""
    for spec, values in columns.values():
        dset = group.create_dataset(spec.swift_name, data=_pad3(values))
        for key, value in _dataset_attributes(spec, factors).items():
            dset.attrs[key] = value


def write_snapshot(
    path: str | os.PathLike,
    particles: Particles,
    units: UnitSystem,
    *,
    time: float = 0.0,
    box: Box | None = None,
    parameters: Mapping | None = None,
    fields: Mapping[str, np.ndarray] | None = None,
    overwrite: bool = True,
) -> Path:
    """Write ``particles`` to an HDF5 snapshot in SWIFT's layout, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write (conventionally ``*.hdf5``). It appears only once complete: the
        data go to a temporary file beside it, renamed onto ``path`` at the end, so an
        error or crash mid-write leaves any earlier file at ``path`` intact.
    particles : Particles
        The particles, in the code units of ``units``.
    units : UnitSystem
        The code units; written to ``Units`` and ``InternalCodeUnits`` in cgs (factors
        of 1 for a dimensionless unit system).
    time : float, optional
        The simulation time in code units.
    box : Box, optional
        The domain; an open box (:meth:`Box.open`) if omitted. On open axes ``BoxSize``
        is the particles' extent (see the module notes).
    parameters : mapping, optional
        Run parameters, written as strings to ``Parameters``; nested mappings are
        flattened to ``"Section:key"`` as in SWIFT. Non-string values are written as
        their ``repr``.
    fields : mapping of str to array, optional
        Optional per-particle fields (code units, shape ``(N,)`` or ``(N, d)``) to write
        besides the core datasets, keyed by names in :func:`snapshot_fields`. By default,
        whichever of ``density``, ``pressure`` and ``potential`` ``particles.fields``
        holds.
    overwrite : bool, optional
        If False, refuse to replace an existing file.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    FileExistsError
        If ``overwrite`` is False and ``path`` exists.
    ValueError
        If a field is not in :func:`snapshot_fields` (its units would be unknown), has
        the wrong shape, or the box's dimension differs from the particles'.

    Examples
    --------
    >>> import astropy.units as u
    >>> units = UnitSystem(1 * u.R_jup, 1 * u.M_jup)
    >>> write_snapshot("snap_0000.hdf5", particles, units, time=0.0)  # doctest: +SKIP
    >>> swiftsimio.load("snap_0000.hdf5").gas.densities  # doctest: +SKIP
    """
    path = Path(path)
    if not isinstance(particles, Particles):
        raise TypeError(f"particles: expected a Particles, got {type(particles).__name__}")
    if not isinstance(units, UnitSystem):
        raise TypeError(f"units: expected a UnitSystem, got {type(units).__name__}")
    time = float(time)
    if not np.isfinite(time):
        raise ValueError(f"time: expected a finite float, got {time}")
    box = Box.open(particles.dim) if box is None else box
    if box.dim != particles.dim:
        raise ValueError(f"box: {box.dim}D box for {particles.dim}D particles")
    extra = _extra_fields(particles, fields)
    known = snapshot_fields()
    params = _flatten(parameters or {})
    if not overwrite and path.exists():
        raise FileExistsError(f"{path}: snapshot exists and overwrite=False")

    columns = {
        "position": (_CORE["position"], particles.positions),
        "velocity": (_CORE["velocity"], particles.velocities),
        "mass": (_CORE["mass"], particles.masses),
        "internal_energy": (_CORE["internal_energy"], particles.internal_energy),
        "id": (_CORE["id"], particles.ids),
    }
    if particles.smoothing_length is not None:
        columns["smoothing_length"] = (_CORE["smoothing_length"], particles.smoothing_length)
    columns.update({name: (known[name], values) for name, values in extra.items()})

    factors = units.cgs_factors()
    n = particles.n
    per_type = np.zeros(_N_TYPES, dtype=np.int64)
    per_type[0] = n
    run_name = params.get("MetaData:run_name", params.get("run_name", path.stem))
    from .. import __version__

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        header = f.create_group("Header")
        header_attrs = {
            "BoxSize": _box_size(box, particles.positions),
            "NumPart_ThisFile": per_type,
            "NumPart_Total": (per_type & 0xFFFFFFFF).astype(np.uint32),
            "NumPart_Total_HighWord": (per_type >> 32).astype(np.uint32),
            "TotalNumberOfParticles": per_type,
            "CanHaveTypes": (per_type > 0).astype(np.int32),
            "MassTable": np.zeros(_N_TYPES),
            "Flag_Entropy_ICs": np.zeros(_N_TYPES, dtype=np.uint32),
            "NumFilesPerSnapshot": np.array([1], dtype=np.int32),
            "ThisFile": np.array([0], dtype=np.int32),
            "Time": np.array([time]),
            "Redshift": np.array([0.0]),
            "Scale-factor": np.array([_SCALE_FACTOR]),
            "Dimension": np.array([particles.dim], dtype=np.int32),
            "Code": _s("sphastro"),
            "RunName": _s(run_name),
            "OutputType": _s("FullVolume"),
            "SelectOutput": _s("Default"),
            "SnapshotDate": _s(datetime.now(timezone.utc).strftime("%H:%M:%S %Y-%m-%d %Z")),
            "Virtual": np.array([0], dtype=np.int32),
        }
        for key, value in header_attrs.items():
            header.attrs[key] = value

        for group_name in ("Units", "InternalCodeUnits"):
            group = f.create_group(group_name)
            for base, attr in _UNIT_NAMES.items():
                group.attrs[attr] = np.array([factors.get(base, 1.0)])

        f.create_group("Cosmology").attrs["Cosmological run"] = np.array([0], dtype=np.int32)
        f.create_group("Policy").attrs["cosmological integration"] = np.array([0], dtype=np.int32)
        code = f.create_group("Code")
        for key, value in {
            "Code": "sphastro",
            "Code Version": __version__,
            "Git Branch": "unknown",
            "Git Revision": "unknown",
            "Git Date": "unknown",
        }.items():
            code.attrs[key] = _s(value)
        f.create_group("RuntimePars").attrs["PeriodicBoundariesOn"] = np.array(
            [int(bool(np.all(box.periodic)))], dtype=np.int32
        )
        group = f.create_group("Parameters")
        for key, value in params.items():
            group.attrs[key] = _s(value)

        ours = f.create_group("Sphastro")
        ours.attrs["Box lower corner"] = np.asarray(box.lo, dtype=np.float64)
        ours.attrs["Box size"] = np.asarray(box.size, dtype=np.float64)
        ours.attrs["Periodic"] = np.asarray(box.periodic, dtype=np.int32)
        ours.attrs["Dimensionless units"] = np.array([int(units.is_dimensionless)])

        _write_particles(f.create_group("PartType0"), columns, factors)
    return path


@dataclass
class Snapshot:
    """A snapshot read by :func:`read_snapshot`.

    Attributes
    ----------
    table : astropy.table.QTable
        One row per particle: ``position``, ``velocity`` (shape ``(N, dim)``), ``mass``,
        ``internal_energy``, ``smoothing_length`` (if written; SWIFT's converted to
        sphastro's convention, support :math:`\\kappa h`), ``id`` (integers) and the
        optional fields (``density``, ``pressure``, ...), as Quantities in the code units
        (plain columns for a dimensionless unit system). Datasets that sphastro does not
        know get their snake_case SWIFT name (``SpeciesFractions`` ->
        ``species_fractions``) and units from their exponents.
    time : astropy.units.Quantity or float
        The simulation time (a float for a dimensionless unit system).
    units : UnitSystem
        The code units, rebuilt from the ``Units`` group.
    box : Box
        The domain (code units).
    parameters : dict of str to str
        The run parameters as stored: flat ``"Section:key"`` names, string values.
    dim : int
        The number of dimensions (``Header/Dimension``).
    path : pathlib.Path
        The file read.
    """

    table: QTable
    time: u.Quantity | float
    units: UnitSystem
    box: Box
    parameters: dict[str, str] = field(default_factory=dict)
    dim: int = 3
    path: Path | None = None

    def _code(self, name: str) -> np.ndarray:
        """Column ``name`` as a plain array in code units."""
        col = self.table[name]
        if isinstance(col, u.Quantity):
            return col.to_value(self.units.unit_of(col.unit))
        return np.asarray(col)

    def to_particles(self) -> Particles:
        """The snapshot as :class:`~sphastro.Particles` in its code units.

        Positions and velocities have ``dim`` columns; ``smoothing_length`` and the
        optional fields (in :attr:`Particles.fields <sphastro.Particles>`) are restored.
        """
        core = set(_CORE)
        return Particles(
            positions=self._code("position"),
            velocities=self._code("velocity"),
            masses=self._code("mass"),
            internal_energy=self._code("internal_energy"),
            smoothing_length=(
                self._code("smoothing_length")
                if "smoothing_length" in self.table.colnames
                else None
            ),
            ids=np.asarray(self.table["id"]),
            fields={k: self._code(k) for k in self.table.colnames if k not in core},
        )


def _snake_case(name: str) -> str:
    """swiftsimio's name for a dataset: ``SpeciesFractions`` -> ``species_fractions``."""
    return re.sub("([a-z0-9])([A-Z])", r"\1_\2", name).lower()


def _attr(attrs, key: str, what: str):
    """An attribute's first value (SWIFT stores scalars as length-1 arrays)."""
    if key not in attrs:
        raise KeyError(f"attribute {what}/{key}")
    value = attrs[key]
    return np.ravel(value)[0] if isinstance(value, np.ndarray) else value


def _text(value) -> str:
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def _read_units(f: h5py.File) -> UnitSystem:
    if "Sphastro" in f and int(_attr(f["Sphastro"].attrs, "Dimensionless units", "Sphastro")):
        return UnitSystem.dimensionless()
    attrs = f["Units"].attrs
    return UnitSystem(
        length=_named(float(_attr(attrs, _UNIT_NAMES["length"], "Units")), u.cm),
        mass=_named(float(_attr(attrs, _UNIT_NAMES["mass"], "Units")), u.g),
        time=_named(float(_attr(attrs, _UNIT_NAMES["time"], "Units")), u.s),
    )


#: Named units that code units are often made of; a snapshot whose cgs factor is one of
#: them (to 1e-12) gets it back, so that tables show R_jup rather than 7.1492e9 cm.
_NAMED_UNITS = {
    "cm": (u.R_jup, u.R_earth, u.R_sun, u.au, u.pc, u.kpc, u.km, u.m, u.cm),
    "g": (u.M_jup, u.M_earth, u.M_sun, u.kg, u.g),
    "s": (u.s, u.h, u.yr, u.Myr, u.Gyr),
}


def _named(factor: float, cgs: u.UnitBase):
    """A code unit of ``factor`` times ``cgs``: a named unit where it is one."""
    for unit in _NAMED_UNITS[cgs.to_string()]:
        if math.isclose(unit.to(cgs), factor, rel_tol=1e-12):
            return unit
    return factor * cgs


def _read_box(f: h5py.File, dim: int) -> Box:
    if "Sphastro" in f:
        attrs = f["Sphastro"].attrs
        for key in ("Box lower corner", "Box size", "Periodic"):
            if key not in attrs:
                raise KeyError(f"attribute Sphastro/{key}")
        box = Box(
            np.array(attrs["Box lower corner"], dtype=np.float64).ravel(),
            np.array(attrs["Box size"], dtype=np.float64).ravel(),
            np.array(attrs["Periodic"], dtype=bool).ravel(),
        )
        if not box.lo.size == box.size.size == box.periodic.size == dim:
            raise ValueError(f"the Sphastro box is not {dim}-dimensional")
        return box
    # A SWIFT snapshot: the box starts at 0; periodic on all axes or none.
    size = np.array(f["Header"].attrs["BoxSize"], dtype=np.float64).ravel()
    size = np.broadcast_to(size, (3,))[:dim].copy()
    periodic = False
    if "RuntimePars" in f and "PeriodicBoundariesOn" in f["RuntimePars"].attrs:
        periodic = bool(_attr(f["RuntimePars"].attrs, "PeriodicBoundariesOn", "RuntimePars"))
    return Box(np.zeros(dim), size, np.full(dim, periodic))


def _unit_from_exponents(attrs) -> u.UnitBase | None:
    """The SI unit of a dataset from its ``U_* exponent`` attributes; None where they are
    missing or involve current or temperature, which code units cannot express."""
    keys = [f"U_{k} exponent" for k in ("M", "L", "t", "I", "T")]
    if any(k not in attrs for k in keys):
        return None
    m, l, t, i, temp = (float(np.ravel(attrs[k])[0]) for k in keys)
    if i != 0 or temp != 0:
        return None
    return u.kg**m * u.m**l * u.s**t


def _read_table(group: h5py.Group, units: UnitSystem, dim: int) -> QTable:
    table = QTable()
    for swift_name in _REQUIRED:
        if swift_name not in group:
            raise KeyError(f"dataset PartType0/{swift_name}")
    n = group["ParticleIDs"].shape[0]
    order = [k for k in _REQUIRED if k != "ParticleIDs"] + ["SmoothingLengths", "ParticleIDs"]
    order += sorted(k for k in group if k not in order)
    by_swift = _by_swift_name()
    for swift_name in order:
        if swift_name not in group:
            continue
        dset = group[swift_name]
        if not isinstance(dset, h5py.Dataset):
            continue
        values = dset[()]
        if not (np.issubdtype(values.dtype, np.number) or values.dtype == np.bool_):
            raise ValueError(
                f"dataset PartType0/{swift_name} holds {values.dtype} values, not numbers"
            )
        if values.shape[:1] != (n,):
            raise ValueError(
                f"dataset PartType0/{swift_name} has shape {values.shape}, expected {n} rows"
            )
        if values.ndim == 2 and values.shape[1] == 3:
            values = values[:, :dim]
        if swift_name in by_swift:
            name, spec = by_swift[swift_name]
            physical = spec.physical_type
        else:
            physical = _unit_from_exponents(dset.attrs)
            if physical is None:
                continue
            name = _snake_case(swift_name)
        if name == "id":
            table[name] = values
        else:
            table[name] = units.from_code(values, physical)
    return table


#: SWIFT's ``HydroScheme/Kernel function`` -> sphastro's kernel support kappa (in h).
_SWIFT_KERNELS = {"Cubic spline (M4)": 2.0, "Quintic spline (M6)": 3.0, "Wendland C2": 2.0,
                  "Wendland C4": 2.0, "Wendland C6": 2.0}  # fmt: skip


def _swift_smoothing_lengths(f: h5py.File, table: QTable) -> None:
    """A SWIFT snapshot's ``SmoothingLengths`` in sphastro's convention, in place.

    SWIFT's h is the kernel's standard width, its support ``kernel_gamma * h``
    (``HydroScheme/Kernel gamma``); sphastro's kernel has support ``kappa * h``, so
    ``h = kernel_gamma * h_SWIFT / kappa``. Files without SWIFT's ``HydroScheme`` group
    (sphastro's own) are left as they are; a SWIFT kernel sphastro does not have (the
    quartic spline) raises.
    """
    if "HydroScheme" not in f or "smoothing_length" not in table.colnames:
        return
    attrs = f["HydroScheme"].attrs
    if "Kernel gamma" not in attrs or "Kernel function" not in attrs:
        return
    name = _text(_attr(attrs, "Kernel function", "HydroScheme"))
    if name not in _SWIFT_KERNELS:
        raise ValueError(f"SWIFT kernel {name!r} has no sphastro counterpart "
                         f"(known: {sorted(_SWIFT_KERNELS)})")  # fmt: skip
    gamma = float(_attr(attrs, "Kernel gamma", "HydroScheme"))
    table["smoothing_length"] *= gamma / _SWIFT_KERNELS[name]


def read_snapshot(path: str | os.PathLike) -> Snapshot:
    """Read a snapshot written by :func:`write_snapshot` (or a one-file SWIFT snapshot's
    gas particles).

    Parameters
    ----------
    path : str or os.PathLike
        The HDF5 file.

    Returns
    -------
    Snapshot
        The particle table (Quantities in code units), time, units, box, parameters and
        dimension; :meth:`Snapshot.to_particles` gives the :class:`~sphastro.Particles`.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If ``path`` is not an HDF5 file, or lacks a group, attribute or dataset a
        snapshot needs (the message names the file and what is missing).
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such snapshot")
    if not path.is_file() or not h5py.is_hdf5(path):
        raise ValueError(f"{path}: not an HDF5 file (corrupt or not a snapshot)")
    try:
        with h5py.File(path, "r") as f:
            for group in ("Header", "Units", "PartType0"):
                if group not in f:
                    raise KeyError(f"group {group}")
            header = f["Header"].attrs
            dim = int(_attr(header, "Dimension", "Header")) if "Dimension" in header else 3
            if dim not in (1, 2, 3):
                raise ValueError(f"Header/Dimension is {dim}, expected 1, 2 or 3")
            units = _read_units(f)
            time = float(_attr(header, "Time", "Header"))
            table = _read_table(f["PartType0"], units, dim)
            _swift_smoothing_lengths(f, table)
            box = _read_box(f, dim)
            parameters = {}
            if "Parameters" in f:
                parameters = {k: _text(v) for k, v in f["Parameters"].attrs.items()}
    except KeyError as exc:
        raise ValueError(f"{path}: not a valid snapshot, missing {exc.args[0]}") from None
    except ValueError as exc:
        raise ValueError(f"{path}: not a valid snapshot, {exc}") from exc
    except OSError as exc:
        raise ValueError(f"{path}: corrupt snapshot ({exc})") from exc
    return Snapshot(
        table=table,
        time=units.from_code(time, "time"),
        units=units,
        box=box,
        parameters=parameters,
        dim=dim,
        path=path,
    )
