"""Hard cases for the neighbour search, timed: extreme neighbour numbers and one particle
far from the rest.

The test suite checks that these cases run, stay physical and do the expected work
(``tests/test_hard_cases.py``); what they cost in time is measured here, since a timed
unit test is noise on a shared machine. A periodic box of uniform gas (glass tiles, about
N particles) is stepped at eta = 0.8, 1.2 and 2.0 (about 17, 58 and 270 neighbours in the
kernel): the cost per step and per listed neighbour pair. Then the same gas in an open
box, with and without one particle 20 box lengths away (its h grows to reach the gas): the
cost per step of both.

Run: ``python benchmarks/neighbours.py [--n 4096] [--steps 10]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from hydro3d import box_of_gas

from sphastro import Simulation


def per_step(sim: Simulation, steps: int) -> float:
    """Wall seconds per step over the next ``steps`` steps (after one warm-up step)."""
    sim.step(sim.timestep())
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(sim.timestep())
    return (time.perf_counter() - t0) / steps


def row(label: str, scene, steps: int) -> float:
    """Print one row; return the cost per listed pair (s)."""
    sim = Simulation(scene, progress=False)
    wall = per_step(sim, steps)
    n = sim.particles.n
    pairs = sim.modules[0].neighbour_count.sum()
    print(f"{label:<28} {n:>6} {pairs / n:>9.0f} {wall * 1e3:>9.2f} {wall / pairs * 1e9:>8.1f}")
    return wall / pairs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4096, help="particles of the gas (about)")
    ap.add_argument("--steps", type=int, default=10)
    args = ap.parse_args()
    print(f"{'case':<28} {'N':>6} {'list/part':>9} {'ms/step':>9} {'ns/pair':>8}")
    for eta in (0.8, 1.2, 2.0):
        row(f"periodic, eta = {eta}", box_of_gas(args.n, eta=eta), args.steps)
    row("open box", box_of_gas(args.n, extra=np.zeros((0, 3))), args.steps)
    row("open box + far particle", box_of_gas(args.n, extra=np.array([[20.5, 0.5, 0.5]])),
        args.steps)  # fmt: skip


if __name__ == "__main__":
    main()
