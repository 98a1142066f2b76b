"""Scenes as YAML files: initial conditions, physics, end time and outputs.

A scene file (see ``examples/scenes/``)::

    name: sod
    initial_conditions:          # a builder and its arguments ...
      builder: shock_tube
      n_particles: 400
    #  snapshot: start.hdf5      # ... or a snapshot to start from
    physics:                     # optional with a builder: replaces its modules
      hydro: {eos: 1.4, kernel: cubic}
    t_end: 0.2                   # "20 h"; a plain number only in a dimensionless scene
    output:
      directory: sod_output
      snapshot_every: 0.05
      diagnostics_every: 0.01    # optional: DIRECTORY/diagnostics.ecsv

Builders come from :data:`sphastro.scenes.registry.BUILDERS`, physics modules from
:data:`sphastro.physics.base.MODULES`; both parse their parameters by their declarations
(:class:`~sphastro.parameters.Parameter`), with the one rule for bare numbers: a
dimensional value is written with its unit (``"0.05 R_jup"``, ``"1 h"``), a plain number
only in a dimensionless scene, as 0, or where the declaration says what it means. A
module's parameters not given in the file are those of the builder's module of the same
name (so ``hydro: {courant: 0.3}`` keeps the builder's equation of state and kernel).

Everything is checked when the file is read (:func:`read_scene_file`), before any work:
its size and number of YAML nodes (an alias bomb is refused at once), unknown keys,
builders, arguments and modules, and every value. Each error names the file and the key
(``FILE: physics.hydro.courant: must be <= 1, got 2.0``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path

import astropy.units as u
import numpy as np

from ..parameters import Parameter
from ..physics.base import MODULES
from ..simulation import Scene
from .registry import BUILDERS, PlanetArguments, require_unit, textual

__all__ = [
    "SceneFile",
    "SceneFileError",
    "read_scene_file",
    "run_scene_file",
    "TOP_KEYS",
    "OUTPUT_KEYS",
    "MAX_FILE_BYTES",
    "MAX_NODES",
]

#: The largest scene file read (bytes): a scene file is a short mapping.
MAX_FILE_BYTES = 1_000_000
#: The most YAML nodes (mappings, lists, scalars, counting each alias use) a file may
#: hold; a "billion laughs" alias bomb passes this bound at once and is refused.
MAX_NODES = 10_000


class SceneFileError(ValueError):
    """A scene file that cannot be run; the message names the file and the key."""


#: Top-level keys, with what each holds (also rendered in the docs).
TOP_KEYS = {
    "name": "the scene's name (default: the file's stem)",
    "initial_conditions": "builder: NAME and its arguments, or snapshot: FILE (relative "
    "to the scene file)",
    "physics": "modules in evaluation order, each with its parameters (a mapping); "
    "replaces the builder's modules; needed with a snapshot",
    "t_end": "end time (default: the builder's)",
    "output": "where and when to write (see below)",
}
# fmt: off
_T_END = Parameter("t_end", "time", None, "end time", minimum=0, strict=True,
                   example="20 * u.h")
#: The ``output`` section's keys.
OUTPUT = (
    Parameter("directory", None, "NAME_output", "output directory (relative to the working "
              "directory; the command line's --output overrides it)", kind="string"),
    Parameter("snapshot_every", "time", None, "time between snapshots DIRECTORY/"
              "snapshot_NNNN.hdf5 (written at 0, every interval and at t_end; at 0 and "
              "t_end only if omitted)", minimum=0, strict=True, example="1 * u.h"),
    Parameter("diagnostics_every", "time", None, "time between rows of DIRECTORY/"
              "diagnostics.ecsv (none if omitted)", minimum=0, strict=True,
              example="10 * u.min"),
)
OUTPUT_KEYS = tuple(p.name for p in OUTPUT)
# fmt: on
_OUTPUT = {p.name: p for p in OUTPUT}


def _modules() -> dict:
    """The physics modules by name (the registry filled as sphastro.physics imports)."""
    return MODULES


@dataclass
class SceneFile:
    """A checked scene file (nothing built yet).

    Attributes
    ----------
    path : Path
    text : str
        The YAML as written (recorded in the scene's parameters, so in every snapshot).
    name : str
    builder : str or None
        Builder name (:data:`~sphastro.scenes.registry.BUILDERS`), or None when starting
        from ``snapshot``.
    arguments : dict
        Builder arguments, parsed by their declarations.
    snapshot : Path or None
    physics : dict or None
        Module name to its parsed parameters, in the file's order; None: the builder's
        own modules.
    t_end : Quantity, float or None
    directory : Path
    snapshot_every, diagnostics_every : Quantity, float or None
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
    snapshot_every: object = None
    diagnostics_every: object = None

    def error(self, key: str, message: str) -> SceneFileError:
        return SceneFileError(f"{self.path}: {key}: {message}")

    # -- building -----------------------------------------------------------------------
    def build(self) -> Scene:
        """Build the scene: initial conditions, then the listed physics (if any).

        Raises
        ------
        SceneFileError
            Whatever the builder, a module or the scene refuses, naming the key.
        """
        if self.snapshot is not None:
            from ..io.snapshots import read_snapshot

            snap = read_snapshot(self.snapshot)
            particles, units, box = snap.to_particles(), snap.units, snap.box
            old_physics, params, diagnostics, t_end = [], {}, {}, None
            start = snap.time  # the run goes on from the snapshot's time
        else:
            try:
                built = BUILDERS[self.builder].build(**self.arguments)
            except (TypeError, ValueError, RuntimeError, OSError, u.UnitsError) as exc:
                message = str(exc)
                m = re.match(r"^(\w+): ", message)
                if m and m.group(1) in BUILDERS[self.builder].names:
                    raise self.error(f"initial_conditions.{m.group(1)}",
                                     message[m.end():]) from None  # fmt: skip
                raise self.error("initial_conditions", message) from None
            particles, units, box = built.particles, built.units, built.box
            old_physics, params = built.physics, dict(built.parameters)
            diagnostics, t_end = built.diagnostics, built.t_end
            start = built.time
        physics = old_physics
        if self.physics is not None:
            physics = [self._module(name, given, old_physics) for name, given in
                       self.physics.items()]  # fmt: skip
        if self.t_end is not None:
            t_end = self.t_end
        params["scene_file"] = {"path": str(self.path), "yaml": self.text}
        try:
            return Scene(particles, physics, units, box=box, name=self.name, t_end=t_end,
                         parameters=params, diagnostics=diagnostics, time=start)  # fmt: skip
        except (TypeError, ValueError, u.UnitsError) as exc:
            raise SceneFileError(f"{self.path}: {self._relabel(str(exc))}") from None

    def _module(self, name: str, given: dict, old_physics):
        """A module from its parsed parameters; those not given are the builder's."""
        cls = _modules()[name]
        old = next((m for m in old_physics if m.name == name), None)
        config = {**(old.config() if old is not None else {}), **given}
        try:
            return cls.from_config(config)
        except (TypeError, ValueError, u.UnitsError) as exc:
            raise SceneFileError(f"{self.path}: {self._relabel(str(exc))}") from None

    def _relabel(self, message: str) -> str:
        """``hydro: h_max: ...`` (a module's message) as ``physics.hydro.h_max: ...``."""
        names = list(self.physics or {}) or list(_modules())
        m = re.match(r"^(\w+): (\w+): ", message)
        if m and m.group(1) in names:
            return f"physics.{m.group(1)}.{m.group(2)}: {message[m.end() :]}"
        m = re.match(r"^(\w+): ", message)
        if m and m.group(1) in names:
            return f"physics.{m.group(1)}: {message[m.end() :]}"
        return message

    def outputs(self, scene: Scene, directory=None, *, overwrite: bool = False) -> list:
        """The run's outputs: :class:`~sphastro.outputs.Snapshots` (at 0, every
        ``snapshot_every`` and at ``t_end``) and, with ``diagnostics_every``,
        :class:`~sphastro.outputs.Diagnostics` in ``DIRECTORY/diagnostics.ecsv``."""
        from ..outputs import MAX_OUTPUT_TIMES, Diagnostics, Snapshots

        out = Path(directory) if directory is not None else self.directory
        if scene.t_end_code is None:
            raise self.error("t_end", "needed (the builder sets no end time)")
        t0, t_end = scene.start_time_code, scene.t_end_code
        times = [t0, t_end]
        if self.snapshot_every is not None:
            dt = self._code_time(scene, self.snapshot_every, "output.snapshot_every")
            count = (t_end - t0) / dt * (1 + 1e-9) + 1
            if count > MAX_OUTPUT_TIMES:
                raise self.error("output.snapshot_every", f"{count:.4g} snapshots (more than "
                                 f"{MAX_OUTPUT_TIMES}); give a longer interval")  # fmt: skip
            n = int(count - 1)
            times = [t0 + k * dt for k in range(n + 1)]
            if not np.isclose(times[-1], t_end, rtol=1e-9, atol=0):
                times.append(t_end)
        outputs = [Snapshots(out, times=scene.units.from_code(np.array(times), "time"),
                             overwrite=overwrite)]  # fmt: skip
        if self.diagnostics_every is not None:
            self._code_time(scene, self.diagnostics_every, "output.diagnostics_every")
            outputs.append(Diagnostics(out / "diagnostics.ecsv", every=self.diagnostics_every))
        return outputs

    def _code_time(self, scene: Scene, value, key: str) -> float:
        try:
            return float(scene.code_time(value, key.rsplit(".", 1)[-1]))
        except (TypeError, ValueError, u.UnitsError) as exc:
            raise SceneFileError(f"{self.path}: output.{exc}") from None


# -- reading ----------------------------------------------------------------------------
def _too_many_nodes(doc, limit: int) -> bool:
    """Whether ``doc`` holds more than ``limit`` nodes, counting each use of an alias
    (stops as soon as it passes the limit, so a bomb is counted in no time)."""
    stack, count = [doc], 0
    while stack:
        obj = stack.pop()
        count += 1
        if count > limit:
            return True
        if isinstance(obj, dict):
            stack.extend(obj.keys())
            stack.extend(obj.values())
        elif isinstance(obj, (list, tuple)):
            stack.extend(obj)
    return False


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
                f"{path}: {key}{k}: unknown {what}; choose from {', '.join(map(str, allowed))}"
            )


def _strip(message: str, owner: str, name: str) -> str:
    """A parameter's message without its own label (the caller puts the full key)."""
    for prefix in (f"{owner}: {name}: ", f"{name}: ", f"{owner}: "):
        if message.startswith(prefix):
            return message[len(prefix) :]
    return message


def _parse_each(parse, raw: dict, key: str, path) -> dict:
    """``parse({name: value}, key)`` for each entry, errors naming ``key.name``."""
    out = {}
    for name, value in raw.items():
        try:
            out.update(parse({name: value}, key))
        except (TypeError, ValueError, OSError, u.UnitsError) as exc:
            message = textual(_strip(str(exc), key, name))
            raise SceneFileError(f"{path}: {key}.{name}: {message}") from None
    return out


def _parse_value(param: Parameter, value, key: str, path, units: str | None):
    try:
        parsed = replace(param, name=key).parse(value, "")
        if units == "physical":
            require_unit(replace(param, name=key), parsed)
    except (TypeError, ValueError, u.UnitsError) as exc:
        raise SceneFileError(f"{path}: {textual(str(exc))}") from None
    return parsed


def _builder_arguments(builder: str, args: dict, path) -> dict:
    spec = BUILDERS[builder]
    _check_keys(args, spec.names, "initial_conditions.", path, f"argument of {builder}")
    args = dict(args)
    if builder == "collision":
        for body in ("target", "impactor"):
            if body in args:
                args[body] = _planet_spec(args[body], f"initial_conditions.{body}", path)
        if "target" not in args:
            raise SceneFileError(f"{path}: initial_conditions.target: needed (a planet "
                                 "snapshot or the arguments of planet)")  # fmt: skip
    return _parse_each(partial(spec.parse, complete=False), args, "initial_conditions", path)


def _planet_spec(spec, key: str, path):
    """A collision body: a snapshot path (relative to the scene file) or planet args."""
    if isinstance(spec, str):
        p = Path(spec) if Path(spec).is_absolute() else Path(path).parent / spec
        if not p.is_file():
            raise SceneFileError(f"{path}: {key}: {p}: no such planet snapshot")
        return p
    spec = _mapping(spec, key, path)
    planet = BUILDERS["planet"]
    _check_keys(spec, planet.names, f"{key}.", path, "argument of planet")
    return PlanetArguments(_parse_each(partial(planet.parse, complete=False), spec, key, path))


def _physics(listed, path, units: str | None) -> dict:
    modules = _modules()
    listed = _mapping(listed, "physics", path)
    if not listed:
        raise SceneFileError(f"{path}: physics: lists no module")
    physics = {}
    for name, params in listed.items():
        if name not in modules:
            raise SceneFileError(f"{path}: physics.{name}: unknown physics module; choose "
                                 f"from {', '.join(modules)}")  # fmt: skip
        cls = modules[name]
        params = _mapping(params, f"physics.{name}", path)
        _check_keys(params, [p.name for p in cls.PARAMETERS], f"physics.{name}.", path,
                    "parameter")  # fmt: skip
        parsed = _parse_each(cls.parse_config, params, f"physics.{name}", path)
        if units == "physical":
            for p in cls.PARAMETERS:
                if p.name in parsed:
                    try:
                        require_unit(p, parsed[p.name])
                    except TypeError as exc:
                        raise SceneFileError(f"{path}: physics.{name}.{exc}") from None
        physics[name] = parsed
    return physics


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
        A file over :data:`MAX_FILE_BYTES` or :data:`MAX_NODES`, malformed YAML, an
        unknown key, builder, argument or module, a bad value (a quantity of the wrong
        physical type, a plain number where a unit is needed); the message names the file
        and the key.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such scene file")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise SceneFileError(f"{path}: {size} bytes; a scene file is at most "
                             f"{MAX_FILE_BYTES} bytes")  # fmt: skip
    text = path.read_text()
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SceneFileError(f"{path}: malformed YAML: {exc}") from None
    except RecursionError:
        raise SceneFileError(f"{path}: malformed YAML: nested too deeply") from None
    if _too_many_nodes(doc, MAX_NODES):
        raise SceneFileError(f"{path}: more than {MAX_NODES} YAML nodes (aliases counted "
                             "at each use); a scene file is a short mapping")  # fmt: skip
    doc = _mapping(doc, "(top level)", path)
    _check_keys(doc, list(TOP_KEYS), "", path)
    ic = _mapping(doc.get("initial_conditions"), "initial_conditions", path)
    builder = ic.get("builder")
    snapshot = ic.get("snapshot")
    if (builder is None) == (snapshot is None):
        raise SceneFileError(
            f"{path}: initial_conditions: give either 'builder' (one of "
            f"{', '.join(BUILDERS)}) or 'snapshot' (a file)"
        )
    args: dict = {}
    units = None
    if builder is not None:
        if builder not in BUILDERS:
            raise SceneFileError(
                f"{path}: initial_conditions.builder: unknown builder {builder!r}; choose "
                f"from {', '.join(BUILDERS)}"
            )
        args = _builder_arguments(builder, {k: v for k, v in ic.items() if k != "builder"}, path)
        units = BUILDERS[builder].units
    else:
        _check_keys(ic, ("snapshot",), "initial_conditions.", path)
        snapshot = Path(str(snapshot))
        if not snapshot.is_absolute():
            snapshot = path.parent / snapshot
        if not snapshot.is_file():
            raise SceneFileError(f"{path}: initial_conditions.snapshot: {snapshot}: no such file")
    physics = None
    if "physics" in doc:
        physics = _physics(doc["physics"], path, units)
    elif snapshot is not None:
        raise SceneFileError(f"{path}: physics: needed when starting from a snapshot")
    t_end = None
    if doc.get("t_end") is not None:
        t_end = _parse_value(_T_END, doc["t_end"], "t_end", path, units)
    if snapshot is not None and t_end is None:
        raise SceneFileError(f"{path}: t_end: needed when starting from a snapshot")
    out = _mapping(doc.get("output"), "output", path)
    _check_keys(out, OUTPUT_KEYS, "output.", path)
    every = {}
    for key in ("snapshot_every", "diagnostics_every"):
        if out.get(key) is not None:
            every[key] = _parse_value(_OUTPUT[key], out[key], f"output.{key}", path, units)
    name = str(doc.get("name", path.stem))
    directory = out.get("directory", f"{name}_output")
    if not isinstance(directory, str) or not directory:
        raise SceneFileError(f"{path}: output.directory: expected a path, got {directory!r}")
    # Relative to the working directory, like the other commands' --output.
    return SceneFile(path, text, name, builder, args, snapshot, physics, t_end,
                     Path(directory), **every)  # fmt: skip


def run_scene_file(scene_file: SceneFile, *, output=None, overwrite: bool = False,
                   progress=None):  # fmt: skip
    """Build and run a scene file: the scene, its outputs (:meth:`SceneFile.outputs`),
    and one :meth:`Simulation.run <sphastro.Simulation.run>`.

    Each snapshot holds the run's metadata, the scene file's text among the scene's
    parameters (``scene_parameters:scene_file:yaml``).

    Parameters
    ----------
    scene_file : SceneFile
        From :func:`read_scene_file`.
    output : path, optional
        Overrides ``output.directory``.
    overwrite : bool
        Replace existing snapshots (as a set); otherwise refuse, before any work.
    progress : bool, optional

    Returns
    -------
    (Simulation, list of Path)
        The finished simulation and the snapshots written.
    """
    from ..outputs import Snapshots
    from ..simulation import Simulation

    out = Path(output) if output is not None else scene_file.directory
    existing = sorted(out.glob("snapshot_[0-9][0-9][0-9][0-9].hdf5")) if out.is_dir() else []
    if existing and not overwrite:
        raise FileExistsError(
            f"{existing[0]} (and {len(existing) - 1} more) exist(s); pass --overwrite "
            "(overwrite=True) to replace, or choose another output directory"
        )
    scene = scene_file.build()
    outputs = scene_file.outputs(scene, out, overwrite=overwrite)
    sim = Simulation(scene, progress=progress)
    sim.run(outputs=outputs)
    snaps = next(o for o in outputs if isinstance(o, Snapshots))
    return sim, snaps.files
