"""The collision against N: cost per particle update by component, steps and peak memory.

For each N (both planets together; default 2 x 10^4, 10^5 and 10^6) a fresh process

1. builds one n = 1 Jupiter of N/2 particles (:func:`sphastro.scenes.planet`) relaxed for
   only ``RELAX_TIME`` dynamical times (tolerances that any state meets): a full
   relaxation of 5 x 10^5 particles would take hours, and what is measured here is the
   cost of a step, not the equilibrium;
2. collides it with itself as ``sphastro collide --target`` does (its defaults, three
   levels of individual time steps) but from ``SEPARATION`` (the surfaces 0.02 (R_t + R_i)
   apart, so that the contact falls early in the window) to ``T_END``, the same physical
   time for every N, with ``DIAGNOSTICS`` diagnostics rows (see there) and no files,
   the planet let go once the scene holds its copies (as ``sphastro collide`` does; the
   tables up to ``docs/data/bench_scaling_packed.ecsv`` kept it, about 45 bytes a
   particle of the peak);
3. reports the run's wall time, steps, particle updates and timers (as
   ``sphastro bench collision``), its peak resident memory (``ru_maxrss``; the
   relaxation's planet has half the particles, so the collision sets the peak), and its
   last neighbour lists: neighbours a particle, words a neighbour (1 for an offset of up
   to :data:`~sphastro.core.neighbours.packed.NEAR` places, 2 beyond) and bytes a
   particle.

The table has, per N, the microseconds per particle update of each timer and in all,
and the peak memory: per particle, and between consecutive N (the slope, without the
interpreter's and Numba's fixed ~200 MB). ``docs/data/bench_scaling.ecsv`` keeps the
default run; the docs' "Accuracy and cost" page plots it. A short run of ``WARM_UP``
particles goes first and is not kept, so that no measured process compiles a kernel.
Run nothing else meanwhile.

Run: ``python benchmarks/scaling.py [--sizes 20000 100000 1000000] [--t-end '0.1 h']
[--write docs/data/bench_scaling.ecsv]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np
from astropy.table import QTable

SIZES = (20_000, 100_000, 1_000_000)
#: Relaxation of the planets, in dynamical times (see the module notes).
RELAX_TIME = 0.1
#: Initial distance of the centres, in units of R_t + R_i.
SEPARATION = 1.02
T_END = "0.1 h"
#: Diagnostics rows after the start: outputs end the cycles of individual time steps, so
#: the 81 rows of ``sphastro collide`` would cut a short window into one-step cycles.
DIAGNOSTICS = 4
#: Particles of the run that compiles (or loads) every kernel before the measured ones.
WARM_UP = 2000

_CHILD = r"""
import json, resource, sys, time
import astropy.units as u
n, t_end = int(sys.argv[1]), sys.argv[2]
separation, relax_time, rows = float(sys.argv[3]), float(sys.argv[4]), int(sys.argv[5])
from sphastro.cli.collide import DEFAULT_TIME_BINS
from sphastro.runs import run_collision
from sphastro.scenes import collision, planet
from sphastro.studies.collision import numbers
t0 = time.perf_counter()
body = planet(n_particles=n // 2, tolerance=1e9, kinetic_tolerance=1e9, min_time=relax_time,
              check_every=relax_time, progress=False)
t_relax = time.perf_counter() - t0
t_end = u.Quantity(t_end)
scene = collision(body, body, separation=separation, t_end=t_end)
del body  # as sphastro collide does: the scene holds its own copies
run = run_collision(scene, time_bins=DEFAULT_TIME_BINS, diagnostics_every=t_end / rows)
row = numbers(run.diagnostics)
row["relaxation_wall_time"] = t_relax
row["peak_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
hydro = run.simulation.ctx.provider("neighbour_lists")
start, words = hydro.neighbour_lists
listed = int(hydro.neighbour_count.sum())
row["neighbours_per_particle"] = listed / n
row["list_words_per_neighbour"] = words.size / listed
row["list_bytes_per_particle"] = (words.nbytes + start.nbytes) / n
print(json.dumps(row))
"""


def measure(n: int, t_end: str) -> dict:
    """One N in a fresh process (see the module notes)."""
    out = subprocess.run([sys.executable, "-c", _CHILD, str(n), t_end, str(SEPARATION),
                          str(RELAX_TIME), str(DIAGNOSTICS)], check=True, capture_output=True,
                         text=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def table_of(rows: list[dict], t_end: str) -> QTable:
    """The rows with the per-update costs and the memory slopes added."""
    from sphastro.studies import machine_meta
    from sphastro.studies.collision import TIMERS, timer_column

    rows = sorted(rows, key=lambda r: r["n_particles"])
    for k, r in enumerate(rows):
        for name in TIMERS:
            r["us_" + timer_column(name)[2:]] = r[timer_column(name)] / r["particle_updates"] * 1e6
        r["bytes_per_particle"] = r["peak_bytes"] / r["n_particles"]
        if k == 0:
            r["bytes_per_particle_slope"] = np.nan
        else:
            prev = rows[k - 1]
            r["bytes_per_particle_slope"] = (r["peak_bytes"] - prev["peak_bytes"]) / (
                r["n_particles"] - prev["n_particles"]
            )
    table = QTable(rows=rows)
    table.meta.update(machine_meta())
    table.meta.update(
        {
            "study": "scaling",
            "problem": f"the collision of sphastro collide --target (a planet of N/2 relaxed "
            f"{RELAX_TIME} dynamical times) from separation {SEPARATION} to {t_end}, "
            f"{DIAGNOSTICS} diagnostics rows, defaults otherwise",
            "t_end": t_end,
            "separation": SEPARATION,
            "relax_time_dynamical": RELAX_TIME,
        }
    )
    return table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--t-end", default=T_END, help=f"physical time of each run ({T_END})")
    ap.add_argument("--write", help="write the table (ECSV, with metadata) to this path")
    ap.add_argument("--plot", help="write the per-update cost by timer (PNG) to this path")
    args = ap.parse_args()
    rows = []
    head = (f"{'N':>8} {'steps':>6} {'updates':>10} {'wall [s]':>9} {'us/update':>9} "
            f"{'peak MB':>8} {'B/particle':>10} {'|dE/E|':>8} {'words/ngb':>9}")  # fmt: skip
    # A short run first, not kept: a kernel compiled in a measured child (Numba's cache
    # is stale after any edit of its module) added 170 MB to the peak of 2 x 10^4. It
    # runs as long as the measured ones, so that its lists are built again (with a
    # guess of their lengths) as theirs are.
    measure(WARM_UP, args.t_end)
    print(head)
    print("-" * len(head))
    for n in args.sizes:
        r = measure(n, args.t_end)
        rows.append(r)
        print(f"{r['n_particles']:>8} {r['steps']:>6} {r['particle_updates']:>10.3e} "
              f"{r['wall_time']:>9.1f} {r['us_per_update']:>9.2f} {r['peak_bytes'] / 1e6:>8.0f} "
              f"{r['peak_bytes'] / r['n_particles']:>10.0f} "
              f"{r['energy_relative_change']:>8.1e} {r['list_words_per_neighbour']:>9.3f}",
              flush=True)  # fmt: skip
    table = table_of(rows, args.t_end)
    print("memory between sizes (bytes per particle):",
          ", ".join(f"{x:.0f}" for x in table["bytes_per_particle_slope"][1:]))  # fmt: skip
    if args.write:
        from sphastro.io import write_table

        table.meta["command"] = "python benchmarks/scaling.py " + " ".join(sys.argv[1:])
        write_table(table, args.write)
        print(f"wrote {args.write}")
    if args.plot:
        from sphastro.studies.collision import plot

        plot(table, args.plot)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
