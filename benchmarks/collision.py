"""The collision benchmark: ``sphastro collide`` with its defaults, timed, its numbers kept.

Two Jupiters (n = 1 polytropes, 2 x 10^4 particles together), head-on at the mutual escape
speed from 4 R_J apart, to 20 h, three levels of individual time steps: the run that
``docs/planets.rst`` reports. Each repeat runs the command in this process (the planets
are relaxed first, outside the timed run) and reads back its ``diagnostics.ecsv``: the
wall time of the run itself (without relaxation and compilation), steps, particle updates,
energy error, bound remnant, ejecta, the pre-contact orbit error against rebound, and the
seconds of each timer. Nothing else should run on the machine meanwhile (two threads).

With ``--threads 1 2`` the runs are repeated with each number of threads in turn, back to
back in one process (``numba.set_num_threads``): the same-day thread scaling that
``docs/data/bench_collision_threads.ecsv`` keeps. Likewise ``--resort-builds 0 20`` repeats
them with each interval of the particles' re-sorts
(:data:`sphastro.simulation.RESORT_BUILDS`, in neighbour-list builds; 0: never re-sorted
after the start), the comparison that ``docs/data/bench_collision_resort.ecsv`` keeps;
and ``--list-checks on off`` with the direct checks of the lists that fail the Verlet bound
and without them (:data:`sphastro.physics.hydro.CHECK_FRACTION` and ``GROWTH_ROOM`` 0: the
bound alone decides, as before the checks), the comparison of
``docs/data/bench_collision_checks.ecsv``; ``--check-fraction 0.25 0.5 ...`` with each
largest fraction of the particles whose lists are checked rather than rebuilt
(:data:`sphastro.physics.hydro.CHECK_FRACTION`), the sweep of
``docs/data/bench_collision_check_fraction.ecsv``.

Run: ``python benchmarks/collision.py [--repeats 1] [--threads K ...] [--resort-builds K ...]
[--list-checks on off] [--check-fraction F ...] [--write docs/data/bench_collision.ecsv]
[-- extra sphastro collide options]``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys

import numba
from astropy.table import Table

import sphastro.physics.hydro
import sphastro.simulation
from sphastro.studies.collision import one as run_once


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--threads", type=int, nargs="+", default=None,
                    help="run with each of these thread counts in turn (default: all)")  # fmt: skip
    ap.add_argument("--resort-builds", type=int, nargs="+", default=None,
                    help="run with each of these re-sort intervals in turn (list builds; "
                         "0: never; default: RESORT_BUILDS)")  # fmt: skip
    ap.add_argument("--list-checks", nargs="+", choices=("on", "off"), default=["on"],
                    help="run with the direct checks of the lists that fail the Verlet "
                         "bound, and/or without them (default: on)")  # fmt: skip
    ap.add_argument("--check-fraction", type=float, nargs="+", default=None,
                    help="run with each of these largest fractions of the particles whose "
                         "lists are checked, not rebuilt (default: CHECK_FRACTION)")  # fmt: skip
    ap.add_argument("--write", help="write the table (ECSV, with metadata) to this path")
    ap.add_argument("extra", nargs="*", help="more options of sphastro collide (after --)")
    args = ap.parse_args()
    threads = args.threads or [numba.get_num_threads()]
    if max(threads) > numba.config.NUMBA_NUM_THREADS or min(threads) < 1:
        ap.error(f"--threads: between 1 and {numba.config.NUMBA_NUM_THREADS} (NUMBA_NUM_THREADS)")
    resorts = args.resort_builds or [sphastro.simulation.RESORT_BUILDS]
    if min(resorts) < 0:
        ap.error("--resort-builds: 0 (never) or a positive number of list builds")
    hydro = sphastro.physics.hydro
    fractions = args.check_fraction or [hydro.CHECK_FRACTION]
    if min(fractions) < 0 or max(fractions) > 1:
        ap.error("--check-fraction: fractions of the particles, between 0 and 1")
    rows = []
    checks = []  # in the order asked for; off, the bound alone, is one case
    for c in args.list_checks:
        checks += ([("on", (f, hydro.GROWTH_ROOM)) for f in fractions] if c == "on"
                   else [("off", (0.0, 0.0))])  # fmt: skip
    cases = [(k, t, b, c) for k in range(args.repeats) for t in threads for b in resorts
             for c in checks]  # fmt: skip
    for k, n_threads, builds, (check, (fraction, room)) in cases:
        numba.set_num_threads(n_threads)
        # (0: never; the run compares the builds since the last sort with it)
        sphastro.simulation.RESORT_BUILDS = builds or 2**62
        hydro.CHECK_FRACTION, hydro.GROWTH_ROOM = fraction, room
        rows.append(run_once(args.extra))
        r = rows[-1]
        r["resort_builds"] = builds
        r["list_checks"] = check
        r["check_fraction"] = fraction
        print(f"run {k + 1}, {n_threads} thread(s), re-sort every {builds or 'never'}, "
              f"list checks {check} (fraction {fraction:g}): "
              f"{r['wall_time']:.1f} s, {r['steps']} steps, "
              f"{r['particle_updates']:.4g} updates "
              f"({r['wall_time'] / r['particle_updates'] * 1e6:.2f} us each), "
              f"|dE/E| {r['energy_relative_change']:.3e}", flush=True)  # fmt: skip
    if args.write:
        from sphastro.io import write_table

        table = Table(rows=rows)
        table.meta.update(
            command="python benchmarks/collision.py " + " ".join(sys.argv[1:]),
            collide_options=["--no-plot", "-q", *args.extra],
            date=datetime.date.today().isoformat(),
            machine=platform.platform(),
            cpus=os.cpu_count(),
            threads=sorted(set(threads)) if args.threads else numba.get_num_threads(),
            resort_builds=sorted(set(resorts)),
            list_checks=list(args.list_checks),
            check_fraction=[float(f) for f in fractions],
            python=platform.python_version(),
            numba=numba.__version__,
        )
        write_table(table, args.write)
        print(f"wrote {args.write}")


if __name__ == "__main__":
    main()
