r"""Ensembles of runs on a ``dask.distributed`` cluster: :func:`sweep`.

A sweep is one run (a *member*) per point of a parameter grid, each in its own directory
with its diagnostics, maps and checkpoint, submitted as tasks to a Dask cluster: a
``LocalCluster`` sized to the machine by default, or any scheduler (an address such as
``tcp://host:8786``, a scheduler file, or a ``distributed.Client``; dask-jobqueue's
SLURM/PBS clusters work through the same client). Nothing of the cluster is sphastro's:
Dask schedules, moves work off a lost worker and reports.

Layout of the output directory ``DIR``::

    DIR/sweep.ecsv                one row per member (rewritten atomically as they end)
    DIR/sweep.json                the sweep's definition (a rerun must match it)
    DIR/planets/planet_*.hdf5     the relaxed planets, built once per (mass, N) and shared
    DIR/member_NNNN/              diagnostics.ecsv, maps.hdf5, checkpoint.hdf5 while
                                  running, result.ecsv when done

Faults
------
*A worker lost mid-member* (killed, out of memory, its node gone): the scheduler runs the
task again on another worker, which resumes the member from its last checkpoint
(written every ``checkpoint_every`` of wall time). A member whose worker dies more often
than Dask's ``distributed.scheduler.allowed-failures`` (3) is recorded as failed in the
table, its checkpoint kept; rerunning the sweep resumes it.

*A member that fails on its own* (parameters that give no collision, an unstable run)
is recorded with its error in the ``status`` and ``error`` columns; the others go on.

*Rerunning the same sweep* into the same directory resumes it: members with a
``result.ecsv`` are not run again (``retry_failed=True`` reruns the failed ones).

Threads
-------
Each member is one process-bound task whose Numba loops use ``threads_per_member``
threads. The default local cluster has ``W = min(members, cores)`` single-threaded
worker processes and gives each member ``cores // W`` threads, so that workers x threads
never exceed the cores. On another cluster a member takes ``cores // nthreads`` of its
worker's machine (``nthreads``: the worker's task slots) unless ``threads_per_member``
is given; start workers with ``--nthreads 1`` and as many per node as members should run
side by side.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import os
import time
import traceback
from collections.abc import Callable, Mapping
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.table import QTable

from .io.tables import atomic_path, write_table
from .parameters import Parameter

__all__ = ["sweep", "sweep_members", "run_member", "MEMBER_PARAMETERS", "SWEEP_TABLE"]

log = logging.getLogger("sphastro")

#: The gathered table of a sweep, in its output directory.
SWEEP_TABLE = "sweep.ecsv"
#: A member's own result, in its directory: its row of the sweep table.
RESULT_FILE = "result.ecsv"


def _collision_parameters() -> dict[str, Parameter]:
    """What a collision member takes: the collision builder's parameters, the planets'
    and the counts of ``sphastro collide``."""
    from .cli.collide import MASS_RATIO, N_PARTICLES, OPTIONS, TIME_BINS
    from .cli.planet import OPTIONS as PLANET_OPTIONS
    from .scenes.registry import BUILDERS

    planet = BUILDERS["planet"]
    params = {p.name: p for p in OPTIONS if p.name != "t_end"}
    params.update({name: planet.parameter(name) for name in PLANET_OPTIONS})
    for p in (MASS_RATIO, N_PARTICLES, TIME_BINS):
        params[p.name] = p
    return params


#: The parameters a collision sweep's grid (or ``fixed``) may set, by name.
MEMBER_PARAMETERS = _collision_parameters()


def _check_value(param: Parameter, value, what: str):
    try:
        return param.check(value, what)
    except (TypeError, ValueError, u.UnitsError) as exc:
        raise type(exc)(f"{what}: {exc}") from None


def sweep_members(grid: Mapping, fixed: Mapping | None = None,
                  parameters: Mapping[str, Parameter] | None = None) -> list[dict]:  # fmt: skip
    """The members of a grid: one dict of parameters per point of the Cartesian product
    of ``grid``'s value lists (in the order given, the last name varying fastest), each
    with ``fixed`` added.

    Raises
    ------
    ValueError, TypeError, astropy.units.UnitsError
        On an empty grid or value list, an unknown name, a name in both ``grid`` and
        ``fixed``, or a value its declaration refuses (named: ``grid['velocity'][1]``).
    """
    if not isinstance(grid, Mapping) or not grid:
        raise ValueError("grid: a non-empty mapping of parameter name -> list of values")
    fixed = dict(fixed or {})
    both = sorted(set(grid) & set(fixed))
    if both:
        raise ValueError(f"fixed: {both} also in the grid")
    out_grid = {}
    for name, values in grid.items():
        if isinstance(values, (str, bytes)) or not np.iterable(values):
            values = [values]
        values = list(values) if not isinstance(values, u.Quantity) else list(values.flatten())
        if not values:
            raise ValueError(f"grid[{name!r}]: no values")
        if parameters is not None:
            if name not in parameters:
                raise ValueError(f"grid: unknown parameter {name!r}; known: {sorted(parameters)}")
            values = [_check_value(parameters[name], v, f"grid[{name!r}][{k}]")
                      for k, v in enumerate(values)]  # fmt: skip
        kinds = {isinstance(v, u.Quantity) for v in values}
        if len(kinds) > 1:
            raise ValueError(f"grid[{name!r}]: all Quantities or all plain numbers, not both")
        out_grid[name] = values
    if parameters is not None:
        for name, value in fixed.items():
            if name not in parameters:
                raise ValueError(f"fixed: unknown parameter {name!r}; known: {sorted(parameters)}")
            fixed[name] = _check_value(parameters[name], value, f"fixed[{name!r}]")
    names = list(out_grid)
    return [{**dict(zip(names, combo, strict=True)), **fixed}
            for combo in itertools.product(*out_grid.values())]  # fmt: skip


# -- what a member runs (on a worker) ----------------------------------------------------


def _text(value) -> str:
    """A parameter value as text, for ``sweep.json`` (Quantities with their units)."""
    if isinstance(value, u.Quantity):
        return value.to_string()
    return repr(value.item() if isinstance(value, np.generic) else value)


def _definition(members: list[dict], extra: dict) -> dict:
    return {"members": [{k: _text(v) for k, v in m.items()} for m in members],
            **{k: v if isinstance(v, str) else _text(v) for k, v in extra.items()}}  # fmt: skip


def _set_threads(threads: int | None) -> int:
    """Numba threads for this member (within what this process may use)."""
    import numba

    if threads is None:
        threads = os.cpu_count() or 1
        try:
            from distributed import get_worker

            threads = max(1, threads // max(1, get_worker().state.nthreads))
        except (ImportError, ValueError, AttributeError):
            pass
    threads = int(min(max(1, threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(threads)
    return threads


def build_planet_file(path: str, options: dict, threads: int | None = None) -> str:
    """Relax a planet of ``options`` (:func:`sphastro.scenes.planet`'s arguments) into
    ``path``, unless an earlier member or sweep already did (a Dask task; returns
    ``path``)."""
    from .scenes import planet

    if Path(path).is_file():
        return path
    _set_threads(threads)
    planet(**options, progress=False).write(path)
    return path


def _planet_options(member: dict, n: int, mass) -> dict:
    from .cli.planet import OPTIONS

    opts = {k: member[k] for k in OPTIONS if k in member}
    opts.update(n_particles=int(n), mass=mass)
    return opts


def _counts(member: dict) -> tuple[int, int]:
    n = int(member.get("n_particles", MEMBER_PARAMETERS["n_particles"].default))
    q = float(member.get("mass_ratio", 1.0))
    n_t = int(round(n / (1 + q)))
    return n_t, n - n_t


def _planet_key(options: dict) -> str:
    text = json.dumps({k: _text(v) for k, v in sorted(options.items())})
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def _collision_row(run) -> dict:
    """The sweep-table values of a finished collision run."""
    from .diagnostics import bound_remnant, disk_mass

    sim = run.simulation
    d, units, p = run.diagnostics, sim.units, sim.particles
    gravity = sim.ctx.provider("potential")
    rem = bound_remnant(p, units.G, gravity.output_fields(p)["potential"])
    radius = float(units.to_code(sim.scene.parameters["target"]["radius"], "length", "radius")) \
        if "radius" in sim.scene.parameters.get("target", {}) else 1.0  # fmt: skip
    m = units.from_code_display
    total = float(p.masses.sum())
    return {
        "bound_mass": m(rem.mass, "mass"),
        "escaped_mass": m(total - rem.mass, "mass"),
        "disk_mass": m(disk_mass(p, units.G, rem, radius), "mass"),
        "energy_relative_change": float(d.meta["energy_relative_change"]),
        "angular_momentum_change": float(d.meta["angular_momentum_change_over_scale"]),
        "steps": int(sim.steps),
    }


def run_member(spec: dict, target: str | None = None, impactor: str | None = None) -> dict:
    """Run one member (a Dask task): resume it from its checkpoint if one exists, else
    start it; write its ``result.ecsv``; return its row. Never raises for a failure of
    the member itself: the row says ``status = "failed"`` with the error.

    Parameters
    ----------
    spec : dict
        ``index``, ``name``, ``directory``, ``parameters``, ``t_end``, ``threads``,
        ``checkpoint_every``, ``builder`` (``"collision"`` or a callable returning a
        Scene).
    target, impactor : str
        The planet files of a collision member.
    """
    from .runs import CHECKPOINT_NAME, resume_collision

    out = Path(spec["directory"])
    out.mkdir(parents=True, exist_ok=True)
    result = out / RESULT_FILE
    if result.is_file():
        return _read_row(result)
    t0 = time.perf_counter()
    row = {"member": spec["name"], **spec["parameters"]}
    threads = _set_threads(spec.get("threads"))
    checkpoint = out / CHECKPOINT_NAME
    resumed = checkpoint.is_file()
    try:
        if resumed:
            run = resume_collision(checkpoint)
        elif spec["builder"] == "collision":
            run = _start_collision(spec, target, impactor, out)
        else:
            run = _start_custom(spec, out)
        row.update(_collision_row(run) if spec["builder"] == "collision" else
                   _custom_row(run))  # fmt: skip
        checkpoint.unlink(missing_ok=True)
        row.update(status="ok", error="")
    except Exception as exc:  # a member's own failure is data, not the sweep's end
        log.debug("member %s failed:\n%s", spec["name"], traceback.format_exc())
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}")
    row.update(wall_time=(time.perf_counter() - t0) * u.s, threads=threads,
               resumed=bool(resumed))  # fmt: skip
    _write_row(result, row)
    return row


def _encode(obj):
    """Quantities as tagged ``{"quantity": [value, unit]}`` data, for Dask: its
    serialisation of containers turns a Quantity (an ndarray subclass) into a bare array,
    which would drop the units of ``t_end`` and of the results."""
    if isinstance(obj, u.Quantity):
        return {"quantity": [obj.value.tolist(), obj.unit.to_string()]}
    if isinstance(obj, dict):
        return {k: _encode(v) for k, v in obj.items()}
    return obj


def _decode(obj):
    """The inverse of :func:`_encode`."""
    if isinstance(obj, dict):
        if set(obj) == {"quantity"}:
            value, unit = obj["quantity"]
            return u.Quantity(value, unit)
        return {k: _decode(v) for k, v in obj.items()}
    return obj


def _member_task(spec: dict, builder, target: str | None = None,
                 impactor: str | None = None) -> dict:  # fmt: skip
    """:func:`run_member` as a Dask task: the spec and the row travel as plain data
    (:func:`_encode`), the builder as itself."""
    return _encode(run_member({**_decode(spec), "builder": builder}, target, impactor))


def _start_collision(spec, target_path, impactor_path, out: Path):
    from .runs import run_collision
    from .scenes import Planet, collision
    from .scenes.collision import PARAMETERS

    par = spec["parameters"]
    target = Planet.read(target_path)
    impactor = target if impactor_path == target_path else Planet.read(impactor_path)
    names = {p.name for p in PARAMETERS} - {"t_end", "parallel"}
    scene = collision(target, impactor, t_end=spec["t_end"],
                      **{k: v for k, v in par.items() if k in names})  # fmt: skip
    return run_collision(scene, time_bins=int(par.get("time_bins", 3)), output=out,
                         checkpoint_every=spec["checkpoint_every"], overwrite=True,
                         snapshot_every=spec.get("snapshot_every"), progress=False)  # fmt: skip


class _CustomRun:
    def __init__(self, simulation, diagnostics):
        self.simulation = simulation
        self.diagnostics = diagnostics


def _start_custom(spec, out: Path):
    from .outputs import Checkpoints, Diagnostics
    from .runs import CHECKPOINT_NAME
    from .simulation import Scene, Simulation

    scene = spec["builder"](**spec["parameters"])
    if not isinstance(scene, Scene):
        raise TypeError(f"builder: returned {type(scene).__name__}, not a Scene")
    diag = Diagnostics(out / "diagnostics.ecsv")
    sim = Simulation(scene, progress=False)
    sim.run(
        spec["t_end"],
        outputs=[diag, Checkpoints(out / CHECKPOINT_NAME, every_wall=spec["checkpoint_every"])],
    )
    return _CustomRun(sim, diag.table)


def _custom_row(run) -> dict:
    d = run.diagnostics
    row = {"energy_relative_change": float(d.meta.get("energy_relative_change", np.nan)),
           "steps": int(run.simulation.steps)}  # fmt: skip
    if "bound_mass" in d.colnames:
        row["bound_mass"] = d["bound_mass"][-1]
    return row


def _write_row(path: Path, row: dict) -> None:
    table = QTable()
    for k, v in row.items():
        table[k] = [v] if not isinstance(v, u.Quantity) else u.Quantity([v])
    write_table(table, path)


def _read_row(path: Path) -> dict:
    table = QTable.read(path, format="ascii.ecsv")
    row = {}
    for k in table.colnames:
        value = table[k][0]
        if value is np.ma.masked:  # an empty string column reads back masked
            value = ""
        elif not isinstance(value, u.Quantity) and hasattr(value, "item"):
            value = value.item()
        row[k] = value
    return row


# -- the client side ---------------------------------------------------------------------


def _client(client, n_members: int, threads_per_member: int | None, workers: int | None):
    """A Dask client: the one given, one connected to an address or scheduler file, or a
    new LocalCluster sized to the machine (then closed by the caller)."""
    from distributed import Client, LocalCluster

    if client is None:
        cores = os.cpu_count() or 1
        n = int(workers or max(1, min(n_members, cores // max(1, threads_per_member or 1))))
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=":0")  # fmt: skip
        threads = threads_per_member or max(1, cores // n)
        return Client(cluster), threads, True
    if isinstance(client, (str, os.PathLike)):
        text = str(client)
        if Path(text).is_file():
            return Client(scheduler_file=text), threads_per_member, True
        if "://" not in text and ":" not in text:
            raise ValueError(f"client: {text!r} is neither a scheduler address "
                             "(tcp://host:8786) nor a scheduler file")  # fmt: skip
        return Client(text), threads_per_member, True
    return client, threads_per_member, False


def _check_directory(out: Path, definition: dict) -> None:
    """Refuse a directory that holds another sweep."""
    path = out / "sweep.json"
    if path.is_file():
        old = json.loads(path.read_text())
        if old != definition:
            raise ValueError(
                f"output: {out} holds a different sweep (its sweep.json differs); choose "
                "another directory, or remove it to start again"
            )
        return
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(definition, indent=1))


def _table(rows: list[dict]) -> QTable:
    """The sweep table from the members' rows (pending members as NaN / empty)."""
    names: list[str] = []
    for r in rows:
        names += [k for k in r if k not in names]
    table = QTable()
    for name in names:
        values = [r.get(name) for r in rows]
        sample = next((v for v in values if v is not None), None)
        if isinstance(sample, u.Quantity):
            unit = sample.unit
            table[name] = u.Quantity([np.nan * unit if v is None else v.to(unit) for v in values])
        elif isinstance(sample, str):
            table[name] = [("" if v is None else v) for v in values]
        elif isinstance(sample, (bool, np.bool_)):
            table[name] = [bool(v) if v is not None else False for v in values]
        elif isinstance(sample, (int, np.integer)) and all(v is not None for v in values):
            table[name] = np.array(values, dtype=np.int64)
        else:
            table[name] = np.array([np.nan if v is None else v for v in values], dtype=float)
    return table


def sweep(
    builder: str | Callable = "collision",
    grid: Mapping | None = None,
    output: str | os.PathLike = "sweep_output",
    *,
    fixed: Mapping | None = None,
    t_end=20.0 * u.h,
    client=None,
    workers: int | None = None,
    threads_per_member: int | None = None,
    checkpoint_every=10.0 * u.min,
    snapshot_every=None,
    retry_failed: bool = False,
) -> QTable:
    """Run one member per grid point on a Dask cluster and gather their results.

    Parameters
    ----------
    builder : "collision" or callable
        ``"collision"``: two planets (relaxed once per mass and particle count, shared
        by the members) collided as ``sphastro collide`` does; the grid and ``fixed`` take
        :data:`MEMBER_PARAMETERS` (``impact_parameter``, ``velocity``, ``mass_ratio``,
        ``n_particles``, ``separation``, ``mass``, ``radius``, ``time_bins``, ...).
        A callable: ``builder(**parameters)`` returns a :class:`~sphastro.Scene`, run
        with diagnostics and checkpoints (it must be importable by the workers: a
        module-level function).
    grid : mapping of str to list
        Parameter name -> values; one member per combination.
    output : path
        The sweep's directory (see the module notes).
    fixed : mapping, optional
        Parameters shared by every member.
    t_end : Quantity
        End time of every member.
    client : distributed.Client or str, optional
        Where to run: None (a LocalCluster sized to the machine, closed at the end), a
        scheduler address (``tcp://host:8786``), a scheduler file, or a Client.
    workers : int, optional
        Worker processes of the default LocalCluster.
    threads_per_member : int, optional
        Numba threads of each member (see the module notes for the default).
    checkpoint_every : Quantity
        Wall time between a member's checkpoints (what a lost worker costs at most).
    snapshot_every : Quantity, optional
        Simulation time between a collision member's snapshots (none by default: the
        diagnostics and maps only).
    retry_failed : bool
        Run again the members a previous sweep recorded as failed.

    Returns
    -------
    QTable
        ``DIR/sweep.ecsv``: ``member``, the member's parameters (with units),
        ``bound_mass``, ``escaped_mass``, ``disk_mass`` (bound mass in orbits with
        periapsis beyond the target's radius), ``energy_relative_change`` (the largest
        :math:`|\\Delta E / E|`),
        ``angular_momentum_change`` (the largest change of :math:`|\\mathbf{L}|` over
        :math:`\\sum_i m_i |\\mathbf{r}_i||\\mathbf{v}_i|`, defined for head-on
        collisions too), ``steps``, ``wall_time``, ``threads``,
        ``resumed``, ``status`` (``ok``, ``failed`` or ``pending``) and ``error``.

    Raises
    ------
    ValueError, TypeError, astropy.units.UnitsError
        Before any work, for a bad grid or value (named), or a directory holding another
        sweep.
    """
    from distributed import as_completed

    from .budget import check_memory
    from .runs import CHECKPOINT_NAME

    if builder != "collision" and not callable(builder):
        raise TypeError(f"builder: 'collision' or a callable returning a Scene, got {builder!r}")
    params = MEMBER_PARAMETERS if builder == "collision" else None
    members = sweep_members(grid, fixed, params)
    t_end = Parameter("t_end", "time", None, minimum=0, strict=True).check(t_end, "sweep")
    checkpoint_every = Parameter("checkpoint_every", "time", None, minimum=0).check(
        checkpoint_every, "sweep")  # fmt: skip
    snapshot_every = Parameter("snapshot_every", "time", None, minimum=0, strict=True).check(
        snapshot_every, "sweep")  # fmt: skip
    if threads_per_member is not None and int(threads_per_member) < 1:
        raise ValueError(f"threads_per_member: must be >= 1, got {threads_per_member!r}")
    out = Path(output)
    builder_name = (
        builder if isinstance(builder, str) else f"{builder.__module__}.{builder.__qualname__}"
    )
    definition = _definition(members, {"builder": builder_name, "t_end": t_end,
                                       "snapshot_every": snapshot_every})  # fmt: skip
    refused = {}
    if builder == "collision":
        for k, m in enumerate(members):
            refused[k] = _refusal(m)
        # the members a local cluster runs side by side share this machine's memory
        side_by_side = 1
        if client is None:
            side_by_side = int(workers or min(len(members), os.cpu_count() or 1))
        n_max = max(int(m.get("n_particles", MEMBER_PARAMETERS["n_particles"].default))
                    for m in members)  # fmt: skip
        check_memory(side_by_side * n_max, "hydro_3d",
                     f"n_particles ({side_by_side} members side by side)")  # fmt: skip
    _check_directory(out, definition)

    rows, specs = [], []
    for k, m in enumerate(members):
        name = f"member_{k:04d}"
        spec = {"index": k, "name": name, "directory": str(out / name), "parameters": m,
                "t_end": t_end, "builder": builder, "snapshot_every": snapshot_every,
                "checkpoint_every": checkpoint_every}  # fmt: skip
        result = out / name / RESULT_FILE
        row = _read_row(result) if result.is_file() else None
        if row is not None and row.get("status") == "failed" and retry_failed:
            result.unlink()
            row = None
        if row is None and refused.get(k):  # recorded as failed, never submitted
            row = {"member": name, **m, "status": "failed", "error": refused[k]}
            result.parent.mkdir(parents=True, exist_ok=True)
            _write_row(result, row)
        rows.append(row if row is not None else {"member": name, **m, "status": "pending",
                                                 "error": ""})  # fmt: skip
        if row is None:
            specs.append(spec)
    write_table(_table(rows), out / SWEEP_TABLE)
    if not specs:
        log.info("sweep: all %d members of %s are done", len(members), out)
        return _table(rows)

    dask_client, threads, own = _client(client, len(specs), threads_per_member, workers)
    try:
        futures = _submit(dask_client, specs, builder, out, threads)
        log.info("sweep: %d members to run (%d done) on %s; dashboard %s", len(specs),
                 len(members) - len(specs), dask_client, dask_client.dashboard_link)  # fmt: skip
        for future in as_completed(futures):
            spec = futures[future]
            try:
                row = _decode(future.result())
            except Exception as exc:  # the task itself was lost (e.g. KilledWorker)
                row = {"member": spec["name"], **spec["parameters"], "status": "failed",
                       "error": f"{type(exc).__name__}: {exc}"}  # fmt: skip
                ckpt = Path(spec["directory"]) / CHECKPOINT_NAME
                row["error"] += f" (checkpoint kept: {ckpt})" if ckpt.is_file() else ""
            rows[spec["index"]] = row
            write_table(_table(rows), out / SWEEP_TABLE)
            log.info("sweep: %s %s", spec["name"], row.get("status"))
    finally:
        if own:
            cluster = getattr(dask_client, "cluster", None)
            dask_client.close()
            if cluster is not None:
                cluster.close()
    return _table(rows)


def _refusal(member: dict) -> str:
    """Why a collision member cannot run (checked before any work), or ''."""
    from .scenes.collision import check_geometry

    q = float(member.get("mass_ratio", 1.0))
    mass = member.get("mass", MEMBER_PARAMETERS["mass"].default)
    radius = member.get("radius", MEMBER_PARAMETERS["radius"].default)
    n_t, n_i = _counts(member)
    minimum = MEMBER_PARAMETERS["n_particles"].minimum
    if min(n_t, n_i) < minimum:
        return (f"ValueError: n_particles {n_t + n_i} at mass_ratio {q:g} give the impactor "
                f"{n_i} particles, fewer than {minimum:g}")  # fmt: skip
    try:
        check_geometry((mass, q * mass), (radius, radius), member.get("impact_parameter", 0.0),
                       member.get("velocity", 1.0), member.get("separation", 2.0))  # fmt: skip
    except (TypeError, ValueError, u.UnitsError) as exc:
        return f"{type(exc).__name__}: {exc}"
    return ""


def _submit(client, specs: list[dict], builder, out: Path, threads) -> dict:
    """Submit the planets (once each) and the members; the futures -> their specs."""
    planets: dict[str, object] = {}
    futures = {}
    for spec in specs:
        spec["threads"] = threads
        args = ()
        if builder == "collision":
            m = spec["parameters"]
            mass = m.get("mass", MEMBER_PARAMETERS["mass"].default)
            q = float(m.get("mass_ratio", 1.0))
            n_t, n_i = _counts(m)
            paths = []
            for n, mm in ((n_t, mass), (n_i, q * mass)):
                opts = _planet_options(m, n, mm)
                path = str(out / "planets" / f"planet_{_planet_key(opts)}.hdf5")
                if path not in planets:
                    (out / "planets").mkdir(parents=True, exist_ok=True)
                    planets[path] = client.submit(
                        build_planet_file, path, opts, threads, pure=False
                    )
                paths.append(path)
            args = (planets[paths[0]], planets[paths[1]])
        data = _encode({k: v for k, v in spec.items() if k != "builder"})
        future = client.submit(_member_task, data, builder, *args, pure=False)
        futures[future] = spec
    return futures
