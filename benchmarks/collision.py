"""The collision benchmark: ``sphastro collide`` with its defaults, timed, its numbers kept.

Two Jupiters (n = 1 polytropes, 2 x 10^4 particles together), head-on at the mutual escape
speed from 4 R_J apart, to 20 h, three levels of individual time steps: the run that
``docs/planets.rst`` reports. Each repeat runs the command in this process (the planets
are relaxed first, outside the timed run) and reads back its ``diagnostics.ecsv``: the
wall time of the run itself (without relaxation and compilation), steps, particle updates,
energy error, bound remnant, ejecta, the pre-contact orbit error against rebound, and the
seconds of each timer. Nothing else should run on the machine meanwhile (two threads).

Run: ``python benchmarks/collision.py [--repeats 1] [--write docs/data/bench_collision.ecsv]
[-- extra sphastro collide options]``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import tempfile
from pathlib import Path

import astropy.units as u
import numba
from astropy.table import QTable, Table

from sphastro.cli import main as sphastro

TIMERS = ("self_gravity/tree_walk", "self_gravity/tree_build", "hydro/forces", "hydro/density",
          "hydro/neighbour_search", "hydro/verlet_test", "integration")  # fmt: skip


def run_once(extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory() as tmp, open(os.devnull, "w") as quiet:
        out = Path(tmp) / "collision"
        stdout, sys.stdout = sys.stdout, quiet  # the command's own summary
        try:
            sphastro(["collide", "--output", str(out), "--no-plot", "-q", *extra])
        finally:
            sys.stdout = stdout
        d = QTable.read(out / "diagnostics.ecsv")
    m, run = d.meta, d.meta["run"]
    timers = run["timers"]
    row = {
        "wall_time": float(u.Quantity(run["wall_time"]).to_value(u.s)),
        "relaxation_wall_time": float(u.Quantity(m["relaxation_wall_time"]).to_value(u.s)),
        "steps": int(run["steps"]),
        "particle_updates": int(run["particle_updates"]),
        "n_particles": int(run["n_particles"]),
        "energy_relative_change": float(m["energy_relative_change"]),
        "bound_mass_mjup": float(d["bound_mass"][-1].to_value(u.M_jup)),
        "ejected_mass_fraction": float(m["ejected_mass_fraction"]),
        "max_ejecta_speed_kms": float(u.Quantity(m["max_ejecta_speed"]).to_value(u.km / u.s)),
        "precontact_orbit_error": float(m["max_precontact_separation_error"] or float("nan")),
    }
    for name in TIMERS:
        entry = timers.get(name)
        row["t_" + name.replace("/", "_")] = (
            float(u.Quantity(entry["wall_time"]).to_value(u.s)) if entry else float("nan")
        )
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--write", help="write the table (ECSV, with metadata) to this path")
    ap.add_argument("extra", nargs="*", help="more options of sphastro collide (after --)")
    args = ap.parse_args()
    rows = []
    for k in range(args.repeats):
        rows.append(run_once(args.extra))
        r = rows[-1]
        print(f"run {k + 1}: {r['wall_time']:.1f} s, {r['steps']} steps, "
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
            threads=numba.get_num_threads(),
            python=platform.python_version(),
            numba=numba.__version__,
        )
        write_table(table, args.write)
        print(f"wrote {args.write}")


if __name__ == "__main__":
    main()
