r"""What a run writes, and when: one output schedule for every scene.

``Simulation(scene).run(t_end, outputs=[...])`` takes any list of these:

- :class:`Snapshots` -- SWIFT-style HDF5 snapshots (``every=5 * u.h`` or ``times=``);
- :class:`Diagnostics` -- a table of energies, momenta, angular momentum and bound
  mass (plus the scene's own columns), as an ECSV file rewritten atomically at every row;
- :class:`DensityMaps` -- projected (column) density maps;
- :class:`Checkpoints` -- the complete state every ``every_wall`` of wall time, from
  which :meth:`Simulation.resume <sphastro.Simulation.resume>` continues bit for bit.

The loop cuts its steps to land exactly on every output time. Times are Quantities (plain
numbers only in a dimensionless scene); each output checks its arguments when it is
made, before any work, and again against the scene's units when the run starts.

A new kind of output subclasses :class:`Output` (its :attr:`~Output.name` registers it,
for checkpoints), implements :meth:`~Output.write`, and keeps what a resumed run needs in
:meth:`~Output.state`.
"""

from __future__ import annotations

import logging
import time as _time
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.table import QTable

from .parameters import Parameter

__all__ = [
    "Output",
    "Snapshots",
    "Diagnostics",
    "DensityMaps",
    "Checkpoints",
    "Monitor",
    "OUTPUTS",
]

log = logging.getLogger("sphastro")

#: Output classes by :attr:`Output.name` (for checkpoints).
OUTPUTS: dict[str, type] = {}

#: The most output times one output may have (a typo such as ``every=1e-20 * u.h`` would
#: otherwise fill the disk or the memory).
MAX_OUTPUT_TIMES = 100_000

_EVERY = Parameter("every", "time", None, "interval between outputs", minimum=0, strict=True)
_WALL = Parameter("every_wall", "time", None, "wall time between checkpoints", minimum=0)


class Output:
    """Base class: an output on a schedule of simulation times.

    Parameters
    ----------
    every : Quantity, optional
        Interval: outputs at every multiple of it from the run's start to its end.
    times : Quantity array, optional
        Explicit output times (those within the run are used).
    count : int, optional
        This many times, evenly spaced from the run's start to its end (both included).
    """

    name = "output"
    #: Whether the run's end time is always an output time.
    at_end = False
    #: The keys of :meth:`config` that are paths (stored relative to a checkpoint).
    path_keys: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "name" in cls.__dict__:
            OUTPUTS[cls.name] = cls

    def __init__(self, every=None, *, times=None, count: int | None = None):
        self.every = _EVERY.check(every, self.name)
        if times is not None:
            if isinstance(times, u.Quantity):
                times = np.atleast_1d(times)
                _EVERY.check(times.max(), self.name)  # a time type; bounds checked later
            else:
                times = np.atleast_1d(np.asarray(times, dtype=float))
            if times.size == 0 or not np.all(
                np.isfinite(np.asarray(getattr(times, "value", times)))
            ):
                raise ValueError(f"{self.name}: times: must be finite, got {times!r}")
        self.times = times
        if count is not None and (isinstance(count, bool) or int(count) != count or count < 1):
            raise ValueError(f"{self.name}: count: must be an integer >= 1, got {count!r}")
        self.count = None if count is None else int(count)
        given = sum(x is not None for x in (self.every, times, count))
        if given > 1:
            raise ValueError(f"{self.name}: give one of every, times and count")
        self._times: np.ndarray | None = None
        self._next = 0

    # -- the schedule --------------------------------------------------------------------
    def start(self, sim, t_end: float) -> None:
        """Called by :meth:`Simulation.run` before the first step: fix the schedule in
        code units (kept as it is for a run resumed from a checkpoint)."""
        if self._times is not None:
            return
        t0 = sim.t
        tol = 1e-9 * max(abs(t_end), 1e-300)
        if self.every is not None:
            every = sim.scene.code_time(self.every, f"{self.name}: every")
            first = np.ceil((t0 - tol) / every)
            count = int(np.floor((t_end + tol) / every) - first) + 1
            self._check_count(count)
            times = (first + np.arange(max(count, 0))) * every
        elif self.times is not None:
            if isinstance(self.times, u.Quantity):
                times = np.array(
                    [sim.scene.code_time(t, f"{self.name}: times") for t in self.times]
                )
            else:
                times = np.array([sim.scene.code_time(float(t), f"{self.name}: times")
                                  for t in self.times])  # fmt: skip
            times = np.sort(times[(times >= t0 - tol) & (times <= t_end + tol)])
        elif self.count is not None:
            times = np.linspace(t0, t_end, self.count) if self.count > 1 else np.array([t_end])
        else:
            times = np.array([])
        if self.at_end and (times.size == 0 or abs(times[-1] - t_end) > tol):
            times = np.append(times, t_end)
        self._check_count(times.size)
        self._times = np.clip(times, t0, t_end)
        self._next = 0
        self.begin(sim)

    def _check_count(self, count: int) -> None:
        if count > MAX_OUTPUT_TIMES:
            raise ValueError(
                f"{self.name}: {count:g} output times in this run (more than "
                f"{MAX_OUTPUT_TIMES}); give a longer interval"
            )

    def next_time(self) -> float | None:
        """The next output time (code units), or None when none is left."""
        if self._times is None or self._next >= self._times.size:
            return None
        return float(self._times[self._next])

    def write(self, sim) -> None:
        """Write at the current output time (the loop calls it when ``sim.t`` reaches
        :meth:`next_time`); subclasses implement :meth:`record`."""
        self.record(sim)
        self._next += 1

    # -- what subclasses implement -------------------------------------------------------
    def begin(self, sim) -> None:
        """Called once when the schedule is fixed (a fresh run, not a resumed one)."""

    def record(self, sim) -> None:
        """Write this output for the simulation's current state."""

    def after_step(self, sim) -> None:
        """Called after every step (or cycle of individual steps)."""

    def finish(self, sim) -> None:
        """Called when the run ends (also when it stops early)."""

    def config(self) -> dict:
        """The constructor's arguments (paths as given), for checkpoints."""
        return {"every": self.every, "times": self.times, "count": self.count}

    @classmethod
    def from_config(cls, config: dict) -> Output:
        """The output rebuilt from :meth:`config`."""
        return cls(**config)

    def state(self) -> dict:
        """Everything a resumed run needs to carry on (schedule and what was written)."""
        return {"times": self._times, "next": self._next}

    def load_state(self, state: dict) -> None:
        self._times = None if state["times"] is None else np.asarray(state["times"], float)
        self._next = int(state["next"])


def _field_values(sim, names=None) -> dict[str, np.ndarray]:
    """The scene's modules' declared output fields: each module's defaults
    (``output_names``, else all it declares), or exactly those ``names``."""
    values: dict[str, np.ndarray] = {}
    for m in sim.modules:
        out = m.output_fields(sim.particles)
        default = getattr(m, "output_names", None) or [f.name for f in m.fields]
        for f in m.fields:
            wanted = f.name in default if names is None else f.name in names
            if wanted and f.name in out:
                values[f.name] = out[f.name]
    if names is not None:
        missing = sorted(set(names) - set(values))
        if missing:
            raise ValueError(f"snapshots: fields {missing}: no module of the scene writes them")
    return values


class Snapshots(Output):
    """SWIFT-style HDF5 snapshots ``DIRECTORY/PREFIX_NNNN.hdf5``.

    Each snapshot holds the particles, every field the scene's modules declare
    (:attr:`~sphastro.physics.PhysicsModule.fields`; or those named in ``fields``), the
    time and the run's metadata (software version, date, scene and module parameters
    with units). swiftsimio reads them (:func:`sphastro.io.read_snapshot` too).

    Parameters
    ----------
    directory : path
        Created if missing.
    every, times, count
        The schedule (see :class:`Output`).
    fields : list of str, optional
        The optional fields to write (default: each module's defaults).
    prefix : str
    overwrite : bool
        False (default): refuse to start if the directory already holds snapshots of
        this prefix. True: delete them first, so that a run's snapshots are always one
        set (never mixed with an older run's).
    """

    name = "snapshots"
    path_keys = ("directory",)

    def __init__(self, directory, every=None, *, times=None, count=None, fields=None,
                 prefix: str = "snapshot", overwrite: bool = False):  # fmt: skip
        super().__init__(every, times=times, count=count)
        self.directory = Path(directory)
        self.fields = None if fields is None else list(fields)
        if not isinstance(prefix, str) or not prefix or "/" in prefix:
            raise ValueError(f"snapshots: prefix: a file-name prefix, got {prefix!r}")
        self.prefix = prefix
        self.overwrite = bool(overwrite)
        self.written: list[str] = []

    def _existing(self) -> list[Path]:
        if not self.directory.is_dir():
            return []
        return sorted(self.directory.glob(f"{self.prefix}_[0-9][0-9][0-9][0-9].hdf5"))

    def begin(self, sim) -> None:
        old = self._existing()
        if old and not self.overwrite:
            raise FileExistsError(
                f"snapshots: {self.directory} already holds {len(old)} snapshot(s) "
                f"({old[0].name}, ...); pass overwrite=True to replace them as a set"
            )
        _field_values(sim, self.fields)  # unknown field names fail before any step
        self.directory.mkdir(parents=True, exist_ok=True)
        for f in old:
            f.unlink()
        self.written = []

    def record(self, sim) -> None:
        from .io.snapshots import write_snapshot

        path = self.directory / f"{self.prefix}_{self._next:04d}.hdf5"
        with sim.timers("io"):
            write_snapshot(
                path,
                sim.particles,
                sim.units,
                time=sim.t,
                box=sim.scene.box,
                parameters=sim.metadata(),
                fields=_field_values(sim, self.fields),
            )
        self.written.append(path.name)

    @property
    def files(self) -> list[Path]:
        """The snapshots this output has written, in order."""
        return [self.directory / name for name in self.written]

    def config(self) -> dict:
        return {**super().config(), "directory": str(self.directory), "fields": self.fields,
                "prefix": self.prefix, "overwrite": self.overwrite}  # fmt: skip

    def state(self) -> dict:
        return {**super().state(), "written": list(self.written)}

    def load_state(self, state: dict) -> None:
        super().load_state(state)
        self.written = list(state["written"])


class Diagnostics(Output):
    """A table of the run's global quantities over time (an astropy ``QTable``).

    Columns: ``time``, ``kinetic_energy``, ``internal_energy``, ``potential_energy``,
    ``total_energy``, ``momentum`` (magnitude of the total), ``angular_momentum`` (3D,
    magnitude), ``bound_mass`` (3D scenes with a gravitational potential: the largest
    bound remnant, :func:`sphastro.diagnostics.bound_remnant`), ``steps``,
    ``wall_time``, then the scene's own (:attr:`Scene.diagnostics
    <sphastro.Scene>`). Its meta holds the largest relative changes of energy and
    angular momentum, the software version, date and the run's metadata.

    Parameters
    ----------
    path : path, optional
        ECSV file, rewritten (atomically) at every row, so a crash leaves a readable
        table of the rows so far. None: kept in memory only (:attr:`table`).
    every, times, count
        The schedule (see :class:`Output`); the run's end is always a row. Default:
        ``count=81`` (every 1/80 of the run).
    bound_mass : bool
        Compute the bound mass (an iterative search per row).
    """

    name = "diagnostics"
    at_end = True
    path_keys = ("path",)

    def __init__(self, path=None, every=None, *, times=None, count=None,
                 bound_mass: bool = True):  # fmt: skip
        if every is None and times is None and count is None:
            count = 81
        super().__init__(every, times=times, count=count)
        self.path = None if path is None else Path(path)
        self.bound_mass = bool(bound_mass)
        self.rows: list[dict] = []
        self._columns: dict | None = None

    def begin(self, sim) -> None:
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rows = []

    def record(self, sim) -> None:
        from .diagnostics import angular_momentum, bound_remnant

        p = sim.particles
        e = sim._energy_code()
        row = {
            "time": sim.t,
            "kinetic_energy": e["kinetic"],
            "internal_energy": e["internal"],
            "potential_energy": e["potential"],
            "total_energy": e["total"],
            "momentum": float(np.linalg.norm(p.momentum())),
        }
        if p.dim == 3:
            row["angular_momentum"] = float(np.linalg.norm(angular_momentum(p)))
            gravity = sim.ctx.provider("potential")
            if self.bound_mass and gravity is not None:
                pot = gravity.output_fields(p)["potential"]
                row["bound_mass"] = bound_remnant(p, gravity.G, pot).mass
        row["steps"] = sim.steps
        row["wall_time"] = sim.wall_time
        for name, fn in sim.scene.diagnostics.items():
            value = fn(sim)
            row[name] = value
        self.rows.append(row)
        self._sim = sim
        if self.path is not None:
            from .io.tables import write_table

            with sim.timers("diagnostics"):
                write_table(self.table, self.path)

    @property
    def table(self) -> QTable:
        """The rows so far as a QTable with units (floats in a dimensionless scene)."""
        sim = getattr(self, "_sim", None)
        table = QTable()
        if not self.rows or sim is None:
            return table
        units = sim.units
        physical = {"time": "time", "kinetic_energy": "energy", "internal_energy": "energy",
                    "potential_energy": "energy", "total_energy": "energy",
                    "momentum": "momentum", "angular_momentum": "angular momentum",
                    "bound_mass": "mass"}  # fmt: skip
        for name in self.rows[0]:
            values = [row.get(name, np.nan) for row in self.rows]
            if name in physical:
                col = units.from_code_display(np.asarray(values, dtype=float), physical[name])
            elif name == "steps":
                col = np.asarray(values, dtype=np.int64)
            elif name == "wall_time":
                col = np.asarray(values, dtype=float) * u.s
            elif isinstance(values[0], u.Quantity):
                col = u.Quantity(values)
            else:
                col = np.asarray(values)
            table[name] = col
        table.meta.update(self.summary())
        table.meta["run"] = sim.metadata()
        return table

    def summary(self) -> dict:
        """Largest relative changes over the rows so far: ``energy_relative_change``
        (of the total energy, relative to its first value) and, in 3D,
        ``angular_momentum_relative_change``."""
        out = {}
        e = np.array([row["total_energy"] for row in self.rows])
        if e.size and e[0] != 0:
            out["energy_relative_change"] = float(np.max(np.abs(e - e[0])) / abs(e[0]))
        if self.rows and "angular_momentum" in self.rows[0]:
            ang = np.array([row["angular_momentum"] for row in self.rows])
            out["angular_momentum_relative_change"] = (
                float(np.max(np.abs(ang - ang[0])) / ang[0]) if ang[0] > 0 else None
            )
        return out

    def config(self) -> dict:
        return {**super().config(), "path": None if self.path is None else str(self.path),
                "bound_mass": self.bound_mass}  # fmt: skip

    def state(self) -> dict:
        names = list(self.rows[0]) if self.rows else []
        cols = {}
        for name in names:
            values = [row[name] for row in self.rows]
            if isinstance(values[0], u.Quantity):
                cols[name] = u.Quantity(values)
            else:
                cols[name] = np.asarray(values)
        return {**super().state(), "columns": names, "rows": cols}

    def load_state(self, state: dict) -> None:
        super().load_state(state)
        names, cols = state["columns"], state["rows"]
        n = len(cols[names[0]]) if names else 0
        self.rows = [
            {k: (cols[k][i] if isinstance(cols[k], u.Quantity) else cols[k][i].item())
             for k in names}
            for i in range(n)
        ]  # fmt: skip


class DensityMaps(Output):
    r"""Projected (column) density maps along z, :math:`\Sigma(x, y) = \int \rho\, dz`,
    the SPH kernel integrated over each pixel line of sight.

    Parameters
    ----------
    path : path, optional
        An HDF5 file written at the end of the run (datasets ``maps``, ``times``,
        ``extent``, with units in attributes). None: in memory only (:attr:`maps`).
    every, times, count
        The schedule (see :class:`Output`); default ``count=6``.
    extent : Quantity
        Half-width of the square maps.
    centre : Quantity, optional
        (x, y) of the maps' centre; the origin by default.
    pixels : int
    """

    name = "density_maps"
    path_keys = ("path",)

    def __init__(self, path=None, every=None, *, times=None, count=None, extent,
                 centre=None, pixels: int = 200):  # fmt: skip
        if every is None and times is None and count is None:
            count = 6
        super().__init__(every, times=times, count=count)
        self.path = None if path is None else Path(path)
        self.extent = Parameter("extent", "length", None, minimum=0, strict=True).check(
            extent, self.name
        )
        self.centre = centre
        if isinstance(pixels, bool) or int(pixels) != pixels or not 1 <= pixels <= 10_000:
            raise ValueError(f"{self.name}: pixels: an integer in [1, 10000], got {pixels!r}")
        self.pixels = int(pixels)
        self.maps: list = []

    def begin(self, sim) -> None:
        if sim.particles.dim < 2:
            raise ValueError("density_maps: needs 2 or 3 dimensions")
        self.maps = []

    def _code_geometry(self, sim):
        spec = Parameter("extent", "length", None)
        extent = spec.to_code(self.extent, sim.units, self.name)
        if self.centre is None:
            centre = (0.0, 0.0)
        else:
            centre = tuple(spec.to_code(c, sim.units, self.name) for c in self.centre)
        return extent, centre

    def record(self, sim) -> None:
        from .diagnostics import projected_density

        extent, centre = self._code_geometry(sim)
        kernel = sim.ctx.provider("kernel")
        with sim.timers("density_maps"):
            img = projected_density(
                sim.particles,
                extent=extent,
                pixels=self.pixels,
                centre=centre,
                kernel_id=0 if kernel is None else kernel.kid,
            )
        units = sim.units
        time = units.from_code_display(sim.t, "time")
        image = units.from_code_display(img, "surface density")
        if isinstance(time, u.Quantity):
            time = time.to(u.h)
        self.maps.append((time, image))
        self._extent_q = units.from_code_display(extent, "length")

    def finish(self, sim) -> None:
        if self.path is None or not self.maps:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        write_maps(self.path, self.maps, self._extent_q)

    def config(self) -> dict:
        return {**super().config(), "path": None if self.path is None else str(self.path),
                "extent": self.extent, "centre": self.centre, "pixels": self.pixels}  # fmt: skip

    def state(self) -> dict:
        out = super().state()
        if self.maps:
            out["map_times"] = u.Quantity([t for t, _ in self.maps]) if isinstance(
                self.maps[0][0], u.Quantity) else np.array([t for t, _ in self.maps])  # fmt: skip
            out["map_images"] = u.Quantity([m for _, m in self.maps]) if isinstance(
                self.maps[0][1], u.Quantity) else np.array([m for _, m in self.maps])  # fmt: skip
            out["map_extent"] = self._extent_q
        return out

    def load_state(self, state: dict) -> None:
        super().load_state(state)
        self.maps = []
        if "map_times" in state:
            self.maps = list(zip(state["map_times"], state["map_images"], strict=True))
            self._extent_q = state["map_extent"]


def write_maps(path, maps, extent) -> None:
    """Write ``(time, image)`` maps and their half-width to HDF5, atomically: datasets
    ``times``, ``maps`` and ``extent``, each with its unit in a ``unit`` attribute (the
    file of :class:`DensityMaps` and of :func:`sphastro.analysis.analyse`)."""
    import h5py

    from .io.tables import atomic_path

    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        times = [t for t, _ in maps]
        imgs = [m for _, m in maps]
        dt = f.create_dataset(
            "times", data=np.array([float(getattr(t, "value", t)) for t in times])
        )
        dt.attrs["unit"] = str(getattr(times[0], "unit", ""))
        dm = f.create_dataset(
            "maps", data=np.array([np.asarray(getattr(m, "value", m)) for m in imgs])
        )
        dm.attrs["unit"] = str(getattr(imgs[0], "unit", ""))
        de = f.create_dataset("extent", data=float(getattr(extent, "value", extent)))
        de.attrs["unit"] = str(getattr(extent, "unit", ""))


class Checkpoints(Output):
    """The run's complete state in one HDF5 file, rewritten (atomically) every
    ``every_wall`` of wall time or every ``every_steps`` steps, between two steps.

    :meth:`Simulation.resume(path) <sphastro.Simulation.resume>` then ``.run()``
    continues the run with all its outputs, bit for bit as if it had not stopped (also
    after a SIGKILL mid-write: the earlier checkpoint stays intact). The paths of the
    other outputs are stored relative to the checkpoint's directory when they lie in it,
    so a run directory can be moved or copied and resumed there.

    Parameters
    ----------
    path : path
    every_wall : Quantity
        Wall time between checkpoints (default 10 min); 0: after every step.
    every_steps : int, optional
        Instead, once this many steps have passed since the last one (a cycle of
        individual time steps counts its sub-steps).
    """

    name = "checkpoints"
    path_keys = ("path",)

    def __init__(self, path, *, every_wall=10 * u.min, every_steps: int | None = None):
        super().__init__()
        self.path = Path(path)
        if every_steps is not None:
            if isinstance(every_steps, bool) or int(every_steps) != every_steps or every_steps < 1:
                raise ValueError(
                    f"checkpoints: every_steps: a positive integer, got {every_steps!r}"
                )
            every_wall = None
        self.every_steps = None if every_steps is None else int(every_steps)
        wall = _WALL.check(every_wall, self.name)
        if wall is not None and not isinstance(wall, u.Quantity):
            raise TypeError(
                f"checkpoints: every_wall: a time Quantity (e.g. 10 * u.min), got {every_wall!r}"
            )
        self.every_wall = wall
        self._last = _time.perf_counter()

    def begin(self, sim) -> None:
        if not self.path.parent.is_dir():
            raise FileNotFoundError(f"checkpoints: directory {self.path.parent} does not exist")
        self._last = _time.perf_counter()

    def start(self, sim, t_end: float) -> None:
        self._t_end = t_end
        self._last_steps = sim.steps
        if self._times is None:
            self._times = np.array([])
            self.begin(sim)
        self._last = _time.perf_counter()

    def after_step(self, sim) -> None:
        if sim.t >= self._t_end * (1 - 1e-12) and self._t_end > 0:
            return  # the run is over: nothing to resume
        if self.every_steps is not None:
            # (A cycle of individual time steps advances several steps at once.)
            due = sim.steps - self._last_steps >= self.every_steps
        else:
            now = _time.perf_counter()
            due = now - self._last >= float(self.every_wall.to_value(u.s))
        if due:
            self._last_steps = sim.steps
            with sim.timers("checkpoint"):
                sim.save_checkpoint(self.path)
            self._last = _time.perf_counter()

    def config(self) -> dict:
        return {"path": str(self.path), "every_wall": self.every_wall,
                "every_steps": self.every_steps}  # fmt: skip


class Monitor(Output):
    """Call a function of the simulation on a schedule: a measurement, or a stopping
    criterion (the function calls :meth:`Simulation.stop <sphastro.Simulation.stop>`).
    What a relaxation or a convergence study watches; not stored in checkpoints.

    Parameters
    ----------
    function : callable
        ``function(sim)``; its return values are kept in :attr:`values`.
    every, times, count
        The schedule (see :class:`Output`).
    """

    name = "monitor"

    def __init__(self, function, every=None, *, times=None, count=None):
        if not callable(function):
            raise TypeError(f"monitor: function: expected a callable, got {function!r}")
        super().__init__(every, times=times, count=count)
        self.function = function
        self.values: list = []
        self.times_written: list[float] = []

    def begin(self, sim) -> None:
        self.values = []
        self.times_written = []

    def record(self, sim) -> None:
        self.times_written.append(sim.t)
        self.values.append(self.function(sim))

    def config(self) -> dict:
        raise TypeError("monitor: a Monitor (a Python function) cannot be checkpointed")


def output_class(name: str) -> type:
    """The output class registered under ``name``."""
    if name not in OUTPUTS:
        import importlib

        importlib.import_module("sphastro.runs")  # the collision's own outputs
    try:
        return OUTPUTS[name]
    except KeyError:
        raise ValueError(f"unknown output {name!r}; known: {sorted(OUTPUTS)}") from None


def output_from_config(name: str, config: dict) -> Output:
    """An output rebuilt from :meth:`Output.config` (for checkpoints)."""
    return output_class(name).from_config(config)
