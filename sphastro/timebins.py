r"""Individual (block) time steps: the scheduler of :class:`~sphastro.Simulation`.

With ``Simulation(time_bins=K)`` each particle steps with the largest
:math:`\Delta t_\mathrm{min} 2^b \le \Delta t_i` (``b = 0..K``), see
:meth:`BlockSteps.cycle`; the Saitoh & Makino (2009) limiter keeps neighbours within a
factor :data:`LIMITER_RATIO` of each other's steps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .core.neighbours.packed import next_neighbour
from .core.pairs import pair_separation
from .integrate import (
    check_step_limit,
    close_block,
    close_block_field,
    drift_block,
    evolved_array,
    predict_block,
)

__all__ = ["BlockSteps", "MAX_TIME_BINS", "SUB_LEVELS", "LIMITER_RATIO"]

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
def _neighbour_min(start, index, steps, rows, x, h, kappa, size, periodic, out):
    """``out[i]``: the smallest ``steps[j]`` over the kernel neighbours of each ``i`` in
    ``rows``: the listed j closer than :math:`\\kappa \\max(h_i, h_j)`, the pairs that
    interact. (Not every listed j: a Verlet list also holds its margin's particles,
    which depend on when it was built, so the steps would too; found as a 3e-5 gap
    between a re-sorted run and the same run unsorted, whose lists were built at other
    times, where round-off gives 3e-16.)"""
    dim = x.shape[1]
    for t in prange(rows.size):
        i = rows[t]
        dx = np.empty(dim)
        s = steps[i]
        p = start[i]
        end = start[i + 1]
        while p < end:
            j, p = next_neighbour(index, p, i)
            reach = kappa * max(h[i], h[j])
            if steps[j] < s and pair_separation(x, i, j, size, periodic, dx) < reach * reach:
                s = steps[j]
        out[i] = s


class BlockSteps:
    """The state and the cycle of individual time steps.

    Parameters
    ----------
    levels : int
        K, the number of levels above the smallest step (1..:data:`MAX_TIME_BINS`).

    Attributes
    ----------
    bin_underflows : int
        Particle steps whose limit was shorter than one tick (taken as one tick).
    """

    def __init__(self, levels: int):
        self.levels = int(levels)
        self.bin_underflows = 0

    def _neighbour_limit(self, sim, steps: np.ndarray) -> np.ndarray | None:
        """``LIMITER_RATIO`` times the smallest step (in ticks) among each particle's
        kernel neighbours, or None when no module keeps neighbour lists."""
        provider = sim.ctx.provider("neighbour_lists")
        if provider is not None:
            lists = provider.neighbour_lists
            if lists is not None:
                # Only a step longer than LIMITER_RATIO times the shortest can exceed
                # the limit: search the lists of those particles alone.
                out = np.full(steps.size, int(steps.max()), dtype=np.int64)
                rows = np.flatnonzero(steps > LIMITER_RATIO * steps.min())
                p = sim.particles
                box = sim.ctx.box
                _neighbour_min(lists[0], lists[1], steps, rows, p.positions,
                               p.smoothing_length, float(provider.kappa), box.size,
                               box.periodic, out)  # fmt: skip
                return LIMITER_RATIO * out
        return None

    def cycle(self, sim, t_end: float) -> None:
        r"""Advance from a synchronised state by one cycle of individual time steps.

        At the start every particle is synchronised, with its limit :math:`\Delta t_i`
        (:meth:`Simulation.particle_timesteps
        <sphastro.Simulation.particle_timesteps>`). The cycle lasts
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
        ``LIMITER_RATIO`` = 4 times longer than any of its kernel neighbours (those closer
        than :math:`\kappa \max(h_i, h_j)`, whatever else its Verlet list holds), and
        a particle whose neighbour drops to a shorter step is woken up: its step is cut
        short to end at the next tick aligned for the allowed step (its drift so far
        corrected to the shorter step's half-kick velocity), so that a shock meets no
        particle asleep on a long step.
        """
        p = sim.particles
        n = p.n
        dt_lim = sim.particle_timesteps()
        sim.count_step_limits()
        tau = float(dt_lim.min())
        check_step_limit(tau, sim.time)
        remaining = t_end - sim.t
        if tau == np.inf:  # nothing limits any step: one step to t_end
            dt_lim = np.full(n, remaining)
            tau = remaining
        sim.check_step(tau)
        length = tau * 2.0**self.levels
        # Land on t_end exactly: the cycles left to it, all of one length (not a full
        # cycle and a sliver, which would make the sliver's steps tiny).
        length = remaining / math.ceil(remaining / length * (1 - 1e-12))
        n_ticks = 1 << (self.levels + SUB_LEVELS)
        tick = length / n_ticks
        t_start = sim.t
        start = np.zeros(n, dtype=np.int64)
        end = self._steps_in_ticks(sim, dt_lim, tick, start, n_ticks)
        lim = self._neighbour_limit(sim, end)
        if lim is not None:
            end = np.minimum(end, _pow2_floor(lim))
        # Neither the limits nor the limiter's bound is needed again: held through the
        # cycle's force evaluations they were 16 bytes a particle at the run's memory
        # peak (the gravity walk of the collision at 10^6).
        del dt_lim, lim
        v0 = p.velocities.copy()
        e0 = {name: evolved_array(p, name).copy() for name in sim.evolved}
        now = 0
        while now < n_ticks:
            nxt = int(end.min())
            with sim.timers("integration"):
                # Drift everyone with its half-step velocity; predict v and the fields.
                drift_block(p.positions, p.velocities, v0, sim.derivs.acceleration, start,
                            end, now, nxt, tick)  # fmt: skip
                sim.scene.box.wrap(p.positions)
                for name in sim.evolved:
                    predict_block(evolved_array(p, name), e0[name], sim.derivs.rates[name],
                                  start, nxt, tick)  # fmt: skip
                active = end == nxt
                sim.derivs, sim._old = sim._old, sim.derivs
            sim.t = t_start + length if nxt == n_ticks else t_start + tick * nxt
            sim.ctx.dt_last = tick * (nxt - now)
            sim.ctx.active = active
            try:
                sim._evaluate()
            finally:
                sim.ctx.active = None
            with sim.timers("integration"):
                new, old = sim.derivs, sim._old
                # Keep the others' old rates; close the steps that end now.
                close_block(p.velocities, v0, new.acceleration, old.acceleration, active,
                            start, end, tick)  # fmt: skip
                for name in sim.evolved:
                    close_block_field(evolved_array(p, name), e0[name], new.rates[name],
                                      old.rates[name], active, start, end, tick)  # fmt: skip
                # New steps for them, aligned on this tick.
                if nxt < n_ticks:
                    dt_lim = sim.particle_timesteps()
                    sim.count_step_limits(active)
                    start[active] = nxt
                    end[active] = nxt + self._steps_in_ticks(
                        sim, dt_lim[active], tick, start[active], n_ticks
                    )
                    del dt_lim
                    self._limit_and_wake(sim, start, end, nxt, active, tick)
            sim.particle_updates += int(active.sum())
            sim.steps += 1
            now = nxt

    def _steps_in_ticks(self, sim, dt, tick, start, n_ticks) -> np.ndarray:
        """The largest power of two of ticks within ``dt`` that divides ``start`` (at
        most ``n_ticks``; at least 1, counting in :attr:`bin_underflows` the particles
        whose limit is shorter than one tick)."""
        if not np.all(dt > 0):  # (also catches NaN)
            bad = int(np.flatnonzero(~(dt > 0))[0])
            raise RuntimeError(
                f"time step of a particle is {dt[bad]!r} at t = {sim.t:g}: the run is unstable"
            )
        ratio = dt / tick
        self.bin_underflows += int(np.count_nonzero(ratio < 1.0))
        steps = _pow2_floor(np.minimum(ratio, n_ticks))
        # Alignment: the largest power of two dividing start (start = 0: any).
        align = np.where(start > 0, start & -start, n_ticks)
        return np.minimum(steps, align)

    def _limit_and_wake(self, sim, start, end, now, active, tick) -> None:
        """The time-step limiter: cap the new steps of the particles due now, and wake
        the others whose step is too long for a neighbour's (see :meth:`cycle`)."""
        lim = self._neighbour_limit(sim, end - start)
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
        p = sim.particles
        # It drifted since its start with v0 + (end - start) dt/2 a0; the shorter step
        # needs v0 + (wake_at - start) dt/2 a0: take back the difference.
        back = (0.5 * tick * tick) * (now - start[wake]) * (end[wake] - wake_at[wake])
        p.positions[wake] -= back[:, None] * sim.derivs.acceleration[wake]
        end[wake] = wake_at[wake]
