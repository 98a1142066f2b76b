"""3D SPH cost: time per particle update against N, on one and two threads.

A periodic box of uniform gas built from tiles of a glass (no lattice symmetry to flatter
the neighbour search), cubic spline at eta = 1.2 (about 58 neighbours), small random
velocities. For each N it times whole KDK steps (neighbour search when the Verlet lists
expire, density with the h solve, forces, integration) and the density and force loops
alone, and prints microseconds per particle update.

Run: ``python benchmarks/hydro3d.py [--sizes 10000 100000 1000000] [--steps 5]``.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from sphastro import Box, IdealGas, Particles, Scene, Simulation, UnitSystem
from sphastro.physics import Hydrodynamics
from sphastro.physics.hydro import SKIN
from sphastro.scenes.glass import glass


def box_of_gas(n_target: int, seed: int = 0, eta: float = 1.2, extra=None) -> Scene:
    """Uniform periodic gas from glass tiles (or, with ``extra`` positions added, the same
    gas in an open box with those particles at rest)."""
    tile = glass(4096, seed=seed)  # 16^3 particles per tile
    k = max(1, round((n_target / len(tile)) ** (1 / 3)))
    shifts = np.stack(np.meshgrid(*([np.arange(k)] * 3), indexing="ij"), -1).reshape(-1, 3)
    x = (tile[None, :, :] + shifts[:, None, :]).reshape(-1, 3) / k
    rng = np.random.default_rng(seed)
    v = 0.01 * rng.normal(size=x.shape)
    mass = 1.0 / len(x)
    box = Box.periodic_box(np.zeros(3), np.ones(3))
    if extra is not None:
        x = np.vstack([x, extra])
        v = np.vstack([v, np.zeros((len(extra), 3))])
        box = None
    p = Particles(x, v, masses=mass, internal_energy=1.0)
    hydro = Hydrodynamics(IdealGas(5 / 3), kernel="cubic", eta=eta)
    return Scene(p, [hydro], UnitSystem.dimensionless(), box=box)


def measure(n: int, threads: int, steps: int):
    numba.set_num_threads(threads)
    sim = Simulation(box_of_gas(n), progress=False)
    sim.step(sim.timestep())  # warm: compile, first lists
    sim.timers.calls.clear()
    sim.timers.seconds.clear()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(sim.timestep())
    wall = time.perf_counter() - t0
    t = sim.timers
    n_p = sim.particles.n
    per = lambda name: t.seconds.get(name, 0.0) / max(t.calls.get(name, 1), 1) / n_p * 1e6  # noqa: E731
    hydro = sim.modules[0]
    ngb = hydro.neighbour_count.mean()
    # One forced rebuild of the Verlet lists: in a static box the lists never expire,
    # in a dynamic run they are rebuilt every few steps.
    t0 = time.perf_counter()
    hydro._neighbours(sim.particles.positions, sim.particles.smoothing_length, sim.ctx,
                      rebuild=True)  # fmt: skip
    build = (time.perf_counter() - t0) / n_p * 1e6
    return (
        n_p,
        wall / steps / n_p * 1e6,
        per("hydro/density"),
        per("hydro/forces"),
        build,
        t.calls.get("hydro/neighbour_search", 0),
        ngb,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    ap.add_argument("--steps", type=int, default=5)
    args = ap.parse_args()
    print("3D uniform periodic gas (glass), cubic spline, eta = 1.2; times in us per particle")
    head = (f"{'N':>8} {'threads':>7} {'step':>8} {'density':>8} {'forces':>8} "
            f"{'search':>8} {'builds':>6} {'list/p':>7} {'speed-up':>8}")  # fmt: skip
    print(head)
    print("-" * len(head))
    for n in args.sizes:
        one = None
        for threads in (1, 2):
            n_p, step, dens, forc, search, builds, ngb = measure(n, threads, args.steps)
            one = one or step
            print(f"{n_p:>8} {threads:>7} {step:>8.2f} {dens:>8.2f} {forc:>8.2f} {search:>8.2f} "
                  f"{builds:>6} {ngb:>7.1f} {one / step:>8.2f}", flush=True)  # fmt: skip
    print("step: whole KDK step (no list rebuild happened in these steps: the gas is at rest);")
    print(f"search: one rebuild of the Verlet lists ({SKIN:.0%} skin), needed every few steps")
    print("in a dynamic run (see the run's list builds), so add that share of it per step.")


if __name__ == "__main__":
    main()
