r"""Parameters declared once: name, physical type, default and a one-line doc.

Every physics module (:class:`~sphastro.physics.PhysicsModule`) and every scene builder
declares its parameters as a tuple of :class:`Parameter`. That one declaration drives

- the checks made when a module is constructed (type, bounds, physical type of a
  Quantity), before any work starts, with errors that name the argument;
- the conversion to code units, once, when the module joins a scene
  (:meth:`Parameter.to_code`, which calls :meth:`~sphastro.UnitSystem.to_code`);
- the parsing of YAML scene files and command-line options (:meth:`Parameter.parse`);
- run metadata and checkpoints (the values as given, Quantities with their units);
- the API docs (:func:`parameter_table`).

**The rule for bare numbers.** A parameter with a physical type (a length, a time...)
takes an astropy Quantity of that type. A plain number is accepted only

- where the scene is dimensionless (a shock tube, whose unit system is
  :meth:`~sphastro.UnitSystem.dimensionless`): it is then in code units;
- when it is 0, which means the same in every unit system;
- where the declaration says what a plain number means (``plain=``; e.g. a collision's
  speed as a multiple of the mutual escape speed).

Anything else raises a :class:`TypeError` that says what to pass and what the code unit
is. On the command line and in YAML the same rule holds: a dimensional value is written
with its unit (``"0.05 R_jup"``, ``"20 h"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import astropy.units as u
import numpy as np

__all__ = ["Parameter", "REQUIRED", "parameter_table", "physical_unit", "format_value"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: Default of a parameter that must be given.
REQUIRED = _Required()

_KINDS = ("number", "integer", "bool", "choice", "string", "object")


def physical_unit(physical: str) -> u.UnitBase:
    """The SI unit of a physical type name known to :class:`~sphastro.UnitSystem`."""
    from .units import PHYSICAL_TYPES

    try:
        return PHYSICAL_TYPES[physical]
    except KeyError:
        raise ValueError(f"unknown physical type {physical!r}") from None


@dataclass(frozen=True)
class Parameter:
    """One declared parameter of a module or scene builder.

    Parameters
    ----------
    name : str
        The keyword argument (and YAML key; ``--name-with-dashes`` on the CLI).
    physical_type : str, optional
        A physical type name of :data:`sphastro.units.PHYSICAL_TYPES` (``"length"``,
        ``"time"``, ...). None: a plain value (a dimensionless number, a name, a flag).
    default : object
        The default (:data:`REQUIRED` if it must be given).
    doc : str
        One line: what it is.
    kind : {"number", "integer", "bool", "choice", "string", "object"}
        What a value is. ``"object"`` values go through ``convert``.
    choices : tuple of str
        The allowed names of a ``"choice"``.
    minimum, maximum : float, optional
        Bounds on the number (on its SI value for a Quantity; signs only matter for
        Quantities, so use 0 as the bound of a dimensional parameter).
    strict : bool
        Whether ``minimum`` itself is excluded (> rather than >=).
    special : tuple of str
        Strings accepted as they are in place of a Quantity (``"smoothing_length"``).
    plain : str, optional
        What a plain number means for this dimensional parameter, where it means
        something other than code units (then it is accepted in any unit system and
        left to the builder).
    attribute : str, optional
        The attribute the module stores the (code-unit) value in; ``name`` by default.
    convert : callable, optional
        For ``"object"``: turns a given value into the object (raising on bad input).
    example : str
        A value to show in error messages and docs.
    nullable : bool
        Whether None is allowed (it always is when the default is None).
    """

    name: str
    physical_type: str | None = None
    default: Any = REQUIRED
    doc: str = ""
    kind: str = "number"
    choices: tuple = ()
    minimum: float | None = None
    maximum: float | None = None
    strict: bool = False
    special: tuple = ()
    plain: str | None = None
    attribute: str | None = None
    convert: Callable | None = field(default=None, compare=False)
    example: str = ""
    nullable: bool = False

    def __post_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"Parameter {self.name}: unknown kind {self.kind!r}")
        if self.physical_type is not None:
            physical_unit(self.physical_type)  # a known type, or fail at import

    # -- properties ---------------------------------------------------------------------
    @property
    def dimensional(self) -> bool:
        """Whether the parameter has a physical type other than dimensionless."""
        return self.physical_type not in (None, "dimensionless")

    @property
    def store_as(self) -> str:
        return self.attribute or self.name

    def describe_type(self) -> str:
        """A short description of what the parameter takes (for docs and ``--help``)."""
        if self.dimensional:
            text = f"{self.physical_type} Quantity"
            if self.special:
                text += " or " + " / ".join(repr(s) for s in self.special)
            if self.plain:
                text += f"; a plain number: {self.plain}"
            return text
        if self.kind == "choice":
            return " | ".join(self.choices)
        if self.kind == "object" and self.example:
            return f"object (e.g. {self.example})"
        return {"number": "number", "integer": "integer", "bool": "true/false",
                "string": "text", "object": "object"}[self.kind]  # fmt: skip

    # -- checking (at construction: no unit system yet) ---------------------------------
    def check(self, value, owner: str):
        """Validate ``value`` (as given by a user) and return it normalised.

        Quantities keep their units (converted to code units later, by
        :meth:`to_code`); plain numbers become floats (ints for ``"integer"``).

        Raises
        ------
        TypeError
            A value of the wrong type (a string for a number, a Quantity for a plain
            parameter, a missing required value).
        astropy.units.UnitConversionError
            A Quantity of the wrong physical type.
        ValueError
            NaN, infinite or out-of-bounds values, unknown choices.
        """
        label = f"{owner}: {self.name}" if owner else self.name
        if value is REQUIRED:
            raise TypeError(f"{label}: required (no default)")
        if value is None:
            if self.default is None or self.nullable or self.kind == "object":
                return None
            raise TypeError(f"{label}: must be given (None is not allowed)")
        if self.kind == "object":
            return value if self.convert is None else self.convert(value)
        if self.kind == "bool":
            if isinstance(value, (bool, np.bool_)):
                return bool(value)
            raise TypeError(f"{label}: expected True or False, got {value!r}")
        if self.kind in ("choice", "string"):
            if not isinstance(value, str):
                raise TypeError(f"{label}: expected a name, got {value!r}")
            if self.kind == "choice" and value not in self.choices:
                raise ValueError(f"{label}: unknown {value!r}; choose one of {self.choices}")
            return value
        if isinstance(value, str):
            if value in self.special:
                return value
            if self.special:
                raise ValueError(
                    f"{label}: expected {self._expected()} or one of {self.special}, got {value!r}"
                )
            raise TypeError(f"{label}: expected {self._expected()}, got the string {value!r}")
        if isinstance(value, u.Quantity):
            return self._check_quantity(value, label)
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
            raise TypeError(f"{label}: expected {self._expected()}, got {value!r}")
        number = float(value)
        self._check_bounds(number, label, value)
        if self.kind == "integer":
            if not number.is_integer():
                raise ValueError(f"{label}: expected an integer, got {value!r}")
            return int(number)
        return number

    def _expected(self) -> str:
        if self.dimensional:
            return f"a {self.physical_type} Quantity (e.g. {self._example()})"
        return "an integer" if self.kind == "integer" else "a number"

    def _example(self) -> str:
        from .units import EXAMPLES

        return self.example or EXAMPLES.get(self.physical_type, "a value with units")

    def _check_quantity(self, value: u.Quantity, label: str) -> u.Quantity:
        if not value.isscalar:
            raise ValueError(f"{label}: expected one value, got shape {value.shape}")
        si = physical_unit(self.physical_type or "dimensionless")
        try:
            number = float(value.to_value(si))
        except u.UnitConversionError:
            if not self.dimensional:
                raise u.UnitConversionError(
                    f"{label}: expected a plain number (this value has no unit), got the "
                    f"Quantity {value}"
                ) from None
            raise u.UnitConversionError(
                f"{label}: expected {self._expected()}, got unit {value.unit!r}"
            ) from None
        self._check_bounds(number, label, value)
        if not self.dimensional:  # a dimensionless Quantity is a plain number
            return int(number) if self.kind == "integer" else number
        return value

    def _check_bounds(self, number: float, label: str, shown) -> None:
        if not math.isfinite(number):
            raise ValueError(f"{label}: must be finite, got {shown!r}")
        lo, hi = self.minimum, self.maximum
        if lo is not None and (number < lo or (self.strict and number == lo)):
            rel = ">" if self.strict else ">="
            raise ValueError(f"{label}: must be {rel} {lo:g}, got {shown}")
        if hi is not None and number > hi:
            raise ValueError(f"{label}: must be <= {hi:g}, got {shown}")

    # -- conversion (when the module joins a scene) -------------------------------------
    def to_code(self, value, units, owner: str):
        """The checked ``value`` in the code units of ``units`` (a float, or the value
        itself where it is not a dimensional number).

        Raises
        ------
        astropy.units.UnitTypeError
            A plain number other than 0 for a dimensional parameter in a scene with
            units (the message says what to pass and what the code unit is; a
            :class:`TypeError`).
        astropy.units.UnitConversionError
            A Quantity with dimensions in a dimensionless scene, or of the wrong type.
        """
        if not self.dimensional or value is None or isinstance(value, str):
            return value
        label = f"{owner}: {self.name}" if owner else self.name
        if isinstance(value, u.Quantity):
            if units.is_dimensionless:
                raise u.UnitConversionError(
                    f"{label}: the scene is dimensionless (plain numbers in code units); "
                    f"got the Quantity {value}"
                )
            return float(units.to_code(value, self.physical_type, label))
        if value == 0 or units.is_dimensionless or self.plain:
            return float(value)
        unit = (1.0 * units.unit_of(self.physical_type)).decompose()
        raise u.UnitTypeError(
            f"{label}: a plain number ({value!r}) for a {self.physical_type} in a scene "
            f"with units; pass a Quantity, e.g. {self._example()} (the code unit of "
            f"{self.physical_type} here is {_pretty(unit, self.physical_type)})"
        )

    def to_code_or_scaled(self, value, units, scale: float, owner: str = ""):
        """For a parameter with ``plain=``: a Quantity in code units, or a plain number
        times ``scale`` (the code value of what the plain number counts in)."""
        value = self.check(value, owner)
        if value is None or isinstance(value, str):
            return value
        if isinstance(value, u.Quantity):
            return self.to_code(value, units, owner)
        return float(value) * scale

    # -- parsing (YAML and command line) ------------------------------------------------
    def parse(self, value, owner: str = ""):
        """A value from a YAML file or the command line: strings with units become
        Quantities (``"0.05 R_jup"``), ``"true"``/``"false"`` booleans, numbers numbers;
        the result is then :meth:`check`-ed."""
        label = f"{owner}: {self.name}" if owner else self.name
        if isinstance(value, str):
            text = value.strip()
            if text in self.special:
                return text
            if self.kind == "bool":
                low = text.lower()
                if low in ("true", "yes", "1", "on"):
                    return True
                if low in ("false", "no", "0", "off"):
                    return False
                raise TypeError(f"{label}: expected true or false, got {value!r}")
            if self.kind in ("number", "integer"):
                if text.lower() == "none" and (self.default is None or self.nullable):
                    return None
                try:
                    q = u.Quantity(text)
                except (TypeError, ValueError):
                    raise TypeError(
                        f"{label}: expected {self._expected()}, got {value!r}"
                    ) from None
                if q.unit != u.dimensionless_unscaled:
                    value = q
                elif self.kind == "integer" and float(q.value).is_integer():
                    value = int(q.value)
                else:
                    value = float(q.value)
        return self.check(value, owner)


def _pretty(unit_quantity: u.Quantity, physical: str) -> str:
    """A code unit in a readable unit of its type (``1.23 h`` rather than ``4428 s``)."""
    readable = {
        "time": (u.s, u.min, u.h, u.day, u.yr),
        "length": (u.m, u.km, u.R_earth, u.R_jup, u.R_sun, u.au),
        "mass": (u.kg, u.M_earth, u.M_jup, u.M_sun),
    }.get(physical)
    if readable:
        best = min(readable, key=lambda un: abs(math.log10(unit_quantity.to_value(un))))
        return f"{unit_quantity.to(best):.6g}"
    return f"{unit_quantity.si:.6g}"


def format_value(value) -> str:
    """A parameter value as text (``0.05 R_jup``, ``1.4``, ``smoothing_length``)."""
    if isinstance(value, u.Quantity):
        return value.to_string()
    if value is REQUIRED:
        return "(required)"
    return repr(value) if isinstance(value, str) else str(value)


def parameter_table(params: tuple[Parameter, ...]) -> list[tuple[str, str, str, str]]:
    """Rows ``(name, takes, default, doc)`` for docs and ``--help`` output."""
    return [(p.name, p.describe_type(), format_value(p.default), p.doc) for p in params]
