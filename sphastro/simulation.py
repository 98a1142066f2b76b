"""The simulation loop: evaluate exactly the scene's physics modules, step, report."""

from __future__ import annotations

import math
import os
import sys
import time as _time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit, prange

from .integrate import (
    acceleration_timestep,
    close_block,
    close_block_field,
    correct,
    drift_and_predict,
    drift_block,
    evolved_array,
    predict_block,
)
from .particles import Box, Particles, morton_order
from .physics.base import Context, Derivatives, PhysicsModule
from .timers import Timers
from .units import UnitSystem

__all__ = ["Scene", "Simulation"]

#: Most levels of individual time steps (``Simulation(time_bins=)``).
MAX_TIME_BINS = 10
#: Levels of ticks below the smallest step of a cycle, for particles whose limit falls
#: during it.
SUB_LEVELS = 3
#: The time-step limiter's ratio (Saitoh & Makino 2009).
LIMITER_RATIO = 4


def _pow2_floor(x) -> np.ndarray:
    """The largest power of two <= x (as int64; 1 for x < 2)."""
    x = np.maximum(np.asarray(x, dtype=np.float64), 1.0)
    _, e = np.frexp(x)  # x = f 2^e with f in [0.5, 1)
    return np.left_shift(np.int64(1), (e - 1).astype(np.int64))


@njit(cache=True, parallel=True)
def _neighbour_min(start, index, steps, rows, out):
    """``out[i]``: the smallest ``steps[j]`` over the neighbour list of each ``i`` in
    ``rows``."""
    for t in prange(rows.size):
        i = rows[t]
        s = steps[i]
        for p in range(start[i], start[i + 1]):
            s = min(s, steps[index[p]])
        out[i] = s


@dataclass
class Scene:
    """What to simulate: particles, the physics modules that act on them, and units.

    Parameters
    ----------
    particles : Particles
        Initial conditions in code units.
    physics : list of PhysicsModule
        The effects to simulate; nothing else runs.
    units : UnitSystem
    box : Box, optional
        Domain (periodic or open); open in every dimension by default.
    name : str
    t_end : float, optional
        Default end time (code units).
    parameters : dict
        How the scene was built, recorded in output metadata.
    """

    particles: Particles
    physics: list[PhysicsModule]
    units: UnitSystem
    box: Box | None = None
    name: str = "scene"
    t_end: float | None = None
    parameters: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.box is None:
            self.box = Box.open(self.particles.dim)
        if self.box.dim != self.particles.dim:
            raise ValueError(
                f"box: {self.box.dim}-dimensional box for "
                f"{self.particles.dim}-dimensional particles"
            )
        if not self.physics:
            raise ValueError("physics: a scene needs at least one physics module")
        names = [m.name for m in self.physics]
        if len(set(names)) != len(names):
            raise ValueError(f"physics: a module is listed twice ({names})")
        for m in self.physics:
            if not isinstance(m, PhysicsModule):
                raise TypeError(f"physics: {m!r} is not a PhysicsModule")


class Simulation:
    r"""Integrate a :class:`Scene` with the kick-drift-kick leapfrog.

    Parameters
    ----------
    scene : Scene
    acceleration_factor : float
        :math:`C_a` of the acceleration time-step criterion.
    progress : bool or None
        Show a progress bar; ``None`` shows one on a terminal and not under CI.
    sort : bool
        Reorder the particles (in place, ids keep identity) along a Morton curve before
        the run, so that neighbours in space are neighbours in memory.
    time_bins : int
        0 (default): one global time step. ``K > 0``: individual (block) time steps,
        each particle stepping with the largest :math:`\Delta t_\mathrm{min} 2^b
        \le \Delta t_i` (``b = 0..K``), see :meth:`cycle`. Every module of the scene
        must support them (:attr:`~sphastro.physics.base.PhysicsModule.individual_steps`).

    Examples
    --------
    >>> from sphastro import scenes, Simulation
    >>> sim = Simulation(scenes.shock_tube(n_particles=200)).run()   # doctest: +SKIP
    """

    def __init__(
        self, scene: Scene, *, acceleration_factor: float = 0.25, progress=None, sort=True,
        time_bins: int = 0,
    ):  # fmt: skip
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
        self.time_bins = int(time_bins)
        self.particle_updates = 0
        self.bin_underflows = 0
        self.scene = scene
        self.particles = scene.particles
        if sort and self.particles.dim > 1:
            lo, size = scene.box.search_box(self.particles.positions)
            self.particles.reorder(morton_order(self.particles.positions, lo, size))
        self.modules = list(scene.physics)
        self.timers = Timers()
        self.ctx = Context(scene.box, scene.units, self.timers, modules=self.modules)
        self.acceleration_factor = float(acceleration_factor)
        self.time = 0.0
        self.steps = 0
        self._run_args: dict | None = None
        self.wall_time = 0.0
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
        self._evaluate()
        self._compile_step()
        self.initial_energy = self.energy()
        self.initial_momentum = self.particles.momentum()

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
        self.ctx.time = self.time
        for m in self.modules:
            with self.timers(m.name):
                m.compute(self.particles, self.derivs, self.ctx)

    def timestep(self) -> float:
        """The global time step: the strictest module limit and the acceleration limit."""
        dt = acceleration_timestep(
            self.particles, self.derivs.acceleration, self.acceleration_factor
        )
        for m in self.modules:
            dt = min(dt, m.timestep(self.particles, self.derivs, self.ctx))
        if not np.isfinite(dt) or dt <= 0:
            raise RuntimeError(f"time step is {dt!r} at t = {self.time:g}: the run is unstable")
        return dt

    def step(self, dt: float) -> None:
        """One kick-drift-kick step of length ``dt`` (code units)."""
        p = self.particles
        with self.timers("integration"):
            drift_and_predict(p, self.derivs, dt)
            self.scene.box.wrap(p.positions)
            self.derivs, self._old = self._old, self.derivs
        self.time += dt
        self.ctx.dt_last = dt
        self._evaluate()
        with self.timers("integration"):
            # v^{n+1} = v^{n+1/2} + dt/2 a^{n+1} = predicted + dt/2 (a^{n+1} - a^n)
            correct(p, self.derivs, self._old, dt)
        self.steps += 1
        self.particle_updates = getattr(self, "particle_updates", 0) + p.n

    def run(
        self,
        t_end: float | None = None,
        *,
        max_steps: int | None = None,
        checkpoint: str | os.PathLike | None = None,
        checkpoint_every_steps: int | None = None,
        checkpoint_every_seconds: float | None = None,
    ) -> Simulation:
        """Advance to ``t_end`` (code units), optionally writing checkpoints on the way.

        Parameters
        ----------
        t_end : float, optional
            End time, code units. Default: for a simulation from :meth:`resume`, the
            target of the run that wrote the checkpoint; otherwise the scene's ``t_end``.
        max_steps : int, optional
            Stop once :attr:`steps` reaches this count.
        checkpoint : path, optional
            Write the complete state here (atomically, replacing the previous one) every
            ``checkpoint_every_steps`` steps or ``checkpoint_every_seconds`` of wall time,
            between two steps. Writing a checkpoint changes nothing in the run.
        checkpoint_every_steps : int, optional
        checkpoint_every_seconds : float, optional

        Returns
        -------
        Simulation
            ``self``.

        Notes
        -----
        ``run(t1); run(t2)`` takes different steps from ``run(t2)`` (the last step before
        each target is clipped to land on it), so a resumed simulation continues to the
        target stored in its checkpoint: call ``Simulation.resume(path).run()``. With no
        arguments it also keeps the run's ``max_steps`` and checkpoint settings.
        """
        args = dict(
            t_end=t_end,
            max_steps=max_steps,
            checkpoint=checkpoint,
            checkpoint_every_steps=checkpoint_every_steps,
            checkpoint_every_seconds=checkpoint_every_seconds,
        )
        if self._run_args is not None and all(v is None for v in args.values()):
            args = dict(self._run_args)  # a resumed run: carry on as it was asked to
        t_end = self.scene.t_end if args["t_end"] is None else args["t_end"]
        if t_end is None or not np.isfinite(t_end) or t_end < self.time:
            raise ValueError(f"t_end: must be a finite time >= {self.time}, got {t_end!r}")
        args["t_end"] = float(t_end)
        max_steps = args["max_steps"]
        every = _CheckpointEvery(
            args["checkpoint"], args["checkpoint_every_steps"], args["checkpoint_every_seconds"]
        )
        t0 = _time.perf_counter()
        bar = _Progress(t_end, self.time) if self.progress else None
        self._run_args = args
        try:
            while self.time < t_end * (1 - 1e-12):
                if max_steps is not None and self.steps >= max_steps:
                    break
                if getattr(self, "time_bins", 0):  # (0 in checkpoints of older versions)
                    self.cycle(t_end)
                else:
                    with self.timers("integration"):
                        dt = self.timestep()
                    remaining = t_end - self.time
                    # Land on t_end exactly, without leaving a sliver of a last step.
                    if dt >= remaining:
                        dt = remaining
                    elif dt > 0.5 * remaining:
                        dt = 0.5 * remaining
                    self.step(dt)
                if every.due(self.steps) and self.time < t_end * (1 - 1e-12):
                    now = _time.perf_counter()
                    self.wall_time += now - t0
                    t0 = now
                    with self.timers("checkpoint"):
                        self.save_checkpoint(every.path)
                if bar:
                    bar.update(self.time, self.steps)
        finally:
            self._run_args = None
            if bar:
                bar.close()
            self.wall_time += _time.perf_counter() - t0
        return self

    # -- individual time steps -----------------------------------------------------------
    def particle_timesteps(self) -> np.ndarray:
        """Each particle's time-step limit now: the acceleration criterion and every
        module's :meth:`~sphastro.physics.base.PhysicsModule.timesteps` (code units)."""
        p = self.particles
        dt = np.full(p.n, np.inf)
        if p.smoothing_length is not None:
            a = np.sqrt(np.sum(self.derivs.acceleration**2, axis=1))
            ok = a > 0
            dt[ok] = self.acceleration_factor * np.sqrt(p.smoothing_length[ok] / a[ok])
        for m in self.modules:
            lim = m.timesteps(p, self.derivs, self.ctx)
            if lim is not None:
                np.minimum(dt, lim, out=dt)
        return dt

    def _neighbour_limit(self, steps: np.ndarray) -> np.ndarray | None:
        """``LIMITER_RATIO`` times the smallest step (in ticks) in each particle's
        neighbour list, or None when no module keeps neighbour lists."""
        for m in self.modules:
            lists = getattr(m, "neighbour_lists", None)
            if lists is not None:
                # Only a step longer than LIMITER_RATIO times the shortest can exceed
                # the limit: search the lists of those particles alone.
                out = np.full(steps.size, int(steps.max()), dtype=np.int64)
                rows = np.flatnonzero(steps > LIMITER_RATIO * steps.min())
                _neighbour_min(lists[0], lists[1], steps, rows, out)
                return LIMITER_RATIO * out
        return None

    def cycle(self, t_end: float) -> None:
        r"""Advance from a synchronised state by one cycle of individual time steps.

        At the start every particle is synchronised, with its limit
        :math:`\Delta t_i` (:meth:`particle_timesteps`). The cycle lasts
        :math:`L = 2^K \Delta t_\mathrm{min}` (clipped to land on ``t_end``), cut into
        :math:`2^{K+S}` ticks (``S = SUB_LEVELS`` levels below the smallest step, for
        particles whose limit falls during the cycle). Each particle steps by the
        largest power of two of ticks within its limit that keeps its steps aligned
        (a step of :math:`2^b` ticks starts on a multiple of :math:`2^b`), so that all
        end together at the end of the cycle. Each step is a kick-drift-kick leapfrog
        for that particle: between the ends of steps every particle drifts with its
        half-step velocity :math:`\mathbf{v}^0_i + \frac{\Delta t_i}{2}
        \mathbf{a}^0_i` and carries the predicted
        :math:`\mathbf{v}_i(t) = \mathbf{v}^0_i + (t - t^0_i)\mathbf{a}^0_i` (and
        likewise its evolved fields), which is what the forces on the particles due
        now see. Only those (``ctx.active``) get new forces; the others keep theirs.

        The limiter of Saitoh & Makino (2009): no particle steps more than
        ``LIMITER_RATIO`` = 4 times longer than any particle in its neighbour list, and
        a particle whose neighbour drops to a shorter step is woken up: its step is cut
        short to end at the next tick aligned for the allowed step (its drift so far
        corrected to the shorter step's half-kick velocity), so that a shock meets no
        particle asleep on a long step.
        """
        p = self.particles
        n = p.n
        dt_lim = self.particle_timesteps()
        tau = float(dt_lim.min())
        if not np.isfinite(tau) or tau <= 0:
            raise RuntimeError(f"time step is {tau!r} at t = {self.time:g}: the run is unstable")
        length = tau * 2.0**self.time_bins
        remaining = t_end - self.time
        # Land on t_end exactly: the cycles left to it, all of one length (not a full
        # cycle and a sliver, which would make the sliver's steps tiny).
        length = remaining / math.ceil(remaining / length * (1 - 1e-12))
        n_ticks = 1 << (self.time_bins + SUB_LEVELS)
        tick = length / n_ticks
        t_start = self.time
        start = np.zeros(n, dtype=np.int64)
        end = self._steps_in_ticks(dt_lim, tick, start, n_ticks)
        lim = self._neighbour_limit(end)
        if lim is not None:
            end = np.minimum(end, _pow2_floor(lim))
        v0 = p.velocities.copy()
        e0 = {name: evolved_array(p, name).copy() for name in self.evolved}
        now = 0
        while now < n_ticks:
            nxt = int(end.min())
            with self.timers("integration"):
                # Drift everyone with its half-step velocity; predict v and the fields.
                drift_block(p.positions, p.velocities, v0, self.derivs.acceleration, start,
                            end, now, nxt, tick)  # fmt: skip
                self.scene.box.wrap(p.positions)
                for name in self.evolved:
                    predict_block(evolved_array(p, name), e0[name], self.derivs.rates[name],
                                  start, nxt, tick)  # fmt: skip
                active = end == nxt
                self.derivs, self._old = self._old, self.derivs
            self.time = t_start + length if nxt == n_ticks else t_start + tick * nxt
            self.ctx.dt_last = tick * (nxt - now)
            self.ctx.active = active
            try:
                self._evaluate()
            finally:
                self.ctx.active = None
            with self.timers("integration"):
                new, old = self.derivs, self._old
                # Keep the others' old rates; close the steps that end now.
                close_block(p.velocities, v0, new.acceleration, old.acceleration, active,
                            start, end, tick)  # fmt: skip
                for name in self.evolved:
                    close_block_field(evolved_array(p, name), e0[name], new.rates[name],
                                      old.rates[name], active, start, end, tick)  # fmt: skip
                # New steps for them, aligned on this tick.
                if nxt < n_ticks:
                    dt_lim = self.particle_timesteps()
                    start[active] = nxt
                    end[active] = nxt + self._steps_in_ticks(
                        dt_lim[active], tick, start[active], n_ticks
                    )
                    self._limit_and_wake(start, end, nxt, active, tick)
            self.particle_updates = getattr(self, "particle_updates", 0) + int(active.sum())
            self.steps += 1
            now = nxt

    def _steps_in_ticks(self, dt, tick, start, n_ticks) -> np.ndarray:
        """The largest power of two of ticks within ``dt`` that divides ``start`` (at
        most ``n_ticks``; at least 1, counting in :attr:`bin_underflows` the particles
        whose limit is shorter than one tick)."""
        if not np.all(dt > 0):  # (also catches NaN)
            bad = int(np.flatnonzero(~(dt > 0))[0])
            raise RuntimeError(
                f"time step of a particle is {dt[bad]!r} at t = {self.time:g}: the run is unstable"
            )
        ratio = dt / tick
        self.bin_underflows = getattr(self, "bin_underflows", 0) + int(
            np.count_nonzero(ratio < 1.0)
        )
        steps = _pow2_floor(np.minimum(ratio, n_ticks))
        # Alignment: the largest power of two dividing start (start = 0: any).
        align = np.where(start > 0, start & -start, n_ticks)
        return np.minimum(steps, align)

    def _limit_and_wake(self, start, end, now, active, tick) -> None:
        """The time-step limiter: cap the new steps of the particles due now, and wake
        the others whose step is too long for a neighbour's (see :meth:`cycle`)."""
        lim = self._neighbour_limit(end - start)
        if lim is None:
            return
        allowed = _pow2_floor(lim)
        cut = active & (end - start > allowed)
        end[cut] = start[cut] + allowed[cut]
        # A sleeping particle whose step is too long ends at the next tick aligned for
        # the allowed step (earlier than planned, later than now).
        wake_at = (now // allowed + 1) * allowed
        wake = ~active & (end - start > allowed) & (wake_at < end)
        if not wake.any():
            return
        p = self.particles
        # It drifted since its start with v0 + (end - start) dt/2 a0; the shorter step
        # needs v0 + (wake_at - start) dt/2 a0: take back the difference.
        back = (0.5 * tick * tick) * (now - start[wake]) * (end[wake] - wake_at[wake])
        p.positions[wake] -= back[:, None] * self.derivs.acceleration[wake]
        end[wake] = wake_at[wake]

    # -- checkpoints --------------------------------------------------------------------
    def save_checkpoint(self, path: str | os.PathLike, **extra) -> Path:
        """Write the complete state of this simulation to ``path``, atomically.

        Parameters
        ----------
        path : path
        **extra
            Further picklable objects stored beside the simulation (a driving loop's
            state), returned by :func:`sphastro.io.checkpoint.read_checkpoint`.

        Returns
        -------
        Path
        """
        from .io.checkpoint import write_checkpoint

        return write_checkpoint(path, "simulation", {"simulation": self, **extra})

    @classmethod
    def resume(cls, path: str | os.PathLike, *, progress=None) -> Simulation:
        """The simulation stored in a checkpoint, ready to continue exactly.

        Parameters
        ----------
        path : path
            A checkpoint written by :meth:`run` (``checkpoint=...``) or
            :meth:`save_checkpoint`.
        progress : bool, optional
            Override the progress-bar setting of the stored run.

        Returns
        -------
        Simulation
            Its :meth:`run`, called without arguments, continues the interrupted run to
            its target, with the same checkpoint settings.

        Raises
        ------
        FileNotFoundError, ValueError
            Missing, truncated or foreign file.
        """
        from .io.checkpoint import read_checkpoint

        sim = read_checkpoint(path, "simulation").get("simulation")
        if not isinstance(sim, cls):
            raise ValueError(f"{path}: the checkpoint holds no Simulation")
        if progress is not None:
            sim.progress = bool(progress)
        return sim

    # -- diagnostics --------------------------------------------------------------------
    def energy(self) -> dict[str, float]:
        """Kinetic, internal, potential (from the modules that have one) and total energy
        (code units), at the last evaluation."""
        p = self.particles
        kin = p.kinetic_energy()
        th = p.thermal_energy()
        pot = sum(m.potential_energy(p, self.ctx) for m in self.modules)
        return {"kinetic": kin, "internal": th, "potential": pot, "total": kin + th + pot}

    def conservation(self) -> dict[str, float]:
        """Relative change of total energy and momentum since the start."""
        e0 = self.initial_energy["total"]
        e1 = self.energy()["total"]
        p0 = self.initial_momentum
        p1 = self.particles.momentum()
        # Momentum change is measured against the total |momentum| scale sum m|v| at the end.
        scale = float(
            np.sum(self.particles.masses * np.linalg.norm(self.particles.velocities, axis=1))
        )
        return {
            # Relative to |E(0)|, or absolute when the system starts with no energy.
            "energy_relative_change": abs(e1 - e0) / abs(e0) if e0 else abs(e1 - e0),
            "momentum_change": float(np.linalg.norm(p1 - p0)),
            "momentum_relative_change": float(np.linalg.norm(p1 - p0) / scale) if scale else 0.0,
        }

    def metadata(self) -> dict:
        """Run metadata: modules with parameters, per-module calls and wall time, steps."""
        return {
            "scene": self.scene.name,
            "scene_parameters": dict(self.scene.parameters),
            "physics": [m.name for m in self.modules],
            "module_parameters": {m.name: m.parameters() for m in self.modules},
            "timers": self.timers.as_dict(),
            "time": self.time,
            "steps": self.steps,
            # Particle updates (force evaluations of one particle); steps x N with one
            # global step. (Older checkpoints lack the individual-step counters.)
            "particle_updates": int(getattr(self, "particle_updates", 0)),
            "time_bins": int(getattr(self, "time_bins", 0)),
            "time_bin_underflows": int(getattr(self, "bin_underflows", 0)),
            "wall_time_s": round(self.wall_time, 6),
            "n_particles": self.particles.n,
            **{k: float(v) for k, v in self.conservation().items()},
        }


class _CheckpointEvery:
    """When :meth:`Simulation.run` writes a checkpoint: every N steps or S wall seconds."""

    def __init__(self, path, every_steps, every_seconds):
        self.path = path
        if path is None:
            if every_steps is not None or every_seconds is not None:
                raise ValueError("checkpoint: an interval was given but no checkpoint path")
            return
        if (every_steps is None) == (every_seconds is None):
            raise ValueError(
                "checkpoint: give exactly one of checkpoint_every_steps and "
                "checkpoint_every_seconds"
            )
        if every_steps is not None and (int(every_steps) != every_steps or every_steps < 1):
            raise ValueError(
                f"checkpoint_every_steps: must be a positive integer, got {every_steps!r}"
            )
        if every_seconds is not None and not (np.isfinite(every_seconds) and every_seconds >= 0):
            raise ValueError(
                f"checkpoint_every_seconds: must be a finite time >= 0, got {every_seconds!r}"
            )
        parent = Path(path).parent
        if not parent.is_dir():
            raise FileNotFoundError(f"checkpoint: directory {parent} does not exist")
        self.steps = None if every_steps is None else int(every_steps)
        self.seconds = every_seconds
        self.last = _time.perf_counter()

    def due(self, steps: int) -> bool:
        if self.path is None:
            return False
        if self.steps is not None:
            return steps % self.steps == 0
        now = _time.perf_counter()
        if now - self.last >= self.seconds:
            self.last = now
            return True
        return False


class _Progress:
    """A one-line progress bar on stderr, redrawn at most ten times a second."""

    def __init__(self, t_end: float, t_start: float):
        self.t_end, self.t_start = t_end, t_start
        self.last = 0.0

    def update(self, t: float, steps: int) -> None:
        now = _time.perf_counter()
        if now - self.last < 0.1:
            return
        self.last = now
        span = self.t_end - self.t_start
        frac = 1.0 if span <= 0 else min(max((t - self.t_start) / span, 0.0), 1.0)
        n = int(30 * frac)
        sys.stderr.write(
            f"\r[{'#' * n}{'.' * (30 - n)}] {100 * frac:5.1f}%  t={t:.4g}  steps={steps}"
        )
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write("\r" + " " * 70 + "\r")
        sys.stderr.flush()
