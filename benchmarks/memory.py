"""Memory per particle: the peak resident memory of a short run against N.

Each case runs in a fresh process (so one case's arrays and compiled code do not count
towards the next): build the scene, then take a few steps. The slope of the peak memory
between two sizes is the memory per particle; the intercept (interpreter, Numba, compiled
kernels) is the fixed cost. ``sphastro.budget`` refuses runs whose estimate exceeds the
memory available, using these slopes with a margin; ``tests/test_bad_input.py`` checks
that the budget's figures stay above the stored measurement.

Cases: ``sod`` (the 1D shock tube of ``sphastro sod``: hydro with artificial viscosity)
and ``planet`` (the scene ``sphastro planet`` relaxes,
:func:`sphastro.scenes.planets.relaxation_scene`: hydro, self-gravity tree, damping, on
the stretched lattice with h from the Lane-Emden density).

Run: ``python benchmarks/memory.py [--steps 3] [--write docs/data/bench_memory.ecsv]``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys

CASES = {"sod": (50_000, 400_000), "planet": (10_000, 80_000)}
#: Particles of the run that compiles (or loads) every kernel of a case first.
WARM_UP = 2000

_CHILD = r"""
import resource, sys, json
import astropy.units as u
case, n, steps = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
from sphastro import Simulation
if case == "sod":
    from sphastro import scenes
    scene = scenes.shock_tube(n_particles=n)
else:
    from sphastro import UnitSystem
    from sphastro.scenes.planets import relaxation_scene
    units = UnitSystem(length=1 * u.R_jup, mass=1 * u.M_jup)
    scene, _, _ = relaxation_scene(n, 1.0, units)
sim = Simulation(scene, progress=False)
for _ in range(steps):
    sim.step(sim.timestep())
print(json.dumps({"n": sim.particles.n,
                  "peak_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}))
"""


def measure(case: str, n: int, steps: int) -> dict:
    out = subprocess.run([sys.executable, "-c", _CHILD, case, str(n), str(steps)],
                         check=True, capture_output=True, text=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--write", help="write the table (ECSV, with metadata) to this path")
    args = ap.parse_args()
    rows = []
    head = f"{'case':>7} {'N small':>9} {'N large':>9} {'peak small':>11} {'peak large':>11} "
    head += f"{'bytes/particle':>15} {'fixed MB':>9}"
    print(head)
    print("-" * len(head))
    for case, (n1, n2) in CASES.items():
        # A small run first, not kept, so that no measured process compiles a kernel
        # (Numba's cache is stale after any edit of its module; LLVM's memory would count).
        measure(case, WARM_UP, args.steps)
        a, b = measure(case, n1, args.steps), measure(case, n2, args.steps)
        slope = (b["peak_bytes"] - a["peak_bytes"]) / (b["n"] - a["n"])
        fixed = a["peak_bytes"] - slope * a["n"]
        rows.append((case, a["n"], b["n"], a["peak_bytes"], b["peak_bytes"], slope, fixed))
        print(f"{case:>7} {a['n']:>9} {b['n']:>9} {a['peak_bytes'] / 1e6:>9.0f}MB "
              f"{b['peak_bytes'] / 1e6:>9.0f}MB {slope:>15.0f} {fixed / 1e6:>9.0f}")  # fmt: skip
    if args.write:
        from astropy.table import Table

        from sphastro.io import write_table

        names = ("case", "n_small", "n_large", "peak_small", "peak_large",
                 "bytes_per_particle", "fixed_bytes")  # fmt: skip
        table = Table(rows=rows, names=names)
        table.meta.update(
            command="python benchmarks/memory.py " + " ".join(sys.argv[1:]),
            date=datetime.date.today().isoformat(),
            machine=platform.platform(),
            cpus=os.cpu_count(),
            python=platform.python_version(),
            steps=args.steps,
            what="peak resident memory (ru_maxrss) of a fresh process that builds the scene "
            "and takes the steps",
        )
        write_table(table, args.write)
        print(f"wrote {args.write}")


if __name__ == "__main__":
    main()
