"""Code units: the one place where astropy Quantities become float64 arrays and back.

A :class:`UnitSystem` fixes the code units of length, mass and time. Everything physical
that enters sphastro goes through :meth:`UnitSystem.to_code` (once, when a scene is built)
and everything that leaves goes through :meth:`UnitSystem.from_code` (once, when results
are read or written). The Numba core in :mod:`sphastro.core` sees plain floats only.

Dimensionless problems (a shock tube) use :meth:`UnitSystem.dimensionless`, which takes
plain floats (or dimensionless Quantities) and returns plain floats.
"""

from __future__ import annotations

import math

import astropy.constants as const
import astropy.units as u
import numpy as np

__all__ = ["UnitSystem", "check_finite", "check_positive", "PHYSICAL_TYPES", "EXAMPLES"]


def check_finite(values, name: str) -> np.ndarray:
    """Return ``values`` as a float64 array, raising ValueError naming ``name`` on NaN/inf."""
    arr = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(f"{name}: {bad} value(s) are NaN or infinite")
    return arr


def check_positive(values, name: str, *, allow_zero: bool = False) -> np.ndarray:
    """Return finite ``values`` as float64, raising ValueError naming ``name`` unless > 0."""
    arr = check_finite(values, name)
    bad = arr < 0 if allow_zero else arr <= 0
    if np.any(bad):
        what = "negative" if allow_zero else "zero or negative"
        first = arr[bad].ravel()[0]
        raise ValueError(f"{name}: {int(np.count_nonzero(bad))} value(s) are {what} (e.g. {first})")
    return arr


def _convert(q: u.Quantity, unit: u.UnitBase, name: str, expected: str):
    """``q.to_value(unit)``, re-raising a conversion error that names the argument."""
    try:
        return q.to_value(unit)
    except u.UnitConversionError as exc:
        raise u.UnitConversionError(f"{name}: expected {expected}, got unit {q.unit!r}") from exc


class UnitSystem:
    """Code units of length, mass and time.

    Parameters
    ----------
    length, mass : astropy.units.Quantity or astropy.units.Unit
        The code units of length and mass (e.g. ``1 * u.R_jup``, ``u.M_jup``).
    time : astropy.units.Quantity or astropy.units.Unit, optional
        The code unit of time. If omitted, it is chosen so that the gravitational constant
        is 1 in code units: :math:`t_0 = \\sqrt{L_0^3 / (G M_0)}`.

    Examples
    --------
    >>> import astropy.units as u
    >>> units = UnitSystem(length=u.R_jup, mass=u.M_jup)   # G = 1
    >>> round(units.G, 12)
    1.0
    """

    def __init__(self, length, mass, time=None):
        self._named = {
            "length": _named_unit(length),
            "mass": _named_unit(mass),
            "time": _named_unit(time),
        }
        self.length = self._base(length, "length", u.m)
        self.mass = self._base(mass, "mass", u.kg)
        if time is None:
            t = np.sqrt(self.length**3 / (const.G * self.mass)).to(u.s)
            self.time = u.Unit(t.value * u.s)
        else:
            self.time = self._base(time, "time", u.s)
        self._dimensionless = False

    @staticmethod
    def _base(value, name: str, si: u.Unit) -> u.Unit:
        q = u.Quantity(value) if not isinstance(value, u.UnitBase) else 1.0 * value
        v = _convert(q, si, name, f"a unit of {si.physical_type}")
        if np.size(v) != 1 or not float(v) > 0:
            raise ValueError(f"{name}: the code unit must be one positive scalar, got {q}")
        if not math.isfinite(float(v)):
            raise ValueError(f"{name}: the code unit must be finite, got {q}")
        return u.Unit(float(v) * si)

    @classmethod
    def dimensionless(cls) -> UnitSystem:
        """A unit system for dimensionless problems: plain floats in, plain floats out."""
        self = cls.__new__(cls)
        self.length = self.mass = self.time = u.dimensionless_unscaled
        self._dimensionless = True
        self._named = {}
        return self

    @property
    def is_dimensionless(self) -> bool:
        """True for :meth:`dimensionless` unit systems (plain floats in and out)."""
        return self._dimensionless

    @property
    def G(self) -> float:
        """The gravitational constant in code units."""
        if self._dimensionless:
            return 1.0
        return float((const.G * self.mass * self.time**2 / self.length**3).decompose())

    def unit_of(self, physical: str | u.UnitBase) -> u.UnitBase:
        """The code unit for a physical type name (``"velocity"``) or a unit to match."""
        if self._dimensionless:
            return u.dimensionless_unscaled
        if isinstance(physical, u.UnitBase):
            target = physical
        else:
            target = PHYSICAL_TYPES.get(physical)
            if target is None:
                raise ValueError(f"unknown physical type {physical!r}")
        # Express the target unit's dimensions in powers of code length, mass and time.
        dec = target.decompose()
        powers = dict(zip((b.name for b in dec.bases), dec.powers, strict=True))
        unit = u.dimensionless_unscaled
        for base, code in (("m", self.length), ("kg", self.mass), ("s", self.time)):
            p = powers.pop(base, 0)
            if p:
                unit = unit * code**p
        if powers:
            raise ValueError(f"{physical!r} has dimensions outside length, mass and time")
        return unit

    def to_code(self, value, physical: str, name: str) -> np.ndarray | float:
        """Convert ``value`` to a float64 value in code units, validating it.

        Parameters
        ----------
        value : astropy.units.Quantity, float or array_like
            A Quantity of the right physical type. Plain numbers are accepted only by a
            dimensionless unit system.
        physical : str
            The physical type expected, e.g. ``"length"``, ``"velocity"``,
            ``"specific energy"``.
        name : str
            The argument name, used in error messages.

        Raises
        ------
        astropy.units.UnitTypeError
            If ``value`` is a plain number where a Quantity is needed.
        astropy.units.UnitConversionError
            If ``value`` has the wrong physical type.
        ValueError
            If any value is NaN or infinite.
        """
        target = self.unit_of(physical)
        if isinstance(value, u.Quantity):
            out = _convert(value, target, name, f"a {physical} Quantity")
        elif self._dimensionless:
            out = value
        else:
            raise u.UnitTypeError(
                f"{name}: expected an astropy Quantity of {physical} "
                f"(e.g. {EXAMPLES.get(physical, 'with units')}), "
                f"got a plain {type(value).__name__}"
            )
        arr = check_finite(out, name)
        return float(arr) if arr.ndim == 0 else arr

    def from_code(self, value, physical: str) -> u.Quantity | np.ndarray | float:
        """Attach code units to a float value; returns plain numbers when dimensionless."""
        if self._dimensionless:
            return value
        return u.Quantity(value, self.unit_of(physical))

    def state(self) -> dict:
        """The unit system as plain values (for checkpoints): SI factors, exact, and the
        names of the units it was given in (for display)."""
        if self._dimensionless:
            return {"dimensionless": True}
        out = {
            "dimensionless": False,
            "length_m": float((1 * self.length).to_value(u.m)),
            "mass_kg": float((1 * self.mass).to_value(u.kg)),
            "time_s": float((1 * self.time).to_value(u.s)),
        }
        for key, unit in self._named.items():
            if unit is not None:
                out[f"{key}_name"] = unit.to_string()
        return out

    @classmethod
    def from_state(cls, state: dict) -> UnitSystem:
        """The unit system :meth:`state` describes, with the same code units to the bit."""
        if state["dimensionless"]:
            return cls.dimensionless()
        units = cls(state["length_m"] * u.m, state["mass_kg"] * u.kg, state["time_s"] * u.s)
        for key in ("length", "mass", "time"):
            if f"{key}_name" in state:
                units._named[key] = u.Unit(state[f"{key}_name"])
        return units

    def display_unit(self, physical: str) -> u.UnitBase:
        """A readable unit for showing values of a physical type in tables and plots:
        the named units the system was built from (``R_jup``, ``M_jup``), hours for
        times, km/s for velocities, g/cm^3 for densities, SI otherwise."""
        if self._dimensionless:
            return u.dimensionless_unscaled
        named = self._named.get(physical)
        if named is not None:
            return named
        return _DISPLAY.get(physical, PHYSICAL_TYPES.get(physical, self.unit_of(physical)))

    def from_code_display(self, value, physical: str):
        """:meth:`from_code`, then in :meth:`display_unit` (floats when dimensionless)."""
        q = self.from_code(value, physical)
        return q if self._dimensionless else q.to(self.display_unit(physical))

    def cgs_factors(self) -> dict[str, float]:
        """The code units in cgs (for SWIFT-style snapshot headers)."""
        if self._dimensionless:
            return {"length": 1.0, "mass": 1.0, "time": 1.0}
        return {
            "length": float((1 * self.length).to_value(u.cm)),
            "mass": float((1 * self.mass).to_value(u.g)),
            "time": float((1 * self.time).to_value(u.s)),
        }

    def __repr__(self) -> str:
        if self._dimensionless:
            return "UnitSystem.dimensionless()"
        return (
            f"UnitSystem(length={(1 * self.length).to(u.m):.6g}, "
            f"mass={(1 * self.mass).to(u.kg):.6g}, time={(1 * self.time).to(u.s):.6g})"
        )


#: The physical types sphastro knows, each with its SI unit: the one list that module
#: parameters, scene files, the command line, tables and snapshots share.
def _named_unit(value):
    """The named unit a code unit was given as (``u.R_jup``, ``1 * u.R_jup``), if any."""
    if isinstance(value, u.UnitBase):
        unit = value
    elif isinstance(value, u.Quantity) and value.isscalar and value.value == 1:
        unit = value.unit
    else:
        return None
    return unit if isinstance(unit, (u.IrreducibleUnit, u.Unit)) and unit.name else None


PHYSICAL_TYPES = {
    "dimensionless": u.dimensionless_unscaled,
    "length": u.m,
    "mass": u.kg,
    "time": u.s,
    "velocity": u.m / u.s,
    "acceleration": u.m / u.s**2,
    "density": u.kg / u.m**3,
    "linear density": u.kg / u.m,
    "surface density": u.kg / u.m**2,
    "pressure": u.Pa,
    "energy": u.J,
    "specific energy": u.J / u.kg,
    "momentum": u.kg * u.m / u.s,
    "angular momentum": u.kg * u.m**2 / u.s,
    "kinematic viscosity": u.m**2 / u.s,
    "diffusivity": u.m**2 / u.s,
    "frequency": u.s**-1,
    "specific power": u.W / u.kg,
    "gravitational constant": u.m**3 / (u.kg * u.s**2),
}

EXAMPLES = {
    "length": "1 * u.R_jup",
    "mass": "1 * u.M_jup",
    "time": "20 * u.h",
    "velocity": "30 * u.km / u.s",
    "density": "1 * u.g / u.cm**3",
    "pressure": "1 * u.bar",
    "specific energy": "1e6 * u.J / u.kg",
    "kinematic viscosity": "1e-6 * u.m**2 / u.s",
    "diffusivity": "1e-5 * u.m**2 / u.s",
    "acceleration": "10 * u.m / u.s**2",
}

#: Readable units for showing values (see :meth:`UnitSystem.display_unit`).
_DISPLAY = {
    "time": u.h,
    "velocity": u.km / u.s,
    "density": u.g / u.cm**3,
}
