"""Checkpoints: the complete state of a run in one versioned HDF5 file, never a pickle.

A checkpoint is data, not objects: nothing in a file is executed when it is read. It
holds

- ``/`` attributes: ``format`` (``"sphastro-checkpoint"``), ``format_version``
  (:data:`CHECKPOINT_VERSION`), the sphastro version and the date it was written;
- ``units``, ``box``: the unit system and the domain;
- ``particles``: every per-particle array (code units), ``particles/fields/*`` included;
- ``scene``: its name, end time, start time and parameters (JSON, Quantities as
  ``{"value", "unit"}``);
- ``physics/NN``: each module's registry name (:data:`sphastro.physics.base.MODULES`),
  its parameters as given (JSON) and its :meth:`~sphastro.physics.PhysicsModule.state`;
- ``simulation``: time, step counters, the integrator's derivatives, the initial energy
  and momentum, the timers and the individual-time-step state;
- ``run``: the target of the run in progress, and each output's name, parameters and
  :meth:`~sphastro.outputs.Output.state` (paths relative to the checkpoint's
  directory where they lie in it).

:func:`read_checkpoint` rebuilds the scene from the registry and the stored parameters,
sets every module up, then restores its state instead of evaluating it, so the run
continues bit for bit. A file that is not an HDF5 sphastro checkpoint of this version (a
pickle, say, or a truncated file) is refused with a clear error before anything in it is
used. Files are written atomically (a temporary name, then a rename).
"""

from __future__ import annotations

import json
import os
from datetime import datetime, timezone
from pathlib import Path

import astropy.units as u
import h5py
import numpy as np

from .tables import atomic_path

__all__ = ["write_checkpoint", "read_checkpoint", "CHECKPOINT_FORMAT", "CHECKPOINT_VERSION"]

#: The format tag stored in every checkpoint; a reader refuses any other file.
CHECKPOINT_FORMAT = "sphastro-checkpoint"
#: The format version; a reader refuses another version with a message saying which.
CHECKPOINT_VERSION = 2

_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


# -- values as JSON (Quantities with their units) -----------------------------------------
def to_json(value) -> str:
    """``value`` (dicts, lists, numbers, strings, None, Quantities, arrays) as JSON."""
    return json.dumps(_encode(value))


def from_json(text: str):
    """The inverse of :func:`to_json`."""
    return _decode(json.loads(text))


def _encode(obj):
    if isinstance(obj, u.Quantity):
        return {"__quantity__": _encode(obj.value), "unit": obj.unit.to_string()}
    if isinstance(obj, dict):
        return {str(k): _encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_encode(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return {"__array__": obj.tolist(), "dtype": str(obj.dtype)}
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    raise TypeError(f"cannot store {type(obj).__name__} {obj!r} in a checkpoint")


def _decode(obj):
    if isinstance(obj, dict):
        if "__quantity__" in obj:
            return u.Quantity(_decode(obj["__quantity__"]), u.Unit(obj["unit"]))
        if "__array__" in obj:
            return np.asarray(obj["__array__"], dtype=obj["dtype"])
        return {k: _decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode(v) for v in obj]
    return obj


# -- dicts of arrays and values as HDF5 groups -----------------------------------------
def _write_state(group: h5py.Group, state: dict) -> None:
    """Arrays as datasets (Quantity arrays with a ``unit`` attribute), everything else
    as JSON attributes; nested dicts as subgroups."""
    for key, value in state.items():
        if isinstance(value, dict):
            _write_state(group.create_group(key), value)
        elif isinstance(value, u.Quantity) and not value.isscalar:
            dset = group.create_dataset(key, data=value.value)
            dset.attrs["unit"] = value.unit.to_string()
        elif isinstance(value, np.ndarray):
            group.create_dataset(key, data=value)
        else:
            group.attrs[key] = to_json(value)


def _read_state(group: h5py.Group) -> dict:
    out = {key: from_json(text) for key, text in group.attrs.items()}
    for key, item in group.items():
        if isinstance(item, h5py.Group):
            out[key] = _read_state(item)
        else:
            data = item[()]
            out[key] = (
                u.Quantity(data, u.Unit(item.attrs["unit"])) if "unit" in item.attrs else data
            )
    return out


def _relative(path, base: Path):
    """``path`` relative to ``base`` when it lies inside it (else absolute)."""
    if path is None:
        return None
    p = Path(path).resolve()
    try:
        return str(p.relative_to(base.resolve()))
    except ValueError:
        return str(p)


# -- writing -----------------------------------------------------------------------------
def write_checkpoint(path: str | os.PathLike, sim) -> Path:
    """Write the complete state of ``sim`` (and of its run in progress) to ``path``.

    Parameters
    ----------
    path : path
        Destination; an earlier checkpoint there is replaced only once the new one is
        complete, so a crash while writing leaves the earlier one intact.
    sim : Simulation

    Returns
    -------
    Path
    """
    from .. import __version__

    path = Path(path)
    base = path.parent
    scene, p = sim.scene, sim.particles
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = CHECKPOINT_FORMAT
        f.attrs["format_version"] = CHECKPOINT_VERSION
        f.attrs["sphastro_version"] = __version__
        f.attrs["date"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
        _write_state(f.create_group("units"), scene.units.state())
        box = f.create_group("box")
        box["lo"], box["size"], box["periodic"] = scene.box.lo, scene.box.size, scene.box.periodic
        part = f.create_group("particles")
        for name in ("positions", "velocities", "masses", "internal_energy", "ids"):
            part[name] = getattr(p, name)
        if p.smoothing_length is not None:
            part["smoothing_length"] = p.smoothing_length
        fields = part.create_group("fields")
        for name, values in p.fields.items():
            fields[name] = values
        sc = f.create_group("scene")
        sc.attrs["name"] = to_json(scene.name)
        sc.attrs["t_end"] = to_json(scene.t_end_code)
        sc.attrs["start_time"] = to_json(scene.start_time_code)
        sc.attrs["parameters"] = to_json(scene.parameters)
        sc.attrs["diagnostics"] = to_json(sorted(scene.diagnostics))
        phys = f.create_group("physics")
        for k, m in enumerate(sim.modules):
            g = phys.create_group(f"{k:02d}")
            g.attrs["name"] = m.name
            g.attrs["config"] = to_json(m.config())
            _write_state(g.create_group("state"), m.state())
        s = f.create_group("simulation")
        for key, value in {
            "time": sim.t,
            "steps": sim.steps,
            "particle_updates": sim.particle_updates,
            "time_bins": sim.time_bins,
            "bin_underflows": sim.bin_underflows,
            "resort": sim.resort,
            "resorts": sim.resorts,
            "sorted_builds": sim._sorted_builds,
            "step_limits": sim.step_limits,
            "acceleration_factor": sim.acceleration_factor,
            "wall_time": sim.wall_time,
            "progress": sim.progress,
            "initial_energy": sim.initial_energy,
            "dt_last": sim.ctx.dt_last,
        }.items():
            s.attrs[key] = to_json(value)
        s["initial_momentum"] = sim.initial_momentum
        s["acceleration"] = sim.derivs.acceleration
        rates = s.create_group("rates")
        for name, values in sim.derivs.rates.items():
            rates[name] = values
        _write_state(s.create_group("timers"), sim.timers.state())
        run = f.create_group("run")
        if sim._run is not None:
            run.attrs["t_end"] = to_json(sim._run["t_end"])
            run.attrs["max_steps"] = to_json(sim._run["max_steps"])
            outs = run.create_group("outputs")
            for k, o in enumerate(sim._run["outputs"]):
                g = outs.create_group(f"{k:02d}")
                cfg = o.config()
                for key in o.path_keys:
                    cfg[key] = _relative(cfg[key], base)
                g.attrs["name"] = o.name
                g.attrs["config"] = to_json(cfg)
                _write_state(g.create_group("state"), o.state())
        _list_members(f)
        f.flush()
    return path


_MEMBERS = "members"


def _groups(f: h5py.File) -> list:
    """The file's root and every group in it."""
    groups = [f]
    f.visititems(lambda name, obj: groups.append(obj) if isinstance(obj, h5py.Group) else None)
    return groups


def _list_members(f: h5py.File) -> None:
    """Record in every group what it holds, so that a reader can tell a part removed
    since (a module's state, a particle field, an output) from one never written."""
    for g in _groups(f):
        g.attrs[_MEMBERS] = to_json(sorted(g))


def _check_members(f: h5py.File) -> None:
    """Raise KeyError naming the first part a group lists but does not hold (nothing to
    check in a checkpoint of sphastro 0.2.0, which wrote no lists)."""
    if _MEMBERS not in f.attrs:
        return
    for g in _groups(f):
        if _MEMBERS not in g.attrs:
            raise KeyError(f"{g.name} attribute {_MEMBERS}")
        for name in from_json(g.attrs[_MEMBERS]):
            if name not in g:
                raise KeyError(f"{g.name.rstrip('/')}/{name}")


# -- reading -----------------------------------------------------------------------------
def _open(path: Path) -> h5py.File:
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    with open(path, "rb") as fh:
        signature = fh.read(8)
    if signature != _HDF5_SIGNATURE:
        raise ValueError(
            f"{path}: not a sphastro checkpoint (not an HDF5 file; sphastro checkpoints "
            "are HDF5 since format 2, and a pickle is never read)"
        )
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ValueError(f"{path}: corrupt or truncated checkpoint ({exc})") from None
    fmt = f.attrs.get("format")
    if isinstance(fmt, bytes):
        fmt = fmt.decode()
    if fmt != CHECKPOINT_FORMAT:
        f.close()
        raise ValueError(f"{path}: an HDF5 file, but not a sphastro checkpoint")
    version = int(f.attrs.get("format_version", -1))
    if version != CHECKPOINT_VERSION:
        f.close()
        raise ValueError(
            f"{path}: checkpoint format {version}; this sphastro reads format {CHECKPOINT_VERSION}"
        )
    return f


def read_checkpoint(path: str | os.PathLike):
    """The :class:`~sphastro.Simulation` stored in a checkpoint, ready to continue.

    Parameters
    ----------
    path : path

    Returns
    -------
    Simulation
        Its ``run()`` without arguments continues the run in progress with its outputs.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ValueError
        If the file is not a complete sphastro checkpoint of this version (a pickle, a
        truncated or corrupt file, a missing group), naming what is wrong.
    """
    path = Path(path)
    try:
        with _open(path) as f:
            return _rebuild(f, path)
    except KeyError as exc:
        raise ValueError(f"{path}: incomplete checkpoint (missing {exc})") from None
    except (TypeError, ValueError) as exc:
        if str(exc).startswith(str(path)):
            raise
        raise ValueError(f"{path}: invalid checkpoint ({exc})") from None


def _rebuild(f: h5py.File, path: Path):
    from ..outputs import output_from_config
    from ..particles import Box, Particles
    from ..physics.base import MODULES
    from ..simulation import Scene, Simulation
    from ..units import UnitSystem

    units = UnitSystem.from_state(_read_state(f["units"]))
    box = Box(f["box/lo"][()], f["box/size"][()], f["box/periodic"][()].astype(bool))
    _check_members(f)
    part = f["particles"]
    particles = Particles(
        part["positions"][()],
        part["velocities"][()],
        part["masses"][()],
        part["internal_energy"][()],
        part["smoothing_length"][()] if "smoothing_length" in part else None,
        part["ids"][()],
        {name: part["fields"][name][()] for name in part["fields"]},
    )
    modules = []
    for key in sorted(f["physics"]):
        g = f["physics"][key]
        name = g.attrs["name"]
        if name not in MODULES:
            raise ValueError(f"{path}: unknown physics module {name!r}")
        modules.append(MODULES[name].from_config(from_json(g.attrs["config"])))
    sc = f["scene"].attrs
    t_end = from_json(sc["t_end"])
    start = from_json(sc["start_time"])
    scene = Scene(
        particles,
        modules,
        units,
        box=box,
        name=from_json(sc["name"]),
        t_end=None if t_end is None else units.from_code(t_end, "time"),
        parameters=from_json(sc["parameters"]),
        time=units.from_code(start, "time"),
    )
    _scene_diagnostics(scene, from_json(sc["diagnostics"]))
    s = f["simulation"]
    attrs = {k: from_json(v) for k, v in s.attrs.items()}
    module_states = [_read_state(f["physics"][key]["state"]) for key in sorted(f["physics"])]
    derivs = {"acceleration": s["acceleration"][()],
              "rates": {k: s["rates"][k][()] for k in s["rates"]}}  # fmt: skip
    timers = _read_state(s["timers"])

    def restore(sim):
        sim.t = float(attrs["time"])
        sim.ctx.time = sim.t
        sim.ctx.dt_last = float(attrs["dt_last"])
        for m, state in zip(sim.modules, module_states, strict=True):
            m.load_state(state)
        sim.derivs.acceleration[...] = derivs["acceleration"]
        for k, values in derivs["rates"].items():
            sim.derivs.rates[k][...] = values

    sim = Simulation(
        scene,
        acceleration_factor=float(attrs["acceleration_factor"]),
        progress=bool(attrs["progress"]),
        sort=False,
        time_bins=int(attrs["time_bins"]),
        _state=restore,
    )
    sim.steps = int(attrs["steps"])
    sim.particle_updates = int(attrs["particle_updates"])
    # (A checkpoint from before re-sorting existed continues without it.)
    sim.resort = bool(attrs.get("resort", False))
    sim.resorts = int(attrs.get("resorts", 0))
    sim._sorted_builds = int(attrs.get("sorted_builds", 0))
    sim.step_limits = {k: int(v) for k, v in attrs.get("step_limits", {}).items()}
    if sim.scheduler is not None:
        sim.scheduler.bin_underflows = int(attrs["bin_underflows"])
    sim.wall_time = float(attrs["wall_time"])
    sim.initial_energy = attrs["initial_energy"]
    sim.initial_momentum = s["initial_momentum"][()]
    sim.timers.load_state(timers)
    run = f["run"]
    if "t_end" in run.attrs:
        outputs = []
        base = path.parent
        for key in sorted(run["outputs"]):
            g = run["outputs"][key]
            o = output_from_config(g.attrs["name"], _resolve(g.attrs, base))
            o.load_state(_read_state(g["state"]))
            outputs.append(o)
        sim._run = {"t_end": from_json(run.attrs["t_end"]), "outputs": outputs,
                    "max_steps": from_json(run.attrs["max_steps"])}  # fmt: skip
    return sim


def _resolve(attrs, base: Path) -> dict:
    """An output's stored config with its relative paths resolved against ``base``."""
    from ..outputs import output_class

    cfg = from_json(attrs["config"])
    for key in output_class(attrs["name"]).path_keys:
        if cfg.get(key) is not None and not Path(cfg[key]).is_absolute():
            cfg[key] = str(base / cfg[key])
    return cfg


def _scene_diagnostics(scene, names: list[str]) -> None:
    """Re-attach a scene's diagnostic columns, which are functions of its parameters
    (the collision's planet separation), from the builder that made them."""
    if not names:
        return
    from ..scenes import scene_diagnostics

    scene.diagnostics.update(scene_diagnostics(scene, names))
