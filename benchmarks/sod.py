"""Sod shock tube benchmark: accuracy and cost against N.

Prints a table: N (particles in the tube), particles in the periodic domain, steps, wall
time after compilation, time per particle-step, L1 errors (density, velocity, pressure),
|dE/E|. Run: ``python benchmarks/sod.py [--serial] [--repeat K]``.
"""

from __future__ import annotations

import argparse
import time

from sphastro import Simulation, scenes


def run(n: int, parallel: bool, repeat: int):
    best = None
    for _ in range(repeat):
        scene = scenes.shock_tube(n_particles=n, parallel=parallel)
        t0 = time.perf_counter()
        sim = Simulation(scene, progress=False).run()
        wall = time.perf_counter() - t0
        if best is None or wall < best[0]:
            best = (wall, sim)
    wall, sim = best
    table = scenes.results_table(sim)
    return wall, sim, table.meta


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--serial", action="store_true", help="single-threaded loops")
    ap.add_argument("--repeat", type=int, default=3, help="take the best of K runs (3)")
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000, 4000, 8000])
    args = ap.parse_args()
    parallel = not args.serial
    # Compile (and fill Numba's cache) before timing.
    Simulation(scenes.shock_tube(n_particles=100, t_end=0.01, parallel=parallel)).run()
    print(f"Sod shock tube, t = 0.2, cubic kernel, {'parallel' if parallel else 'serial'}")
    head = (f"{'N':>6} {'N_domain':>8} {'steps':>6} {'wall [s]':>9} {'us/(p*step)':>11} "
            f"{'L1 rho':>9} {'L1 v':>9} {'L1 P':>9} {'|dE/E|':>8}")  # fmt: skip
    print(head)
    print("-" * len(head))
    for n in args.sizes:
        wall, sim, m = run(n, parallel, args.repeat)
        per = wall / (sim.steps * sim.particles.n) * 1e6
        print(
            f"{n:>6} {sim.particles.n:>8} {sim.steps:>6} {wall:>9.3f} {per:>11.3f} "
            f"{m['L1_density']:>9.3e} {m['L1_velocity']:>9.3e} {m['L1_pressure']:>9.3e} "
            f"{m['energy_relative_change']:>8.1e}",
            flush=True,
        )


if __name__ == "__main__":
    main()
