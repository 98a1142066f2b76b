"""Scene builders by name, each with its parameters declared once.

:data:`BUILDERS` is the one registry that YAML scene files (``initial_conditions:
{builder: NAME, ...}``), the command line and the docs use. Each
:class:`Builder` holds the function that makes the :class:`~sphastro.Scene`, the
declaration of its arguments (:class:`~sphastro.parameters.Parameter`), and one line of
doc. :meth:`Builder.parse` reads arguments from text (YAML, the command line) by the
declarations, with the rule for bare numbers of :mod:`sphastro.parameters`: where a
builder's scene always has units (``units="physical"``), a dimensional argument needs a
unit unless its declaration says what a plain number means (``plain=``).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import astropy.units as u

from ..parameters import REQUIRED, Parameter
from ..physics.hydro import Hydrodynamics
from ..physics.point_masses import PointMasses
from ..physics.self_gravity import SelfGravity
from ..simulation import Scene
from ..units import EXAMPLES, UnitSystem
from . import diffusion, orbits, planets, sod
from .collision import PARAMETERS as _COLLISION_PARAMETERS
from .collision import collision as _collide

__all__ = [
    "Builder",
    "BUILDERS",
    "PlanetArguments",
    "require_unit",
    "text_example",
    "textual",
]


def _as_text(python: str) -> str:
    text = re.sub(r"\s*\*\s*u\.", " ", python)
    text = re.sub(r"\bu\.", "", text)
    return " ".join(text.split())


def text_example(param: Parameter) -> str:
    """An example value of a dimensional parameter as one writes it in YAML or on the
    command line (``"20 h"`` rather than ``20 * u.h``)."""
    return _as_text(param.example or EXAMPLES.get(param.physical_type or "", "")) or (
        "a value with its unit"
    )


def textual(message: str) -> str:
    """A parameter's message for a YAML or command-line user: its Python examples
    (``e.g. 20 * u.h``) as text (``e.g. '20 h'``)."""
    return re.sub(r"e\.g\. ([-+\d.eE]+ \* u\.[^();,]*?)(?=\s*\(|\)|,|;|$)",
                  lambda m: f"e.g. '{_as_text(m.group(1))}'", message)  # fmt: skip


def require_unit(param: Parameter, value, owner: str = "") -> None:
    """The rule for bare numbers where the scene has units: refuse a plain number (other
    than 0) for a dimensional parameter that does not say what a plain number means.

    Raises
    ------
    TypeError
        Naming the parameter, its physical type and an example with a unit.
    """
    if not param.dimensional or param.plain or value is None or isinstance(value, str):
        return
    if isinstance(value, u.Quantity) or value == 0:
        return
    label = f"{owner}: {param.name}" if owner else param.name
    raise TypeError(
        f"{label}: a plain number ({value!r}) for a {param.physical_type}; a unit is "
        f"needed, e.g. '{text_example(param)}' (plain numbers only in dimensionless scenes)"
    )


@dataclass(frozen=True)
class Builder:
    """A scene builder and the declaration of its arguments.

    Attributes
    ----------
    name : str
    function : callable
        ``function(**arguments) -> Scene``.
    parameters : tuple of Parameter
    doc : str
        One line: what scene it builds.
    units : {"dimensionless", "physical"} or None
        Whether its scenes are dimensionless, always have units (then plain numbers for
        dimensional arguments are refused by :meth:`parse`), or either, set by the
        arguments (None).
    """

    name: str
    function: Callable
    parameters: tuple[Parameter, ...]
    doc: str
    units: str | None = None

    def parameter(self, name: str) -> Parameter:
        """The declaration of one argument."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"{self.name}: no argument {name!r}")

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    def parse(self, raw: Mapping, owner: str = "", *, complete: bool = True) -> dict:
        """Arguments from text (YAML or the command line) by their declarations
        (``complete=False``: some of them, so no check that the required ones are there).

        Raises
        ------
        KeyError
            An unknown argument (the message lists the known ones).
        TypeError, ValueError
            A bad value, a missing required argument, or a plain number where a unit is
            needed; the message names the argument.
        """
        owner = owner or self.name
        params = {p.name: p for p in self.parameters}
        out = {}
        for key, value in raw.items():
            if key not in params:
                raise KeyError(f"{owner}: unknown argument {key!r}; known: {self.names}")
            out[key] = params[key].parse(value, owner)
            if self.units == "physical":
                require_unit(params[key], out[key], owner)
        for p in self.parameters if complete else ():
            if p.default is REQUIRED and p.name not in out:
                raise TypeError(f"{owner}: {p.name}: required (no default)")
        return out

    def check(self, arguments: Mapping, owner: str = "") -> dict:
        """Python arguments checked by their declarations (:meth:`Parameter.check`),
        before the builder does any work; arguments it does not declare (``progress``)
        and objects (checked by the builder) pass unchanged. In a dimensionless builder a
        Quantity with dimensions is refused.

        Raises
        ------
        TypeError, ValueError, astropy.units.UnitsError
            Naming the builder and the argument.
        """
        owner = owner or self.name
        params = {p.name: p for p in self.parameters}
        out = dict(arguments)
        for key, value in arguments.items():
            p = params.get(key)
            if p is None or p.kind == "object":
                continue
            out[key] = p.check(value, owner)
            if self.units == "dimensionless":
                p.to_code(out[key], UnitSystem.dimensionless(), owner)
        return out

    def build(self, **arguments) -> Scene:
        """The scene (arguments as :meth:`parse` returns them, or Python values)."""
        return self.function(**arguments)


# -- converters of "object" arguments ---------------------------------------------------------
def _state(value, name: str) -> tuple[float, float, float]:
    """A shock-tube state from ``"RHO,V,P"`` text or a sequence of three numbers."""
    if isinstance(value, str):
        parts = value.split(",")
        if len(parts) != 3:
            raise ValueError(f"{name}: expected RHO,V,P (three numbers), got {value!r}")
        try:
            value = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"{name}: expected RHO,V,P (three numbers), got {value!r}") from None
    elif not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{name}: expected (density, velocity, pressure), got {value!r}")
    return sod._state(value, name)


def _number_or_quantity(value):
    """A number, a Quantity, or text of either (the builder checks its type)."""
    if isinstance(value, str):
        try:
            value = u.Quantity(value)
        except (TypeError, ValueError):
            raise TypeError(f"expected a number or a quantity, got {value!r}") from None
    if isinstance(value, u.Quantity) and value.unit == u.dimensionless_unscaled:
        return float(value.value)
    if isinstance(value, bool) or not isinstance(value, (int, float, u.Quantity)):
        raise TypeError(f"expected a number or a quantity, got {value!r}")
    return value


def _unit_system(value):
    """A UnitSystem, or a mapping ``{length: "1 m", mass: "1 kg", time: "1 s"}``."""
    if isinstance(value, UnitSystem):
        return value
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - {"length", "mass", "time"})
        if unknown:
            raise ValueError(f"units: unknown key(s) {unknown}; give length, mass, time")
        try:
            spec = {k: u.Quantity(v) for k, v in value.items()}
            return UnitSystem(**spec)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"units: {exc}") from None
    raise TypeError(f"units: expected a mapping of length, mass (and time), got {value!r}")


class PlanetArguments(dict):
    """The (parsed) arguments of :func:`~sphastro.scenes.planet` for a planet that a
    collision builds (relaxes) when it is built, not when its file is read."""


def _planet_spec(value):
    """A collision body: a Planet, a planet snapshot file, or the arguments of planet."""
    if isinstance(value, (planets.Planet, PlanetArguments)):
        return value
    if isinstance(value, (str, Path)):
        path = Path(value)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such planet snapshot")
        return path
    if isinstance(value, Mapping):
        return PlanetArguments(BUILDERS["planet"].parse(value, "planet"))
    raise TypeError(f"expected a planet snapshot file or the arguments of planet, got {value!r}")


def planet_of(spec) -> planets.Planet:
    """The Planet a collision body stands for (read or built and relaxed now)."""
    if isinstance(spec, planets.Planet):
        return spec
    if isinstance(spec, PlanetArguments):
        return planets.planet(**spec)
    return planets.Planet.read(spec)


# -- the builders ---------------------------------------------------------------------------
def _shock_tube(**kw) -> Scene:
    return sod.shock_tube(**kw)


def _shock_tube_3d(**kw) -> Scene:
    return sod.shock_tube_3d(**kw)


def _planet(**kw) -> Scene:
    return planets.planet(**kw).scene()


def _collision(target, impactor=None, **kw) -> Scene:
    t = planet_of(target)
    i = t if impactor is None else planet_of(impactor)
    return _collide(t, i, **kw)


# fmt: off
_HYDRO = {p.name: p for p in Hydrodynamics.PARAMETERS}
_GRAVITY = {p.name: p for p in SelfGravity.PARAMETERS}
_POINTS = {p.name: p for p in PointMasses.PARAMETERS}


def _state_parameter(name: str, default) -> Parameter:
    return Parameter(name, None, default, f"{name} state (density, velocity, pressure)",
                     kind="object", convert=partial(_state, name=name),
                     example=",".join(f"{v:g}" for v in default))


_TUBE_COMMON = (
    _state_parameter("left", sod.SOD_LEFT),
    _state_parameter("right", sod.SOD_RIGHT),
    Parameter("gamma", None, 1.4, "adiabatic index of the ideal gas", minimum=1, strict=True),
    Parameter("diaphragm", None, 0.0, "position of the initial discontinuity, in (-0.5, 0.5)",
              minimum=-0.5, maximum=0.5),
)
_TUBE_HYDRO = (
    Parameter("t_end", None, 0.2, "end time (code units); also sets the periodic domain's "
              "length", minimum=0, strict=True),
    _HYDRO["kernel"],
    _HYDRO["eta"],
    _HYDRO["viscosity"],
    _HYDRO["courant"],
    _HYDRO["parallel"],
)

SHOCK_TUBE = (
    *_TUBE_COMMON,
    Parameter("n_particles", None, 1000, "particles in -0.5 <= x <= 0.5", kind="integer",
              minimum=2),
    *_TUBE_HYDRO,
)

SHOCK_TUBE_3D = (
    *_TUBE_COMMON,
    Parameter("layers", None, 100, "left-state lattice layers per unit length along x",
              kind="integer", minimum=10),
    Parameter("cross_section", None, 8, "right-state particles across the cross-section",
              kind="integer", minimum=4),
    Parameter("initial", None, "glass", "initial arrangement", kind="choice",
              choices=("glass", "lattice")),
    *_TUBE_HYDRO,
)

PLANET = (
    Parameter("mass", "mass", 1.0 * u.M_jup, "planet mass", minimum=0, strict=True,
              example="1 * u.M_jup"),
    Parameter("radius", "length", 1.0 * u.R_jup, "planet radius", minimum=0, strict=True,
              example="1 * u.R_jup"),
    Parameter("n_particles", None, 10_000, "number of equal-mass particles", kind="integer",
              minimum=100),
    Parameter("polytropic_index", None, 1.0, "n in P = K rho^(1+1/n), in (0, 5)", minimum=0,
              strict=True, maximum=5),
    replace(_HYDRO["kernel"], doc="SPH kernel"),
    Parameter("tolerance", None, None, "stop relaxing at this RMS density error inside 0.8 R "
              "(default: set by N, 0.015 (10^4/N)^(2/3), at least 0.012)", minimum=0,
              strict=True),
    Parameter("kinetic_tolerance", None, 1e-5, "... and at this E_kin/|E_pot|", minimum=0,
              strict=True),
    Parameter("damping_time", None, 0.3, "damping time scale, in dynamical times "
              "sqrt(R^3/GM)", minimum=0, strict=True),
    Parameter("check_every", None, 0.5, "interval between checks, in dynamical times",
              minimum=0, strict=True),
    Parameter("min_time", None, 2.0, "shortest relaxation, in dynamical times", minimum=0,
              strict=True),
    Parameter("max_time", None, 30.0, "longest relaxation (an error past it), in dynamical "
              "times", minimum=0, strict=True),
    _GRAVITY["opening_angle"],
    _GRAVITY["parallel"],
)

COLLISION = (
    Parameter("target", None, REQUIRED, "the target: a planet snapshot (from 'sphastro "
              "planet') or the arguments of planet", kind="object", convert=_planet_spec,
              example="planet.hdf5"),
    Parameter("impactor", None, None, "the impactor, as target (default: the target)",
              kind="object", convert=_planet_spec, example="{mass: 0.5 M_jup}"),
    *_COLLISION_PARAMETERS,
)

KEPLER = (
    Parameter("eccentricity", None, 0.6, "orbital eccentricity, in [0, 1)", minimum=0,
              maximum=1),
    Parameter("total_mass", "mass", 1.0, "total mass", minimum=0, strict=True,
              plain="in units with G = 1 (a dimensionless scene)",
              example="1 * u.M_sun"),
    Parameter("mass_ratio", None, 1e-3, "m2 / m1", minimum=0, strict=True),
    Parameter("semi_major_axis", "length", 1.0, "semi-major axis", minimum=0, strict=True,
              plain="in units with G = 1 (a dimensionless scene)",
              example="1 * u.au"),
    Parameter("timestep", "time", None, "a fixed time step (default: adaptive)", minimum=0,
              strict=True, plain="a fraction of the orbital period",
              example="1 * u.day"),
    _POINTS["eta"],
)

FIGURE_EIGHT = (
    Parameter("timestep", None, None, "a fixed time step, in periods (default: adaptive)",
              minimum=0, strict=True),
    _POINTS["eta"],
)

_UNITS = Parameter("units", None, None, "code units (default: dimensionless), e.g. "
                   "{length: 1 m, mass: 1 kg, time: 1 s}", kind="object",
                   convert=_unit_system)
_WAVE_COMMON = (
    Parameter("n_per_wavelength", None, 64, "particles per wavelength along x",
              kind="integer", minimum=8),
    Parameter("rows", None, 12, "particles across the periodic width along y",
              kind="integer", minimum=1),
    Parameter("wavelength", "length", 1.0, "wavelength, the box length along x", minimum=0,
              strict=True),
)
_WAVE_HYDRO = (
    Parameter("gamma", None, 5.0 / 3.0, "adiabatic index", minimum=1, strict=True),
    replace(_HYDRO["kernel"], default="quintic"),
    _HYDRO["eta"],
    Parameter("t_end", "time", None, "end time (default: one e-folding time)", minimum=0,
              strict=True),
    _UNITS,
    _HYDRO["parallel"],
)

SHEAR_WAVE = (
    *_WAVE_COMMON,
    Parameter("density", "surface density", 1.0, "surface density", minimum=0, strict=True,
              example="1 * u.kg / u.m**2"),
    Parameter("sound_speed", "velocity", 1.0, "adiabatic sound speed", minimum=0, strict=True),
    Parameter("amplitude", "velocity", 1e-3, "amplitude A of v_y = A sin(kx)"),
    Parameter("kinematic", "kinematic viscosity", 1.0, "kinematic shear viscosity",
              minimum=0),
    Parameter("bulk", "kinematic viscosity", 0.0, "kinematic bulk viscosity", minimum=0),
    *_WAVE_HYDRO,
)

TEMPERATURE_WAVE = (
    Parameter("dim", None, 1, "dimension, 1 or 2", kind="integer", minimum=1, maximum=2),
    *_WAVE_COMMON,
    Parameter("density", None, 1.0, "linear (1D) or surface (2D) density: a number or a "
              "Quantity", kind="object", convert=_number_or_quantity, example="1.0"),
    Parameter("internal_energy", "specific energy", 0.01, "mean specific internal energy u0",
              minimum=0, strict=True),
    Parameter("amplitude", "specific energy", 1e-3, "amplitude A of u = u0 + A sin(kx)"),
    Parameter("diffusivity", "diffusivity", 1.0, "thermal diffusivity", minimum=0),
    *_WAVE_HYDRO,
)

#: Scene builders by name.
BUILDERS: dict[str, Builder] = {
    b.name: b
    for b in (
        Builder("shock_tube", _shock_tube, SHOCK_TUBE,
                "a 1D Riemann problem (Sod's shock tube by default)", "dimensionless"),
        Builder("shock_tube_3d", _shock_tube_3d, SHOCK_TUBE_3D,
                "a Riemann problem in a 3D tube, periodic across", "dimensionless"),
        Builder("planet", _planet, PLANET,
                "a polytropic planet, relaxed, then left with hydro and self-gravity",
                "physical"),
        Builder("collision", _collision, COLLISION,
                "two relaxed planets on a collision course", "physical"),
        Builder("kepler", orbits.kepler, KEPLER,
                "two point masses on a Kepler orbit, from pericentre"),
        Builder("figure_eight", orbits.figure_eight, FIGURE_EIGHT,
                "the figure-eight choreography of three equal masses", "dimensionless"),
        Builder("shear_wave", diffusion.shear_wave, SHEAR_WAVE,
                "a decaying shear wave in a 2D periodic box (viscosity)"),
        Builder("temperature_wave", diffusion.temperature_wave, TEMPERATURE_WAVE,
                "a decaying temperature wave in 1D or 2D (heat conduction)"),
    )
}
# fmt: on
