"""Scenes as YAML files: initial conditions, physics, end time and outputs.

A scene file (see ``examples/scenes/``)::

    name: sod
    initial_conditions:          # a builder and its arguments ...
      builder: shock_tube
      n_particles: 400
    #  snapshot: start.hdf5      # ... or a snapshot to start from
    physics:                     # optional with a builder: replaces its modules
      hydro: {gamma: 1.4, kernel: cubic}
    t_end: 0.2                   # a number in code units, or "20 h"
    output:
      directory: sod_output
      snapshot_every: 0.05

Everything is checked when the file is read (:func:`read_scene_file`), before any work:
unknown keys, builders, arguments and physics names, and the physical type of every
quantity string ("0.5 R_jup", "1 h", parsed by :class:`astropy.units.Quantity`). Each
error names the offending key.
"""

from __future__ import annotations

import inspect
import re
from dataclasses import dataclass
from pathlib import Path

import astropy.units as u
import numpy as np

from ..simulation import Scene

__all__ = [
    "SceneFile",
    "SceneFileError",
    "read_scene_file",
    "run_scene_file",
    "BUILDERS",
    "PHYSICS",
]


class SceneFileError(ValueError):
    """A scene file that cannot be run; the message names the file and the key."""


#: A representative unit of each physical type a scene file may give as a string.
_REFERENCE = {
    "length": u.m,
    "mass": u.kg,
    "time": u.s,
    "velocity": u.m / u.s,
    "mass density": u.kg / u.m**3,
    "kinematic viscosity": u.m**2 / u.s,
    "diffusivity": u.m**2 / u.s,
    "specific energy": u.J / u.kg,
}
_NUMBER_FIRST = re.compile(r"^\s*[-+]?(\d|\.\d)")


def _shock_tube(**kw):
    from .sod import shock_tube

    return shock_tube(**kw)


def _shock_tube_3d(**kw):
    from .sod import shock_tube_3d

    return shock_tube_3d(**kw)


def _planet(**kw):
    from .planets import planet

    return planet(**kw).scene()


def _collision(target, impactor=None, **kw):
    from .collision import collision

    return collision(target, target if impactor is None else impactor, **kw)


def _kepler(**kw):
    from .orbits import kepler

    return kepler(**kw)


def _figure_eight(**kw):
    from .orbits import figure_eight

    return figure_eight(**kw)


def _shear_wave(**kw):
    from .diffusion import shear_wave

    return shear_wave(**kw)


def _temperature_wave(**kw):
    from .diffusion import temperature_wave

    return temperature_wave(**kw)


def _signature_of(name: str):
    """The builder function itself (for its argument names)."""
    import importlib

    module = {"shock_tube": "sod", "shock_tube_3d": "sod", "planet": "planets",
              "collision": "collision", "kepler": "orbits", "figure_eight": "orbits",
              "shear_wave": "diffusion", "temperature_wave": "diffusion"}[name]  # fmt: skip
    return getattr(importlib.import_module(f"sphastro.scenes.{module}"), name)


#: Scene builders by name: (function, {argument: physical type of a quantity string}).
BUILDERS = {
    "shock_tube": (_shock_tube, {}),
    "shock_tube_3d": (_shock_tube_3d, {}),
    "planet": (_planet, {"mass": "mass", "radius": "length"}),
    "collision": (
        _collision,
        {
            "impact_parameter": "length",
            "velocity": "velocity",
            "separation": "length",
            "t_end": "time",
        },
    ),  # fmt: skip
    "kepler": (_kepler, {"total_mass": "mass", "semi_major_axis": "length", "timestep": "time"}),
    "figure_eight": (_figure_eight, {"timestep": "time"}),
    "shear_wave": (
        _shear_wave,
        {
            "wavelength": "length",
            "density": "mass density",
            "sound_speed": "velocity",
            "kinematic": "kinematic viscosity",
            "bulk": "kinematic viscosity",
            "t_end": "time",
        },
    ),  # fmt: skip
    "temperature_wave": (
        _temperature_wave,
        {
            "wavelength": "length",
            "density": "mass density",
            "internal_energy": "specific energy",
            "diffusivity": "diffusivity",
            "t_end": "time",
        },
    ),  # fmt: skip
}

#: Physics modules by name: {parameter: physical type, or None for a plain value}.
PHYSICS = {
    "hydro": {
        "gamma": None,
        "kernel": None,
        "eta": None,
        "courant": None,
        "energy_factor": None,
        "viscosity": None,
        "parallel": None,
    },
    "self_gravity": {
        "softening": "length",
        "kernel": None,
        "method": None,
        "opening_angle": None,
        "timestep_factor": None,
        "parallel": None,
    },
    "point_masses": {"softening": "length", "timestep": "time", "eta": None},
    "damping": {"timescale": "time"},
    "viscosity": {
        "kinematic": "kinematic viscosity",
        "bulk": "kinematic viscosity",
        "timestep_factor": None,
    },
    "heat_conduction": {"diffusivity": "diffusivity", "timestep_factor": None},
}

_TOP = ("name", "initial_conditions", "physics", "t_end", "output")
_OUTPUT = ("directory", "snapshot_every")


@dataclass
class SceneFile:
    """A checked scene file (nothing built yet).

    Attributes
    ----------
    path : Path
    text : str
        The YAML as written (echoed into every snapshot's ``Parameters``).
    name : str
    builder : str or None
        Builder name, or None when starting from ``snapshot``.
    arguments : dict
        Builder arguments, quantity strings parsed into Quantities.
    snapshot : Path or None
    physics : dict or None
        Module name to parameters (Quantities parsed), in the file's order; None: the
        builder's own modules.
    t_end : Quantity, float or None
    directory : Path
    snapshot_every : Quantity, float or None
    """

    path: Path
    text: str
    name: str
    builder: str | None
    arguments: dict
    snapshot: Path | None
    physics: dict | None
    t_end: object
    directory: Path
    snapshot_every: object

    def error(self, key: str, message: str) -> SceneFileError:
        return SceneFileError(f"{self.path}: {key}: {message}")

    def build(self) -> Scene:
        """Build the scene: initial conditions, then the listed physics (if any)."""
        if self.snapshot is not None:
            from ..io.snapshots import read_snapshot

            snap = read_snapshot(self.snapshot)
            particles, units, box = snap.to_particles(), snap.units, snap.box
            old_physics = []
        else:
            fn, _ = BUILDERS[self.builder]
            args = dict(self.arguments)
            if self.builder == "collision":
                args = {**args, **{k: _planet_from(v) for k, v in args.items()
                                   if k in ("target", "impactor")}}  # fmt: skip
            built = fn(**args)
            particles, units, box = built.particles, built.units, built.box
            old_physics = built.physics
        physics = old_physics
        if self.physics is not None:
            physics = [
                _module(name, params, units, old_physics, self)
                for name, params in self.physics.items()
            ]
        t_end = None if self.t_end is None else self.code_time(self.t_end, units, "t_end")
        if t_end is None and self.snapshot is None:
            t_end = built.t_end
        return Scene(
            particles,
            physics,
            units,
            box=box,
            name=self.name,
            t_end=t_end,
            parameters={"scene_file": str(self.path)},
        )

    def code_time(self, value, units, key: str) -> float:
        """A time from the file in the scene's code units."""
        if isinstance(value, u.Quantity):
            return float(units.to_code(value, "time", key))
        return float(value)


def _planet_from(spec):
    from .planets import Planet, planet

    if isinstance(spec, (str, Path)):
        return Planet.read(spec)
    return planet(**spec)


def _module(name: str, params: dict, units, old_physics, sf: SceneFile):
    from ..eos import IdealGas
    from ..physics import (
        ArtificialViscosity,
        Damping,
        HeatConduction,
        Hydrodynamics,
        PointMasses,
        SelfGravity,
    )
    from ..physics import Viscosity as PhysicalViscosity

    key = f"physics.{name}"

    def code(pname, physical):
        value = params.get(pname)
        if isinstance(value, u.Quantity):
            return float(units.to_code(value, physical, f"{key}.{pname}"))
        return value

    kw = {k: v for k, v in params.items()}
    if name == "hydro":
        gamma = kw.pop("gamma", None)
        if gamma is None:
            old = next((m for m in old_physics if m.name == "hydro"), None)
            if old is None:
                raise sf.error(f"{key}.gamma", "needed (no builder hydro to take it from)")
            eos = old.eos
        else:
            eos = IdealGas(float(gamma))
        if "viscosity" in kw:
            visc = kw["viscosity"]
            if not isinstance(visc, dict):
                raise sf.error(f"{key}.viscosity", "expected a mapping of parameters")
            try:
                kw["viscosity"] = ArtificialViscosity(**visc)
            except TypeError as exc:
                raise sf.error(f"{key}.viscosity", str(exc)) from None
        return Hydrodynamics(eos, **kw)
    if name == "self_gravity":
        soft = kw.pop("softening", "smoothing_length")
        if not (isinstance(soft, str) and soft == "smoothing_length"):
            kw["softening"] = code("softening", "length")
            soft = kw.pop("softening")
        if soft == "smoothing_length" and "kernel" not in kw:
            hydro = next((m for m in old_physics if m.name == "hydro"), None)
            kw["kernel"] = hydro.kernel if hydro is not None else params.get("kernel", "cubic")
        return SelfGravity(units.G, soft, **kw)
    if name == "point_masses":
        for p in ("softening", "timestep"):
            if p in kw:
                kw[p] = code(p, PHYSICS[name][p])
        return PointMasses(units.G, **kw)
    if name == "damping":
        if "timescale" not in kw:
            raise sf.error(f"{key}.timescale", "needed (a time, e.g. '0.3 h')")
        return Damping(code("timescale", "time"))
    if name == "viscosity":
        return PhysicalViscosity(**kw)
    return HeatConduction(**kw)


def _quantity(value, physical: str | None, key: str, path):
    """A quantity string parsed (and its physical type checked); anything else as is."""
    if not (isinstance(value, str) and _NUMBER_FIRST.match(value)):
        return value
    try:
        q = u.Quantity(value)
    except (TypeError, ValueError) as exc:
        raise SceneFileError(f"{path}: {key}: bad quantity {value!r} ({exc})") from None
    if q.unit == u.dimensionless_unscaled:
        return float(q.value)
    if physical is not None:
        try:
            q.to(_REFERENCE[physical])
        except u.UnitConversionError:
            raise SceneFileError(
                f"{path}: {key}: expected a {physical}, got {value!r} (unit {q.unit})"
            ) from None
    if not np.all(np.isfinite(q.value)):
        raise SceneFileError(f"{path}: {key}: not finite: {value!r}")
    return q


def _mapping(value, key: str, path) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise SceneFileError(f"{path}: {key}: expected a mapping, got {type(value).__name__}")
    return value


def _check_keys(found, allowed, key: str, path, what: str = "key") -> None:
    for k in found:
        if k not in allowed:
            raise SceneFileError(
                f"{path}: {key}{k}: unknown {what}; choose from {', '.join(allowed)}"
            )


def _builder_arguments(builder: str, args: dict, path) -> dict:
    fn = _signature_of(builder)
    allowed = [p for p in inspect.signature(fn).parameters if p not in ("progress",)]
    _check_keys(args, allowed, "initial_conditions.", path, f"argument of {builder}")
    types = BUILDERS[builder][1]
    out = {}
    for k, v in args.items():
        key = f"initial_conditions.{k}"
        if builder == "collision" and k in ("target", "impactor"):
            out[k] = _planet_spec(v, key, path)
        else:
            out[k] = _quantity(v, types.get(k), key, path)
    if builder == "collision" and "target" not in out:
        raise SceneFileError(f"{path}: initial_conditions.target: needed (a planet or snapshot)")
    return out


def _planet_spec(spec, key: str, path):
    if isinstance(spec, str):
        p = (Path(path).parent / spec) if not Path(spec).is_absolute() else Path(spec)
        if not p.is_file():
            raise SceneFileError(f"{path}: {key}: {p}: no such planet snapshot")
        return p
    spec = _mapping(spec, key, path)
    return _builder_arguments_planet(spec, key, path)


def _builder_arguments_planet(spec: dict, key: str, path) -> dict:
    fn = _signature_of("planet")
    allowed = [p for p in inspect.signature(fn).parameters if p != "progress"]
    _check_keys(spec, allowed, f"{key}.", path, "argument of planet")
    types = BUILDERS["planet"][1]
    return {k: _quantity(v, types.get(k), f"{key}.{k}", path) for k, v in spec.items()}


def read_scene_file(path) -> SceneFile:
    """Read and check a YAML scene file (nothing is built or run).

    Parameters
    ----------
    path : path

    Returns
    -------
    SceneFile

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    SceneFileError
        Malformed YAML, an unknown key, builder, argument or physics name, a quantity
        string of the wrong physical type; the message names the key.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such scene file")
    text = path.read_text()
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SceneFileError(f"{path}: malformed YAML: {exc}") from None
    doc = _mapping(doc, "(top level)", path)
    _check_keys(doc, _TOP, "", path)
    ic = _mapping(doc.get("initial_conditions"), "initial_conditions", path)
    builder = ic.get("builder")
    snapshot = ic.get("snapshot")
    if (builder is None) == (snapshot is None):
        raise SceneFileError(
            f"{path}: initial_conditions: give either 'builder' (one of "
            f"{', '.join(BUILDERS)}) or 'snapshot' (a file)"
        )
    args: dict = {}
    if builder is not None:
        if builder not in BUILDERS:
            raise SceneFileError(
                f"{path}: initial_conditions.builder: unknown builder {builder!r}; choose "
                f"from {', '.join(BUILDERS)}"
            )
        args = _builder_arguments(builder, {k: v for k, v in ic.items() if k != "builder"}, path)
    else:
        _check_keys(ic, ("snapshot",), "initial_conditions.", path)
        snapshot = Path(snapshot)
        if not snapshot.is_absolute():
            snapshot = path.parent / snapshot
        if not snapshot.is_file():
            raise SceneFileError(f"{path}: initial_conditions.snapshot: {snapshot}: no such file")
    physics = None
    if "physics" in doc:
        physics = {}
        listed = _mapping(doc["physics"], "physics", path)
        if not listed:
            raise SceneFileError(f"{path}: physics: lists no module")
        for name, params in listed.items():
            if name not in PHYSICS:
                raise SceneFileError(
                    f"{path}: physics.{name}: unknown physics module; choose from "
                    f"{', '.join(PHYSICS)}"
                )
            params = _mapping(params, f"physics.{name}", path)
            _check_keys(params, PHYSICS[name], f"physics.{name}.", path, "parameter")
            physics[name] = {
                k: _quantity(v, PHYSICS[name][k], f"physics.{name}.{k}", path)
                for k, v in params.items()
            }
    elif snapshot is not None:
        raise SceneFileError(f"{path}: physics: needed when starting from a snapshot")
    t_end = _quantity(doc.get("t_end"), "time", "t_end", path)
    if snapshot is not None and t_end is None:
        raise SceneFileError(f"{path}: t_end: needed when starting from a snapshot")
    out = _mapping(doc.get("output"), "output", path)
    _check_keys(out, _OUTPUT, "output.", path)
    every = _quantity(out.get("snapshot_every"), "time", "output.snapshot_every", path)
    for key, val in (("t_end", t_end), ("output.snapshot_every", every)):
        if val is not None:
            num = val.value if isinstance(val, u.Quantity) else val
            if isinstance(num, bool) or not isinstance(num, (int, float)) or not num > 0:
                raise SceneFileError(f"{path}: {key}: expected a positive time, got {val!r}")
    name = str(doc.get("name", path.stem))
    # Relative to the working directory, like the other commands' --output.
    directory = Path(out.get("directory", f"{name}_output"))
    return SceneFile(path, text, name, builder, args, snapshot, physics, t_end, directory, every)


def run_scene_file(scene_file: SceneFile, *, output=None, overwrite: bool = False,
                   progress=None):  # fmt: skip
    """Build and run a scene file, writing ``snapshot_NNNN.hdf5`` to its output directory.

    Snapshots are written at 0, every ``output.snapshot_every`` and at ``t_end`` (only at
    0 and ``t_end`` without an interval); each holds the scene file's text in
    ``Parameters`` (``SceneFile:yaml``) beside the run's metadata.

    Parameters
    ----------
    scene_file : SceneFile
        From :func:`read_scene_file`.
    output : path, optional
        Overrides ``output.directory``.
    overwrite : bool
        Replace existing snapshots; otherwise refuse (before any work).
    progress : bool, optional

    Returns
    -------
    (Simulation, list of Path)
        The finished simulation and the snapshots written.
    """
    from ..io.snapshots import write_snapshot
    from ..simulation import Simulation

    out = Path(output) if output is not None else scene_file.directory
    existing = sorted(out.glob("snapshot_*.hdf5")) if out.is_dir() else []
    if existing and not overwrite:
        raise FileExistsError(
            f"{existing[0]} (and {len(existing) - 1} more) exist(s); pass --overwrite "
            "(overwrite=True) to replace, or choose another output directory"
        )
    scene = scene_file.build()
    if scene.t_end is None:
        raise scene_file.error("t_end", "needed (the builder sets no end time)")
    sim = Simulation(scene, progress=progress)
    t_end = scene.t_end
    times = [t_end]
    if scene_file.snapshot_every is not None:
        dt = scene_file.code_time(scene_file.snapshot_every, scene.units, "output.snapshot_every")
        times = [k * dt for k in range(1, int(np.floor(t_end / dt * (1 + 1e-9))) + 1)]
        if not np.isclose(times[-1] if times else 0.0, t_end, rtol=1e-9, atol=0):
            times.append(t_end)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    def snapshot():
        p = sim.particles
        fields = {}
        for m in sim.modules:
            fields.update(m.output_fields(p))
        fields = {k: v for k, v in fields.items() if k in ("density", "pressure", "potential")}
        path = out / f"snapshot_{len(written):04d}.hdf5"
        write_snapshot(
            path,
            p,
            scene.units,
            time=sim.time,
            box=scene.box,
            parameters={"SceneFile": {"yaml": scene_file.text}, "Run": sim.metadata()},
            fields=fields,
            overwrite=True,
        )
        written.append(path)

    snapshot()
    for t in times:
        sim.run(t)
        snapshot()
    return sim, written
