"""Driving a collision run: the loop with diagnostics, snapshots and the reference orbit.

:func:`run_collision` advances a :func:`~sphastro.scenes.collision` scene, and every
``diagnostics_every`` records a row of energies, momenta, the largest bound remnant and
the separation of the two planets' centres of mass beside the point-mass orbit that
rebound (IAS15) integrates from the same initial conditions. It writes SWIFT-style
snapshots every ``snapshot_every`` and keeps projected density maps at six times.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.table import QTable

from .core.render import project
from .diagnostics import angular_momentum, bound_remnant, centre_of_mass
from .simulation import Scene, Simulation

__all__ = ["CollisionRun", "run_collision", "resume_collision", "projected_density"]


def projected_density(
    particles, *, extent: float, pixels: int = 200, centre=(0.0, 0.0), kernel_id: int = 0
) -> np.ndarray:
    """Column density (code units) seen along z over a square of side ``2 extent``."""
    x, h = particles.positions, particles.smoothing_length
    pixel = 2.0 * extent / pixels
    return project(
        np.ascontiguousarray(x[:, 0]),
        np.ascontiguousarray(x[:, 1]),
        particles.masses,
        h,
        kernel_id,
        centre[0] - extent,
        centre[1] - extent,
        pixel,
        pixels,
        pixels,
    )


@dataclass
class CollisionRun:
    """What :func:`run_collision` returns.

    Attributes
    ----------
    simulation : Simulation
    diagnostics : QTable
        One row per output time (see :func:`run_collision`).
    maps : list of (time Quantity, 2D array Quantity)
        Projected density at six times.
    extent : Quantity
        Half-width of the maps.
    snapshots : list of Path
    extra : dict
        The ``extra`` given to :func:`run_collision` (kept through checkpoints).
    """

    simulation: Simulation
    diagnostics: QTable
    maps: list = field(default_factory=list)
    extent: u.Quantity | None = None
    snapshots: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)


def _reference_orbit(scene: Scene, times: np.ndarray) -> np.ndarray:
    """Separations of the two point masses that rebound integrates with IAS15, up to
    contact; NaN after it (point masses on a head-on orbit would meet at r = 0, where
    IAS15 grinds to a halt, and the comparison means nothing after contact anyway)."""
    from .reference.rebound_gravity import simulation

    par = scene.parameters
    mt, mi = par["mass_target"], par["mass_impactor"]
    x_rel = np.asarray(par["initial_relative_position"])
    v_rel = np.asarray(par["initial_relative_velocity"])
    f = np.array([-mi / (mt + mi), mt / (mt + mi)])
    sim, _, _ = simulation(
        f[:, None] * x_rel,
        np.array([mt, mi]),
        softening=0.0,
        G=scene.units.G,
        velocities=f[:, None] * v_rel,
    )
    sim.integrator = "ias15"
    sim.integrator.epsilon = 1e-10
    out = np.full(len(times), np.nan)
    for k, t in enumerate(times):
        sim.integrate(t, exact_finish_time=1)
        a, b = sim.particles[0], sim.particles[1]
        out[k] = float(np.sqrt((b.x - a.x) ** 2 + (b.y - a.y) ** 2 + (b.z - a.z) ** 2))
        if out[k] < par["contact_distance"]:
            break
    return out


def run_collision(
    scene: Scene,
    *,
    t_end: float | None = None,
    diagnostics_every: float | None = None,
    snapshot_every: float | None = None,
    output: str | Path | None = None,
    n_maps: int = 6,
    map_extent: float = 4.0,
    progress=None,
    overwrite: bool = True,
    checkpoint: str | Path | None = None,
    checkpoint_every_seconds: float | None = None,
    extra: dict | None = None,
    time_bins: int = 3,
) -> CollisionRun:
    """Run a collision scene with diagnostics, snapshots and maps.

    Parameters
    ----------
    scene : Scene
        From :func:`sphastro.scenes.collision`.
    t_end : float, optional
        End time, code units (default: the scene's).
    diagnostics_every : float, optional
        Interval between diagnostics rows, code units (default t_end / 80).
    snapshot_every : float, optional
        Interval between snapshots, code units; none are written if omitted or if
        ``output`` is None.
    output : path, optional
        Directory for ``snapshot_NNNN.hdf5`` files.
    n_maps : int
        Number of projected-density maps, evenly spaced from 0 to t_end.
    map_extent : float
        Half-width of the maps, in target radii (code lengths).
    progress : bool or None
        Progress bar.
    overwrite : bool
        Replace existing snapshots in ``output``.
    checkpoint : path, optional
        Write the run's complete state here (the simulation and this loop's rows, maps,
        snapshot list and next output time) at the first output time after each
        ``checkpoint_every_seconds`` of wall time; :func:`resume_collision` continues
        from it with the same outputs.
    checkpoint_every_seconds : float, optional
        Wall time between checkpoints (required with ``checkpoint``; 0: at every output).
    extra : dict, optional
        Picklable data stored in the checkpoints and handed back as
        :attr:`CollisionRun.extra` (the ``sphastro collide`` command keeps its options
        there).
    time_bins : int
        Levels of individual time steps (:class:`~sphastro.Simulation`'s
        ``time_bins``; 0: one global step). The default 3 lets particles step up to 8
        times longer than the shortest step: on the default collision it needs 60% of
        the force evaluations of one global step (see docs/planets.rst).

    Returns
    -------
    CollisionRun
        Its ``diagnostics`` table has columns ``time`` (h), ``kinetic_energy``,
        ``internal_energy``, ``potential_energy``, ``total_energy`` (J), ``momentum``
        (kg m/s, magnitude), ``angular_momentum`` (kg m^2/s, magnitude),
        ``bound_mass`` (M_jup), ``separation`` and ``separation_rebound`` (R_jup, centres
        of mass of the two planets and of rebound's point masses); its meta holds the
        energy and angular-momentum changes, the largest pre-contact separation error,
        the ejected mass and the run's metadata (timers).
    """
    t_end = scene.t_end if t_end is None else float(t_end)
    if t_end is None or not np.isfinite(t_end) or t_end <= 0:
        raise ValueError(f"t_end: must be a positive time, got {t_end!r}")
    diagnostics_every = t_end / 80 if diagnostics_every is None else float(diagnostics_every)
    if not np.isfinite(diagnostics_every) or diagnostics_every <= 0:
        raise ValueError(f"diagnostics_every: must be positive, got {diagnostics_every!r}")
    if snapshot_every is not None and (not np.isfinite(snapshot_every) or snapshot_every <= 0):
        raise ValueError(f"snapshot_every: must be positive, got {snapshot_every!r}")
    if checkpoint is not None and not (
        checkpoint_every_seconds is not None
        and np.isfinite(checkpoint_every_seconds)
        and checkpoint_every_seconds >= 0
    ):
        raise ValueError(
            "checkpoint_every_seconds: a finite wall time >= 0 is needed with checkpoint, "
            f"got {checkpoint_every_seconds!r}"
        )
    out = None if output is None else Path(output)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    sim = Simulation(scene, progress=progress, time_bins=time_bins)

    times = {0.0}
    k = 1
    while k * diagnostics_every < t_end * (1 - 1e-9):
        times.add(k * diagnostics_every)
        k += 1
    times.add(t_end)
    map_times = np.linspace(0.0, t_end, n_maps) if n_maps else np.array([])
    snap_times = []
    if snapshot_every is not None and out is not None:
        snap_times = list(np.arange(0.0, t_end * (1 + 1e-9), snapshot_every))
    times |= set(map_times.tolist()) | set(snap_times)
    loop = {
        "times": np.array(sorted(times)),
        "map_times": map_times,
        "snap_times": np.array(snap_times),
        "t_end": t_end,
        "out": out,
        "map_extent": map_extent,
        "overwrite": overwrite,
        "next": 0,
        "rows": [],
        "maps": [],
        "snaps": [],
        "wall_time_s": 0.0,
        "checkpoint": None if checkpoint is None else Path(checkpoint),
        "checkpoint_every_seconds": checkpoint_every_seconds,
        "extra": dict(extra or {}),
    }
    return _collision_loop(sim, loop)


def resume_collision(path: str | Path, *, progress=None) -> CollisionRun:
    """Continue a :func:`run_collision` from its checkpoint, to the same outputs.

    Parameters
    ----------
    path : path
        The ``checkpoint`` of the interrupted run; it goes on writing checkpoints there.
    progress : bool, optional
        Override the progress-bar setting of the stored run.

    Returns
    -------
    CollisionRun
        As the uninterrupted run would have returned it (bit-for-bit the same particles
        and diagnostics; only wall times differ).

    Raises
    ------
    FileNotFoundError, ValueError
        Missing, truncated or foreign checkpoint.
    """
    from .io.checkpoint import read_checkpoint

    state = read_checkpoint(path, "collision")
    sim, loop = state["simulation"], state["loop"]
    if progress is not None:
        sim.progress = bool(progress)
    loop["checkpoint"] = Path(path)
    # Snapshots written after the checkpoint by the interrupted run are this run's own.
    loop["overwrite"] = True
    return _collision_loop(sim, loop)


def _collision_loop(sim: Simulation, loop: dict) -> CollisionRun:
    """The output loop of :func:`run_collision`, from output ``loop["next"]`` on."""
    from .io.checkpoint import write_checkpoint

    scene, p, units = sim.scene, sim.particles, sim.scene.units
    n_t = int(scene.parameters["n_target"])
    gravity = next(m for m in sim.modules if m.name == "self_gravity")
    times, map_times, snap_times = loop["times"], loop["map_times"], loop["snap_times"]
    t_end, out, map_extent = loop["t_end"], loop["out"], loop["map_extent"]
    rows, maps, snaps = loop["rows"], loop["maps"], loop["snaps"]
    kg, jl = units.unit_of("mass"), units.unit_of("length")
    t_wall = t_checkpoint = _time.perf_counter()
    while loop["next"] < len(times):
        t = times[loop["next"]]
        if t > sim.time:
            sim.run(t)
        target = p.ids < n_t
        xt, _ = centre_of_mass(p, target)
        xi, _ = centre_of_mass(p, ~target)
        e = sim.energy()
        rem = bound_remnant(p, units.G, gravity.output_fields(p)["potential"])
        rows.append(
            (
                sim.time,
                e["kinetic"],
                e["internal"],
                e["potential"],
                e["total"],
                np.linalg.norm(p.momentum()),
                np.linalg.norm(angular_momentum(p)),
                rem.mass,
                np.linalg.norm(xi - xt),
                sim.steps,
            )
        )
        if np.any(np.isclose(t, map_times, rtol=0, atol=1e-9 * t_end)):
            img = projected_density(p, extent=map_extent, kernel_id=sim.modules[0].kid)
            maps.append(((t * units.time).to(u.h), img * (kg / jl**2)))
        if out is not None and np.any(np.isclose(t, snap_times, rtol=0, atol=1e-9 * t_end)):
            from .io.snapshots import write_snapshot

            path = out / f"snapshot_{len(snaps):04d}.hdf5"
            fields = {
                "density": p.fields["density"],
                "pressure": p.fields["pressure"],
                "potential": gravity.output_fields(p)["potential"],
            }
            with sim.timers("io"):
                write_snapshot(
                    path,
                    p,
                    units,
                    time=sim.time,
                    parameters=sim.metadata(),
                    fields=fields,
                    overwrite=loop["overwrite"],
                )
            snaps.append(path)
        loop["next"] += 1
        now = _time.perf_counter()
        if (
            loop["checkpoint"] is not None
            and loop["next"] < len(times)
            and now - t_checkpoint >= loop["checkpoint_every_seconds"]
        ):
            loop["wall_time_s"] += now - t_wall
            t_wall = t_checkpoint = now
            with sim.timers("checkpoint"):
                write_checkpoint(loop["checkpoint"], "collision", {"simulation": sim, "loop": loop})
    wall = loop["wall_time_s"] + _time.perf_counter() - t_wall
    cols = np.array(rows)
    sep = cols[:, 8]
    ref = _reference_orbit(scene, cols[:, 0])
    contact = scene.parameters["contact_distance"]
    pre = np.nan_to_num(ref) > contact  # before the point masses reach contact distance
    pre &= np.cumsum(~pre) == 0
    err = np.abs(sep[pre] - ref[pre]) / ref[pre]
    e_unit = units.unit_of("energy")
    table = QTable()
    table["time"] = (cols[:, 0] * units.time).to(u.h)
    for j, name in enumerate(("kinetic", "internal", "potential", "total"), start=1):
        table[f"{name}_energy"] = (cols[:, j] * e_unit).to(u.J)
    table["momentum"] = (cols[:, 5] * units.unit_of("momentum")).to(u.kg * u.m / u.s)
    table["angular_momentum"] = (cols[:, 6] * units.unit_of("angular momentum")).to(
        u.kg * u.m**2 / u.s
    )
    table["bound_mass"] = (cols[:, 7] * kg).to(u.M_jup)
    table["separation"] = (sep * jl).to(u.R_jup)
    table["separation_rebound"] = (ref * jl).to(u.R_jup)
    table["steps"] = cols[:, 9].astype(np.int64)
    e0 = cols[0, 4]
    l0 = cols[0, 6]
    final = bound_remnant(p, units.G, gravity.output_fields(p)["potential"])
    speed = np.linalg.norm(p.velocities - final.velocity, axis=1)
    ejected = ~final.members
    table.meta.update(
        {
            "energy_relative_change": float(np.max(np.abs(cols[:, 4] - e0)) / abs(e0)),
            "angular_momentum_relative_change": (
                float(np.max(np.abs(cols[:, 6] - l0)) / l0) if l0 > 0 else None
            ),
            "angular_momentum_change_over_scale": float(
                np.max(np.abs(cols[:, 6] - l0))
                / np.sum(
                    p.masses
                    * np.linalg.norm(p.positions, axis=1)
                    * np.linalg.norm(p.velocities, axis=1)
                )
            ),
            "max_precontact_separation_error": float(err.max()) if err.size else None,
            "precontact_rows": int(pre.sum()),
            "ejected_mass_fraction": float(p.masses[ejected].sum() / p.masses.sum()),
            "max_ejecta_speed_km_s": float(
                (speed[ejected].max() * units.unit_of("velocity")).to_value(u.km / u.s)
                if ejected.any()
                else 0.0
            ),
            "wall_time_s": wall,
            "run": sim.metadata(),
        }
    )
    return CollisionRun(sim, table, maps, (map_extent * jl).to(u.R_jup), snaps, dict(loop["extra"]))
