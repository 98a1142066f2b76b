"""A collision run: the collision scene plus its standard list of outputs.

:func:`run_collision` is a convenience, not a second loop: it builds the outputs a
collision study wants and calls :meth:`Simulation.run <sphastro.Simulation.run>` once.

- :class:`CollisionDiagnostics` -- :class:`~sphastro.outputs.Diagnostics` plus the
  separation of the two planets beside the point-mass orbit that rebound (IAS15)
  integrates from the same initial conditions, the ejected mass and the ejecta speed;
- :class:`~sphastro.outputs.DensityMaps` at six times;
- :class:`~sphastro.outputs.Snapshots` and :class:`~sphastro.outputs.Checkpoints` when a
  directory is given.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.table import QTable

from .diagnostics import bound_remnant, projected_density
from .outputs import Checkpoints, DensityMaps, Diagnostics, Snapshots
from .simulation import Scene, Simulation

__all__ = [
    "CollisionRun",
    "CollisionDiagnostics",
    "collision_outputs",
    "run_collision",
    "resume_collision",
    "CHECKPOINT_NAME",
    "projected_density",
]

#: The checkpoint a collision run keeps in its output directory.
CHECKPOINT_NAME = "checkpoint.hdf5"


@dataclass
class CollisionRun:
    """What :func:`run_collision` returns.

    Attributes
    ----------
    simulation : Simulation
    diagnostics : QTable
        One row per output time (see :class:`CollisionDiagnostics`).
    maps : list of (time Quantity, 2D array Quantity)
        Projected density maps.
    extent : Quantity
        Half-width of the maps.
    snapshots : list of Path
    outputs : list of Output
    """

    simulation: Simulation
    diagnostics: QTable
    maps: list = field(default_factory=list)
    extent: u.Quantity | None = None
    snapshots: list = field(default_factory=list)
    outputs: list = field(default_factory=list)


def contact_time(scene: Scene) -> float:
    """When the collision's two-body orbit reaches contact (code units, from the scene's
    start): :func:`sphastro.scenes.collision.time_to_contact` of its orbit."""
    from .scenes.collision import time_to_contact

    par, units = scene.parameters, scene.units
    if "contact_time" in par:
        return float(units.to_code(par["contact_time"], "time", "contact_time"))
    mt = float(units.to_code(par["mass_target"], "mass", "mass_target"))
    mi = float(units.to_code(par["mass_impactor"], "mass", "mass_impactor"))
    r_c = float(units.to_code(par["contact_distance"], "length", "contact_distance"))
    v_c = float(units.to_code(par["contact_speed"], "velocity", "contact_speed"))
    d0 = float(units.to_code(par["initial_separation"], "length", "initial_separation"))
    b = par["impact_parameter_contact"] * r_c
    return time_to_contact(units.G * (mt + mi), r_c, b, v_c, d0)


def reference_orbit(scene: Scene, times: np.ndarray) -> np.ndarray:
    """Separations (code units) of the two point masses that rebound integrates with
    IAS15 from the collision's initial orbit, at ``times`` (code units) before contact
    (:func:`contact_time`); NaN from it on (point masses on a head-on orbit would meet
    at r = 0, where IAS15 grinds to a halt, and the comparison means nothing after
    contact anyway)."""
    from .reference.rebound_gravity import simulation

    par, units = scene.parameters, scene.units
    mt = float(units.to_code(par["mass_target"], "mass", "mass_target"))
    mi = float(units.to_code(par["mass_impactor"], "mass", "mass_impactor"))
    x_rel = units.to_code(par["initial_relative_position"], "length", "position")
    v_rel = units.to_code(par["initial_relative_velocity"], "velocity", "velocity")
    t_contact = scene.start_time_code + contact_time(scene)
    f = np.array([-mi / (mt + mi), mt / (mt + mi)])
    sim, _, _ = simulation(f[:, None] * x_rel, np.array([mt, mi]), softening=0.0, G=units.G,
                           velocities=f[:, None] * v_rel)  # fmt: skip
    sim.integrator = "ias15"
    sim.integrator.epsilon = 1e-10
    out = np.full(len(times), np.nan)
    for k, t in enumerate(times):
        if t >= t_contact:
            break
        sim.integrate(t - scene.start_time_code, exact_finish_time=1)
        a, b = sim.particles[0], sim.particles[1]
        out[k] = float(np.sqrt((b.x - a.x) ** 2 + (b.y - a.y) ** 2 + (b.z - a.z) ** 2))
    return out


class CollisionDiagnostics(Diagnostics):
    """:class:`~sphastro.outputs.Diagnostics` of a collision scene, with
    ``separation_rebound`` (the point-mass orbit, up to contact) beside the scene's
    ``separation`` column, and in its meta the largest pre-contact separation error,
    the ejected mass fraction and the fastest ejecta speed (relative to the largest
    bound remnant)."""

    name = "collision_diagnostics"

    @property
    def table(self) -> QTable:
        table = super().table
        sim = getattr(self, "_sim", None)
        if not len(table) or sim is None:
            return table
        units = sim.units
        scene = sim.scene
        times = np.array([row["time"] for row in self.rows])
        # The table is rebuilt at every row (it is rewritten as the run goes): integrate
        # the reference orbit once for the whole schedule, not once per row.
        cached = getattr(self, "_reference", None)
        if (
            cached is None
            or cached[0].size < times.size
            or not np.array_equal(cached[0][: times.size], times)
        ):
            schedule = self._times if self._times is not None else times
            if schedule.size < times.size or not np.array_equal(schedule[: times.size], times):
                schedule = times
            self._reference = cached = (schedule, reference_orbit(scene, schedule))
        ref = cached[1][: times.size]
        sep = np.array([float(units.to_code(row["separation"], "length", "separation"))
                        for row in self.rows])  # fmt: skip
        table["separation_rebound"] = units.from_code_display(ref, "length")
        pre = np.isfinite(ref)  # before the orbit reaches contact
        # Undefined with no output between the start (where the two agree by
        # construction) and contact: a fast collision, or outputs too far apart.
        err = np.abs(sep[pre] - ref[pre]) / ref[pre] if pre.sum() > 1 else np.zeros(0)
        p = sim.particles
        gravity = sim.ctx.provider("potential")
        final = bound_remnant(p, units.G, gravity.output_fields(p)["potential"])
        speed = np.linalg.norm(p.velocities - final.velocity, axis=1)
        ejected = ~final.members
        ang = np.array([row["angular_momentum"] for row in self.rows])
        scale = np.sum(p.masses * np.linalg.norm(p.positions, axis=1)
                       * np.linalg.norm(p.velocities, axis=1))  # fmt: skip
        table.meta.update(
            {
                "angular_momentum_change_over_scale": float(np.max(np.abs(ang - ang[0])) / scale)
                if scale > 0
                else 0.0,  # fmt: skip
                "max_precontact_separation_error": float(err.max()) if err.size else None,
                "precontact_rows": int(pre.sum()),
                "contact_time": units.from_code_display(
                    scene.start_time_code + contact_time(scene), "time"
                ),
                "ejected_mass_fraction": float(p.masses[ejected].sum() / p.masses.sum()),
                "max_ejecta_speed": units.from_code_display(
                    float(speed[ejected].max()) if ejected.any() else 0.0, "velocity"
                ),
            }
        )
        return table


def collision_outputs(
    scene: Scene,
    *,
    output: str | Path | None = None,
    diagnostics_every=None,
    snapshot_every=None,
    n_maps: int = 6,
    map_extent=4.0,
    overwrite: bool = False,
    checkpoint_every=None,
) -> list:
    """The standard outputs of a collision run (see the module notes).

    Parameters
    ----------
    scene : Scene
        From :func:`sphastro.scenes.collision`.
    output : path, optional
        Directory for ``diagnostics.ecsv``, ``maps.hdf5``, the snapshots and the
        checkpoint; None keeps everything in memory.
    diagnostics_every : Quantity, optional
        Interval between diagnostics rows (default: 80 rows over the run).
    snapshot_every : Quantity, optional
        Interval between snapshots (none if omitted, or without ``output``).
    n_maps : int
        Projected density maps, evenly spaced over the run (0: none).
    map_extent : Quantity or float
        Half-width of the maps: a length, or a multiple of the target's radius.
    overwrite : bool
        Replace an earlier run's snapshots in ``output`` (as a set).
    checkpoint_every : Quantity, optional
        Wall time between checkpoints in ``output`` (none if omitted).
    """
    out = None if output is None else Path(output)
    diag = CollisionDiagnostics(
        None if out is None else out / "diagnostics.ecsv",
        every=diagnostics_every,
        count=None if diagnostics_every is not None else 81,
    )
    outputs = [diag]
    if n_maps:
        extent = map_extent
        if not isinstance(extent, u.Quantity):
            if not (np.isfinite(extent) and extent > 0):
                raise ValueError(f"map_extent: must be > 0, got {map_extent!r}")
            extent = float(extent) * scene.units.length  # the target radius is the unit
        outputs.append(DensityMaps(None if out is None else out / "maps.hdf5", count=n_maps,
                                   extent=extent))  # fmt: skip
    if out is not None and snapshot_every is not None:
        outputs.append(Snapshots(out, every=snapshot_every, overwrite=overwrite))
    if out is not None and checkpoint_every is not None:
        outputs.append(Checkpoints(out / CHECKPOINT_NAME, every_wall=checkpoint_every))
    return outputs


def run_collision(
    scene: Scene,
    *,
    t_end=None,
    progress=None,
    time_bins: int = 3,
    **output_options,
) -> CollisionRun:
    """Run a collision scene with :func:`collision_outputs`.

    Parameters
    ----------
    scene : Scene
        From :func:`sphastro.scenes.collision`.
    t_end : Quantity, optional
        End time (default: the scene's).
    progress : bool or None
        Progress bar.
    time_bins : int
        Levels of individual time steps (:class:`~sphastro.Simulation`'s
        ``time_bins``; 0: one global step). The default 3 lets particles step up to 8
        times longer than the shortest step: on the default collision it needs 60% of
        the force evaluations of one global step (see docs/planets.rst).
    **output_options
        Passed to :func:`collision_outputs`.

    Returns
    -------
    CollisionRun
        Its ``diagnostics`` table has columns ``time`` (h), ``kinetic_energy``,
        ``internal_energy``, ``potential_energy``, ``total_energy`` (J), ``momentum``,
        ``angular_momentum`` (magnitudes), ``bound_mass``, ``steps``, ``wall_time``,
        ``separation`` and ``separation_rebound``; its meta the energy and
        angular-momentum changes, the pre-contact orbit error, the ejecta and the run's
        metadata (timers).
    """
    outputs = collision_outputs(scene, **output_options)
    sim = Simulation(scene, progress=progress, time_bins=time_bins)
    sim.run(t_end, outputs=outputs)
    return collision_result(sim, outputs)


def resume_collision(path: str | Path, *, progress=None, on_resume=None) -> CollisionRun:
    """Continue a collision run from its checkpoint, with the same outputs.

    Parameters
    ----------
    path : path
        The checkpoint (``DIR/checkpoint.hdf5``).
    progress : bool, optional
        Override the stored run's progress-bar setting.
    on_resume : callable, optional
        Called with the resumed :class:`~sphastro.Simulation` before it goes on: to check
        that the checkpoint holds the run expected, or to record something in
        ``sim.scene.parameters`` (which the checkpoints to come store).

    Returns
    -------
    CollisionRun
        As the uninterrupted run would have returned it (bit-for-bit the same particles
        and diagnostics; only wall times differ).
    """
    sim = Simulation.resume(path, progress=progress)
    if on_resume is not None:
        on_resume(sim)
    outputs = list(sim._run["outputs"]) if sim._run is not None else []
    sim.run()
    return collision_result(sim, outputs)


def collision_result(sim: Simulation, outputs: list) -> CollisionRun:
    """Gather a finished collision run's outputs into a :class:`CollisionRun`."""
    diag = next(o for o in outputs if isinstance(o, Diagnostics))
    maps = next((o for o in outputs if isinstance(o, DensityMaps)), None)
    snaps = next((o for o in outputs if isinstance(o, Snapshots)), None)
    return CollisionRun(
        sim,
        diag.table,
        [] if maps is None else maps.maps,
        None if maps is None else maps._extent_q,
        [] if snaps is None else snaps.files,
        outputs,
    )
