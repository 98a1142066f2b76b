"""The simulation loop: evaluate exactly the scene's physics modules, step, report.

:class:`Scene` is what to simulate (particles, physics modules, units); :class:`Simulation`
integrates it, with one global time step or individual ones
(:mod:`sphastro.timebins`), and writes whatever :mod:`sphastro.outputs` it is given, on
their schedule: ``Simulation(scene).run(20 * u.h, outputs=[Snapshots(...), ...])``.
Times, energies and momenta come back as astropy Quantities (plain floats for a
dimensionless scene).
"""

from __future__ import annotations

import logging
import os
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import astropy.units as u
import numpy as np

from ._cache import warn_if_cold_cache  # noqa: F401  (re-exported)
from .budget import return_freed_memory
from .integrate import acceleration_timestep, check_step_limit, correct, drift_and_predict
from .parameters import Parameter
from .particles import Box, Particles, morton_order
from .physics.base import Context, Derivatives, PhysicsModule
from .timebins import MAX_TIME_BINS, BlockSteps
from .timers import Timers
from .units import UnitSystem

__all__ = ["Scene", "Simulation"]

log = logging.getLogger("sphastro")

#: The smallest time step a run takes, relative to the time it was asked to cover: below
#: it the run stops with an error naming the particle and the criterion (a step of 1e-9
#: of the run means a billion steps: the flow has collapsed, e.g. u -> 0 in a near
#: vacuum, and the run would go on without advancing).
STEP_FLOOR = 1e-9

#: Neighbour-list builds between two re-sorts of the particles along the Morton curve
#: (``Simulation(sort=True)``). The lists are rebuilt as the particles move by a fraction
#: (the skin) of their kernel radius; after many builds neighbours in space are no
#: longer neighbours in memory. A re-sort costs one more build (the lists are made again
#: in the new order), a twentieth of the builds' time at most.
RESORT_BUILDS = 20

#: How an end time is declared (for the checks and messages of every ``t_end``).
T_END = Parameter("t_end", "time", None, "end time", minimum=0, example="20 * u.h")


@dataclass
class Scene:
    """What to simulate: particles, the physics modules that act on them, and units.

    Parameters
    ----------
    particles : Particles
        Initial conditions in code units.
    physics : list of PhysicsModule
        The effects to simulate; nothing else runs. Each module's requirements
        (:attr:`~sphastro.physics.PhysicsModule.requires`) must be provided by a module
        listed before it.
    units : UnitSystem
    box : Box, optional
        Domain (periodic or open); open in every dimension by default.
    name : str
    t_end : Quantity, optional
        Default end time (a plain number only in a dimensionless scene).
    parameters : dict
        How the scene was built (with units), recorded in output metadata.
    time : Quantity, optional
        The time the initial conditions are at (e.g. a snapshot's); 0 by default.
    diagnostics : dict, optional
        Scene-specific quantities for :class:`~sphastro.outputs.Diagnostics`: a
        column name -> a function of the :class:`Simulation` returning a Quantity.
    """

    particles: Particles
    physics: list[PhysicsModule]
    units: UnitSystem
    box: Box | None = None
    name: str = "scene"
    t_end: object = None
    parameters: dict = field(default_factory=dict)
    time: object = None
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.particles, Particles):
            raise TypeError(f"particles: expected a Particles, got {type(self.particles).__name__}")
        if not isinstance(self.units, UnitSystem):
            raise TypeError(f"units: expected a UnitSystem, got {type(self.units).__name__}")
        if self.box is None:
            self.box = Box.open(self.particles.dim)
        if self.box.dim != self.particles.dim:
            raise ValueError(
                f"box: {self.box.dim}-dimensional box for "
                f"{self.particles.dim}-dimensional particles"
            )
        if not self.physics:
            raise ValueError("physics: a scene needs at least one physics module")
        self.check_physics()
        # Converted once; the Quantities stay as given (for display and metadata).
        self.t_end_code = self.code_time(self.t_end, "t_end")
        self.start_time_code = self.code_time(self.time, "time") or 0.0
        if self.time is None:
            self.time = self.units.from_code_display(0.0, "time")
        if self.t_end_code is not None and self.t_end_code < self.start_time_code:
            raise ValueError(
                f"t_end: {self.t_end} is before the scene's start time {self.time} (a scene "
                "from a snapshot starts at the snapshot's time)"
            )

    def check_physics(self) -> None:
        """Check the module list against the modules' contract (each requirement
        provided by a module listed before it) and convert every module's parameters to
        this scene's code units (:meth:`PhysicsModule.bind
        <sphastro.physics.PhysicsModule.bind>`). Called when the scene is made and again
        when a :class:`Simulation` starts (the list may have been edited in between)."""
        for m in self.physics:
            if not isinstance(m, PhysicsModule):
                raise TypeError(f"physics: {m!r} is not a PhysicsModule")
        names = [m.name for m in self.physics]
        if len(set(names)) != len(names):
            raise ValueError(f"physics: a module is listed twice ({names})")
        provided: set[str] = set()
        for m in self.physics:
            missing = [c for c in m.requires if c not in provided]
            if missing:
                raise ValueError(
                    f"physics: {m.name} requires {missing}, which no module listed before "
                    f"it provides (modules: {names}; e.g. Hydrodynamics provides "
                    "neighbour_lists, density, smoothing_length and kernel)"
                )
            provided.update(m.provides)
        for m in self.physics:
            m.bind(self.units)

    def code_time(self, value, name: str) -> float | None:
        """A time (Quantity; plain number in a dimensionless scene) in code units,
        checked (finite, >= 0) and converted once; None stays None."""
        spec = Parameter(name, "time", None, minimum=0, example="20 * u.h")
        return spec.to_code(spec.check(value, ""), self.units, "")


class Simulation:
    r"""Integrate a :class:`Scene` with the kick-drift-kick leapfrog.

    Parameters
    ----------
    scene : Scene
    acceleration_factor : float
        :math:`C_a` of the acceleration time-step criterion.
    progress : bool or None
        Show a progress bar; ``None`` shows one on a terminal and not under CI (off a
        terminal, :meth:`run` logs a line every 10% instead).
    sort : bool
        Reorder the particles (in place, ids keep identity) along a Morton curve before
        the run, so that neighbours in space are neighbours in memory, and again every
        :data:`RESORT_BUILDS` neighbour-list builds during it (between steps, when every
        particle is synchronised; only if every module follows a re-sort,
        :attr:`~sphastro.physics.base.PhysicsModule.reorderable`). Particles that
        mix, as in a collision, otherwise scatter their neighbours' data through
        memory, and every neighbour loop slows down (measured in the docs' "Accuracy
        and cost"). The rows of the snapshots of one run are then not in the same order:
        match particles between them by their ids (``ParticleIDs``), as in SWIFT's.
    time_bins : int
        0 (default): one global time step. ``K > 0``: individual (block) time steps,
        each particle stepping with the largest :math:`\Delta t_\mathrm{min} 2^b
        \le \Delta t_i` (``b = 0..K``), see :meth:`sphastro.timebins.BlockSteps.cycle`.
        Every module of the scene must support them
        (:attr:`~sphastro.physics.base.PhysicsModule.individual_steps`).

    Attributes
    ----------
    t : float
        The time in code units (what the loop uses; :attr:`time` is the Quantity).

    Examples
    --------
    >>> from sphastro import scenes, Simulation
    >>> sim = Simulation(scenes.shock_tube(n_particles=200)).run()   # doctest: +SKIP
    """

    def __init__(
        self, scene: Scene, *, acceleration_factor: float = 0.25, progress=None, sort=True,
        time_bins: int = 0, _state=None,
    ):  # fmt: skip
        if not isinstance(scene, Scene):
            raise TypeError(f"scene: expected a Scene, got {type(scene).__name__}")
        if (
            isinstance(time_bins, bool)
            or not isinstance(time_bins, (int, np.integer))
            or not 0 <= time_bins <= MAX_TIME_BINS
        ):
            raise ValueError(
                f"time_bins: must be an integer in [0, {MAX_TIME_BINS}], got {time_bins!r}"
            )
        if time_bins:
            unable = [m.name for m in scene.physics if not m.individual_steps]
            if unable:
                raise ValueError(
                    f"time_bins: module(s) {unable} do not support individual time steps; "
                    "use time_bins=0"
                )
        scene.check_physics()
        return_freed_memory()
        self.time_bins = int(time_bins)
        self.scheduler = BlockSteps(self.time_bins) if self.time_bins else None
        self.particle_updates = 0
        #: Particle steps by the criterion that set their limit (``{name: count}``):
        #: ``acceleration``, then each module's
        #: (:meth:`~sphastro.physics.base.PhysicsModule.timestep_limits`; with individual
        #: time steps the hydro module's ``hydro/courant`` and ``hydro/energy``, with one
        #: global step the module that set the step, counted once per particle).
        self.step_limits = {}
        self.scene = scene
        self.units = scene.units
        self.particles = scene.particles
        if sort and self.particles.dim > 1 and _state is None:
            lo, size = scene.box.search_box(self.particles.positions)
            self.particles.reorder(morton_order(self.particles.positions, lo, size))
        self.modules = list(scene.physics)
        #: Whether the particles are re-sorted during runs (see ``sort``), and how often
        #: they were.
        self.resort = bool(sort) and self.particles.dim > 1 and all(
            m.reorderable for m in self.modules)  # fmt: skip
        self.resorts = 0
        self._sorted_builds = 0  # the list builds at the last sort
        self.timers = Timers()
        self.ctx = Context(scene.box, scene.units, self.timers, modules=self.modules)
        self.acceleration_factor = float(acceleration_factor)
        self.t = scene.start_time_code
        self.steps = 0
        self.wall_time = 0.0
        self._run: dict | None = None  # the target and outputs of an interrupted run
        self._stop_reason: str | None = None
        if progress is None:
            progress = sys.stderr.isatty() and not os.environ.get("CI")
        self.progress = bool(progress)
        evolved: list[str] = []
        for m in self.modules:
            evolved += [e for e in m.evolves if e not in evolved]
        self.evolved = tuple(evolved)
        for m in self.modules:
            m.setup(self.particles, self.ctx)
        self.derivs = Derivatives.zeros(self.particles, self.evolved)
        self._old = Derivatives.zeros(self.particles, self.evolved)
        if _state is None:
            self._evaluate()
        else:
            _state(self)  # a checkpoint restores the state instead of evaluating it
        self._compile_step()
        if _state is None:
            self.initial_energy = self._energy_code()
            self.initial_momentum = self.particles.momentum()

    # -- times and quantities ------------------------------------------------------------
    @property
    def time(self):
        """The simulation time: a Quantity (a float in a dimensionless scene)."""
        return self.units.from_code_display(self.t, "time")

    def _quantity(self, value, physical: str):
        return self.units.from_code_display(value, physical)

    # -- the loop -----------------------------------------------------------------------
    def _compile_step(self) -> None:
        """Compile (or load from Numba's cache) the jitted step helpers now, with calls that
        change nothing (dt = 0), so that :meth:`run` times the run and not compilation."""
        p = self.particles
        self.timestep()
        drift_and_predict(p, self.derivs, 0.0)
        correct(p, self.derivs, self.derivs, 0.0)
        self.scene.box.wrap(p.positions)
        for m in self.modules:
            warm = getattr(m, "compile_step", None)
            if warm is not None:
                warm(p, self.ctx)

    def _evaluate(self) -> None:
        self.derivs.reset()
        self.ctx.time = self.t
        for m in self.modules:
            with self.timers(m.name):
                m.compute(self.particles, self.derivs, self.ctx)

    def timestep(self) -> float:
        """The global time step: the strictest module limit and the acceleration limit
        (inf where nothing limits it, as for one particle alone under gravity: the run
        then steps straight to its next output or end time)."""
        dt = acceleration_timestep(
            self.particles, self.derivs.acceleration, self.acceleration_factor
        )
        self._global_limiter = "acceleration" if dt < np.inf else "unlimited"
        for m in self.modules:
            dt_m = m.timestep(self.particles, self.derivs, self.ctx)
            if dt_m < dt:
                dt, self._global_limiter = dt_m, m.name
        check_step_limit(dt, self.time)
        return dt

    def check_step(self, dt: float) -> None:
        """Stop a run whose step has collapsed below :data:`STEP_FLOOR` of the run's span,
        naming the particle and the criterion that limit it."""
        floor = getattr(self, "_step_floor", 0.0)
        if dt >= floor:
            return
        p = self.particles
        limits = {}
        if p.smoothing_length is not None:
            a = np.sqrt(np.sum(self.derivs.acceleration**2, axis=1))
            with np.errstate(divide="ignore"):
                limits["acceleration"] = self.acceleration_factor * np.sqrt(p.smoothing_length / a)
        for m in self.modules:
            lim = m.timesteps(p, self.derivs, self.ctx)
            limits[m.name] = (
                np.full(p.n, m.timestep(p, self.derivs, self.ctx)) if lim is None else lim
            )
        name = min(limits, key=lambda k: float(np.min(limits[k])))
        i = int(np.argmin(limits[name]))
        h = "" if p.smoothing_length is None else f", h = {p.smoothing_length[i]:.3g}"
        raise RuntimeError(
            f"time step collapsed to {dt:.3g} ({dt / self._run_span:.1e} of the run) at t = "
            f"{self.time}: particle id {int(p.ids[i])} is limited by the {name} criterion "
            f"(u = {p.internal_energy[i]:.3g}{h}); the flow is no longer resolved (e.g. a "
            "near-vacuum without artificial viscosity or conductivity): turn them on, "
            "raise the resolution, or stop earlier"
        )

    def step(self, dt: float) -> None:
        """One kick-drift-kick step of length ``dt`` (code units)."""
        p = self.particles
        with self.timers("integration"):
            drift_and_predict(p, self.derivs, dt)
            self.scene.box.wrap(p.positions)
            self.derivs, self._old = self._old, self.derivs
        self.t += dt
        self.ctx.dt_last = dt
        self._evaluate()
        with self.timers("integration"):
            # v^{n+1} = v^{n+1/2} + dt/2 a^{n+1} = predicted + dt/2 (a^{n+1} - a^n)
            correct(p, self.derivs, self._old, dt)
        self.steps += 1
        self.particle_updates += p.n

    def run(self, t_end=None, *, outputs=(), max_steps: int | None = None) -> Simulation:
        """Advance to ``t_end``, writing ``outputs`` on their schedule.

        Parameters
        ----------
        t_end : Quantity, optional
            End time (a plain number only in a dimensionless scene). Default: for a
            simulation from :meth:`resume`, the target of the run that wrote the
            checkpoint; otherwise the scene's ``t_end``.
        outputs : sequence of sphastro.outputs.Output
            What to write and when (:mod:`sphastro.outputs`): snapshots, diagnostics,
            maps, checkpoints. The steps are cut to land exactly on every output time.
        max_steps : int, optional
            Stop once :attr:`steps` reaches this count. Without it, a step shorter than
            :data:`STEP_FLOOR` of the run's span stops the run with an error naming
            the particle and criterion (:meth:`check_step`): a collapsed flow would
            otherwise run on without advancing.

        Returns
        -------
        Simulation
            ``self``.

        Raises
        ------
        TypeError
            A plain number for ``t_end`` in a scene with units (the message gives the
            code unit).
        ValueError
            An end time before the current time.

        Notes
        -----
        ``run(t1); run(t2)`` takes different steps from ``run(t2)`` (the last step before
        each target is clipped to land on it), so a resumed simulation continues to the
        target stored in its checkpoint: call ``Simulation.resume(path).run()``, which
        also carries on with the run's outputs and ``max_steps``.
        """
        if t_end is None and not outputs and max_steps is None and self._run is not None:
            target, outputs, max_steps = (self._run["t_end"], self._run["outputs"],
                                          self._run["max_steps"])  # fmt: skip
        else:
            target = (
                self.scene.t_end_code if t_end is None else self.scene.code_time(t_end, "t_end")
            )
        if target is None:
            raise ValueError("t_end: no end time given and the scene has none")
        if target < self.t * (1 - 1e-12):
            raise ValueError(
                f"t_end: {self.units.from_code_display(target, 'time')} is before the simulation's "
                f"time {self.time}"
            )
        if max_steps is not None and (isinstance(max_steps, bool) or int(max_steps) != max_steps
                                      or max_steps < 0):  # fmt: skip
            raise ValueError(f"max_steps: must be an integer >= 0, got {max_steps!r}")
        outputs = list(outputs)
        from .outputs import Output

        for o in outputs:
            if not isinstance(o, Output):
                raise TypeError(f"outputs: {o!r} is not a sphastro.outputs.Output")
        self._run = {"t_end": target, "outputs": outputs, "max_steps": max_steps}
        self._stop_reason = None
        self._run_span = max(target - self.t, 1e-300)
        # (A run capped by max_steps cannot hang: no floor, so that "N steps towards a far
        # end time" stays possible.)
        self._step_floor = 0.0 if max_steps is not None else STEP_FLOOR * (target - self.t)
        for o in outputs:
            o.start(self, target)
        t0 = _time.perf_counter()
        bar = _Progress(self, target, t_end)
        tol = 1e-12 * max(abs(target), 1e-300)
        try:
            self._write_due(outputs, tol)
            while self.t < target - tol and self._stop_reason is None:
                if max_steps is not None and self.steps >= max_steps:
                    break
                nxt = [t for t in (o.next_time() for o in outputs) if t is not None]
                land = min([target, *[t for t in nxt if t > self.t + tol]])
                self._resort_if_due()
                if self.scheduler is not None:
                    self.scheduler.cycle(self, land)
                else:
                    with self.timers("integration"):
                        dt = self.timestep()
                    self.check_step(dt)
                    name = self._global_limiter
                    self.step_limits[name] = self.step_limits.get(name, 0) + self.particles.n
                    remaining = land - self.t
                    # Land on the target exactly, without leaving a sliver of a last step.
                    if dt >= remaining:
                        dt = remaining
                    elif dt > 0.5 * remaining:
                        dt = 0.5 * remaining
                    self.step(dt)
                if abs(self.t - land) <= tol:
                    self.t = land
                now = _time.perf_counter()
                self.wall_time += now - t0
                t0 = now
                self._write_due(outputs, tol)
                for o in outputs:
                    o.after_step(self)
                bar.update()
            for o in outputs:
                o.finish(self)
            if self.t >= target - tol or self._stop_reason is not None:
                self._run = None
        finally:
            bar.close()
            self.wall_time += _time.perf_counter() - t0
        return self

    def _resort_if_due(self) -> None:
        """Re-sort the particles along the Morton curve if :data:`RESORT_BUILDS`
        neighbour lists were built since the last sort (see ``sort``). Called between
        steps: every particle synchronised, its derivatives those of its state."""
        if not self.resort:
            return
        lists = self.ctx.provider("neighbour_lists")
        builds = getattr(lists, "list_builds", None)
        if builds is None or builds - self._sorted_builds < RESORT_BUILDS:
            return
        p = self.particles
        with self.timers("integration"):
            lo, size = self.scene.box.search_box(p.positions)
            order = morton_order(p.positions, lo, size)
        self.reorder(order)
        self.resorts += 1
        self._sorted_builds = lists.list_builds

    def reorder(self, order) -> None:
        """Permute the particles between steps, and everything that follows them: the
        derivatives and every module's per-particle state
        (:meth:`~sphastro.physics.base.PhysicsModule.reorder`; the hydro module builds
        its neighbour lists again). Row ``k`` then holds the particle that was in row
        ``order[k]``; ids keep identity. The run continues as it would have in the new
        order (the same up to the round-off of sums taken in another order).

        Parameters
        ----------
        order : array of int
            A permutation of ``range(n)``.

        Raises
        ------
        ValueError
            ``order`` is not a permutation of the particles.
        RuntimeError
            A module that cannot follow it (see
            :attr:`~sphastro.physics.base.PhysicsModule.reorderable`), or a call from
            within a step.
        """
        p = self.particles
        order = np.asarray(order)
        if (order.shape != (p.n,) or order.dtype.kind not in "iu"
                or not np.array_equal(np.sort(order), np.arange(p.n))):  # fmt: skip
            raise ValueError(f"order: must be a permutation of the {p.n} particles' rows")
        unable = [m.name for m in self.modules if not m.reorderable]
        if unable:
            raise RuntimeError(f"reorder: module(s) {unable} cannot follow a re-sort")
        if self.ctx.active is not None:
            raise RuntimeError("reorder: only between steps (the particles are mid-step)")
        with self.timers("integration"):
            p.reorder(order)
            for d in (self.derivs, self._old):
                d.reorder(order)
            names, which = getattr(self, "_limiter", ((), None))
            if which is not None and which.size == order.size:
                self._limiter = (names, which[order])
        for m in self.modules:
            m.reorder(order, p, self.ctx)  # (hydro's new lists: hydro/neighbour_search)

    def _write_due(self, outputs, tol: float) -> None:
        for o in outputs:
            t = o.next_time()
            while t is not None and t <= self.t + tol:
                o.write(self)
                t = o.next_time()

    def stop(self, reason: str) -> None:
        """Ask :meth:`run` to stop after this step (an output's stopping criterion, such
        as a converged relaxation); :attr:`stop_reason` says why."""
        self._stop_reason = str(reason)

    @property
    def stop_reason(self) -> str | None:
        """Why the last :meth:`run` stopped early (None if it reached its end)."""
        return self._stop_reason

    # -- individual time steps -----------------------------------------------------------
    def particle_timesteps(self) -> np.ndarray:
        """Each particle's time-step limit now: the acceleration criterion
        :math:`C_a \\sqrt{h_i/|\\mathbf{a}_i|}` and every module's
        :meth:`~sphastro.physics.base.PhysicsModule.timestep_limits` (code units). Which
        criterion gave each particle's limit is kept for :meth:`count_step_limits`."""
        p = self.particles
        # The limits are folded in one at a time, as they come: their minimum ``dt`` and
        # which gave it, never all of them at once (a stack of the criteria and its
        # temporaries took 70 bytes a particle and set the run's memory peak at 10^6).
        names: list[str] = []
        dt = which = None

        def fold(name, lim, owned=False):
            nonlocal dt, which
            if name not in names:  # (two modules may name a criterion alike: one count)
                if len(names) == 126:
                    raise ValueError("time steps: more than 126 criteria to count by name")
                names.append(name)
            k = names.index(name)
            if dt is None:
                # (A copy of a module's array: the module may keep it.)
                dt = lim if owned else np.array(lim, dtype=np.float64)
                which = np.full(p.n, k, dtype=np.int8)
                return
            # The first criterion with the least limit, as an argmin over them; a NaN
            # limit wins over a number and propagates into dt (for the scheduler's check).
            lower = lim < dt
            lower |= np.isnan(lim) & ~np.isnan(dt)
            which[lower] = k
            np.minimum(dt, lim, out=dt)

        if p.smoothing_length is not None:
            acc = self.derivs.acceleration
            a = acc[:, 0] ** 2  # |a|^2 a column at a time, as np.sum(acc**2, axis=1)
            for k in range(1, acc.shape[1]):
                a += acc[:, k] ** 2
            np.sqrt(a, out=a)
            ok = a > 0
            lim = np.full(p.n, np.inf)
            np.divide(p.smoothing_length, a, out=lim, where=ok)
            del a
            np.sqrt(lim, out=lim, where=ok)
            np.multiply(self.acceleration_factor, lim, out=lim, where=ok)
            fold("acceleration", lim, owned=True)
            del lim, ok
        for m in self.modules:
            by_name = m.timestep_limits(p, self.derivs, self.ctx)
            for name, values in (by_name or {}).items():
                fold(name, values)
            del by_name
        if dt is None:
            self._limiter = ((), np.zeros(p.n, dtype=np.int8))
            return np.full(p.n, np.inf)
        # len(names) ("unlimited") where none limits it. Held between steps as int8: a byte
        # a particle, not 8 (a scene has a few criteria).
        which[np.isinf(dt)] = len(names)
        self._limiter = ((*names, "unlimited"), which)
        return dt

    def count_step_limits(self, rows=None) -> None:
        """Add the particle steps about to start (``rows``: a boolean mask or indices;
        all particles by default) to :attr:`step_limits`, by the criterion that gave their
        limits at the last :meth:`particle_timesteps`."""
        names, which = self._limiter
        sel = which if rows is None else which[rows]
        for name, count in zip(names, np.bincount(sel, minlength=len(names)), strict=False):
            if count:
                self.step_limits[name] = self.step_limits.get(name, 0) + int(count)

    @property
    def bin_underflows(self) -> int:
        """Particle steps shorter than one tick of individual time steps (0 without)."""
        return 0 if self.scheduler is None else self.scheduler.bin_underflows

    # -- checkpoints --------------------------------------------------------------------
    def save_checkpoint(self, path: str | os.PathLike) -> Path:
        """Write the complete state of this simulation (and of the run in progress, with
        its outputs) to an HDF5 checkpoint at ``path``, atomically
        (:mod:`sphastro.io.checkpoint`)."""
        from .io.checkpoint import write_checkpoint

        return write_checkpoint(path, self)

    @classmethod
    def resume(cls, path: str | os.PathLike, *, progress=None) -> Simulation:
        """The simulation stored in a checkpoint, ready to continue exactly.

        Parameters
        ----------
        path : path
            A checkpoint written by :class:`~sphastro.outputs.Checkpoints` or
            :meth:`save_checkpoint`.
        progress : bool, optional
            Override the progress-bar setting of the stored run.

        Returns
        -------
        Simulation
            Its :meth:`run`, called without arguments, continues the interrupted run to
            its target with the same outputs, bit for bit as if it had not stopped.

        Raises
        ------
        FileNotFoundError, ValueError
            Missing, truncated or foreign file (a pickle, say): nothing in it is run.
        """
        from .io.checkpoint import read_checkpoint

        sim = read_checkpoint(path)
        if progress is not None:
            sim.progress = bool(progress)
        sim._remove_temporaries(Path(path).parent)
        return sim

    def _remove_temporaries(self, checkpoint_dir: Path) -> None:
        """Remove the hidden temporaries a kill mid-write left in the checkpoint's and
        the outputs' directories (:func:`sphastro.io.tables.remove_temporaries`)."""
        from .io.tables import remove_temporaries

        dirs = {checkpoint_dir}
        for o in (self._run or {}).get("outputs", []):
            cfg = o.config()
            for key in o.path_keys:
                if cfg.get(key) is not None:
                    where = Path(cfg[key])
                    dirs.add(where if key == "directory" else where.parent)
        for d in sorted(dirs):
            for tmp in remove_temporaries(d):
                log.info("removed %s, left by an interrupted write", tmp)

    # -- diagnostics --------------------------------------------------------------------
    def _energy_code(self) -> dict[str, float]:
        p = self.particles
        kin = p.kinetic_energy()
        th = p.thermal_energy()
        pot = sum(m.potential_energy(p, self.ctx) for m in self.modules)
        return {"kinetic": kin, "internal": th, "potential": pot, "total": kin + th + pot}

    def energy(self) -> dict:
        """Kinetic, internal, potential (from the modules that have one) and total energy
        at the last evaluation: Quantities (floats in a dimensionless scene)."""
        return {k: self._quantity(v, "energy") for k, v in self._energy_code().items()}

    def momentum(self):
        """Total momentum :math:`\\sum_i m_i \\mathbf{v}_i`, shape (d,)."""
        return self._quantity(self.particles.momentum(), "momentum")

    def angular_momentum(self):
        """Total angular momentum about the origin, :math:`\\sum_i m_i \\mathbf{x}_i \\times
        \\mathbf{v}_i` (3D), as a Quantity (floats in a dimensionless scene)."""
        from .diagnostics import angular_momentum

        return self._quantity(angular_momentum(self.particles), "angular momentum")

    def conservation(self) -> dict:
        """Relative change of total energy and momentum since the start (the momentum
        change itself as a Quantity)."""
        e0 = self.initial_energy["total"]
        e1 = self._energy_code()["total"]
        p0 = self.initial_momentum
        p1 = self.particles.momentum()
        # Momentum change is measured against the total |momentum| scale sum m|v| at the end.
        scale = float(
            np.sum(self.particles.masses * np.linalg.norm(self.particles.velocities, axis=1))
        )
        return {
            # Relative to |E(0)|, or absolute when the system starts with no energy.
            "energy_relative_change": abs(e1 - e0) / abs(e0) if e0 else abs(e1 - e0),
            "momentum_change": self._quantity(float(np.linalg.norm(p1 - p0)), "momentum"),
            "momentum_relative_change": float(np.linalg.norm(p1 - p0) / scale) if scale else 0.0,
        }

    def _list_statistics(self) -> dict:
        """``{"neighbour_lists": ...}``: the builds of the neighbour lists by cause, from
        the module that keeps them (its ``list_statistics()``), or nothing."""
        lists = self.ctx.provider("neighbour_lists")
        stats = getattr(lists, "list_statistics", None)
        return {} if stats is None else {"neighbour_lists": stats()}

    def metadata(self) -> dict:
        """Run metadata: software, date, the scene and modules with their parameters (with
        units), per-module calls and wall time, steps, and how the neighbour lists were
        built (:meth:`Hydrodynamics.list_statistics
        <sphastro.physics.hydro.Hydrodynamics.list_statistics>`)."""
        return {
            **provenance(),
            "scene": self.scene.name,
            "scene_parameters": dict(self.scene.parameters),
            "physics": [m.name for m in self.modules],
            "module_parameters": {m.name: m.parameters() for m in self.modules},
            "timers": self.timers.as_dict(),
            "time": self.time,
            "steps": self.steps,
            # Particle updates (force evaluations of one particle); steps x N with one
            # global step.
            "particle_updates": int(self.particle_updates),
            "step_limits": {k: int(v) for k, v in self.step_limits.items()},
            "time_bins": self.time_bins,
            "time_bin_underflows": self.bin_underflows,
            "resorts": self.resorts,
            **self._list_statistics(),
            "wall_time": self.wall_time * u.s,
            "n_particles": self.particles.n,
            **self.conservation(),
        }


def provenance() -> dict:
    """What every output records: the sphastro version and the date (UTC, ISO 8601)."""
    from datetime import datetime, timezone

    from . import __version__

    return {"software": "sphastro", "version": __version__,
            "date": datetime.now(timezone.utc).isoformat(timespec="seconds")}  # fmt: skip


class _Progress:
    """One progress bar per run (tqdm, in physical time, with an ETA) on a terminal; a
    log line every 10% of the run otherwise, so batch logs show progress."""

    def __init__(self, sim: Simulation, target: float, given):
        self.sim = sim
        self.t0, self.target = sim.t, target
        self.bar = None
        self.next_log = 0.1
        self.wall0 = _time.perf_counter()
        units = sim.units
        if units.is_dimensionless:
            self.unit, self.scale = "", 1.0
        else:
            # The end time's own unit if it is a named one ("20 h", "1 yr"), else hours.
            named = isinstance(given, u.Quantity) and getattr(given.unit, "name", None)
            shown = given.unit if named else units.display_unit("time")
            self.unit = shown.to_string()
            self.scale = float((1.0 * units.time).to_value(shown))
        span = (target - self.t0) * self.scale
        if span <= 0:
            self.span = 0.0
            return
        self.span = span
        if sim.progress:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=span, unit=self.unit or "t", leave=False, dynamic_ncols=True,
                            bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} {unit} "
                                       "[{elapsed}<{remaining}]")  # fmt: skip

    def update(self) -> None:
        done = (self.sim.t - self.t0) * self.scale
        if self.bar is not None:
            self.bar.n = min(done, self.span)
            self.bar.set_postfix_str(f"steps={self.sim.steps}", refresh=False)
            self.bar.refresh()
        elif self.span > 0 and done >= self.next_log * self.span:
            frac = done / self.span
            wall = _time.perf_counter() - self.wall0
            eta = wall * (1 - frac) / frac if frac > 0 else float("nan")
            log.info(
                "t = %.4g %s (%d%%), %d steps, %.0f s elapsed, ETA %.0f s",
                (self.sim.t * self.scale), self.unit, int(100 * frac + 1e-9), self.sim.steps,
                wall, eta,
            )  # fmt: skip
            while self.next_log <= frac + 1e-12:
                self.next_log += 0.1

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
