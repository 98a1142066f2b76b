"""Why the collision takes the steps it takes: its step criteria, Courant factor and softening.

The default collision (``sphastro collide``: 2 x 10^4 particles, 20 h, three levels of
individual time steps) is run once per setting below, and each row keeps the steps, the
particle updates, the share of the particle steps that each criterion set
(``Simulation.step_limits``: ``hydro/courant``, ``hydro/energy``, ``acceleration``), the
energy error 3 h in (after contact) and at 20 h, the bound remnant, the ejecta and the
pre-contact orbit against rebound. The settings:

- ``C 0.5, softening at h``: sphastro's collision before 2026-12-20 (Courant 0.5,
  softening at h capped at twice the planets' surface h);
- ``C 0.75, softening at h``: SWIFT's time step (CFL 0.2 is ``dt = 0.4 H / v_sig`` with
  H the kernel support; at SWIFT's 48 neighbours against our 58, that is Courant 0.75 in
  ``dt = C h / v_sig``);
- ``C 0.75, fixed softening``: the same with the softening at 0.4 times the surface h
  (0.05 R_J here, kernel support 0.10 R_J, below every particle's h; SWIFT softens with
  one length too).

All three use the gravity tree's geometric criterion at opening angle 0.5, the default
when they were stored (the options in the stored table predate ``GEOMETRIC_TREE``, which
names it now). The same with Courant 0.7 and the fixed softening is
``docs/data/bench_collision_geometric.ecsv``; the default (the relative tree criterion
too) is ``docs/data/bench_collision.ecsv``.

Wall times are single runs; run nothing else meanwhile.

Run: ``python benchmarks/step_criteria.py [--write docs/data/collision_steps.ecsv]``.
"""

from __future__ import annotations

import argparse

from astropy.table import QTable

from sphastro.studies import machine_meta
from sphastro.studies.collision import STEP_LIMITS, limit_column, one

#: The tree as these runs had it (before the relative criterion became the default).
GEOMETRIC_TREE = ["--opening-angle", "0.5", "--force-accuracy", "none"]
SETTINGS = {
    "C 0.5, softening at h": ["--courant", "0.5", "--max-softening", "2", *GEOMETRIC_TREE],
    "C 0.75, softening at h": ["--courant", "0.75", "--max-softening", "2", *GEOMETRIC_TREE],
    "C 0.75, fixed softening": ["--courant", "0.75", "--max-softening", "0.4", *GEOMETRIC_TREE],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", help="write the table (ECSV, with metadata) to this path")
    ap.add_argument("--only", nargs="*", choices=list(SETTINGS), help="run only these settings")
    args = ap.parse_args()
    rows = []
    for label, options in SETTINGS.items():
        if args.only and label not in args.only:
            continue
        row = {"setting": label, "options": " ".join(options), **one(options)}
        rows.append(row)
        print(f"{label:26s} {row['steps']:5d} steps {row['wall_time']:6.0f} s  "
              f"|dE/E| 3 h {row['energy_error_3h']:.2e} 20 h {row['energy_relative_change']:.2e}"
              f"  remnant {row['bound_mass_mjup']:.4f} M_J  "
              + " ".join(f"{n} {row[limit_column(n)]:.1%}" for n in STEP_LIMITS),
              flush=True)  # fmt: skip
    table = QTable(rows=rows)
    table.meta.update(machine_meta())
    table.meta["problem"] = "sphastro collide (2 x 10^4, 20 h, K = 3), one run per setting"
    if args.write:
        from sphastro.io import write_table

        write_table(table, args.write)
        print(f"wrote {args.write}")


if __name__ == "__main__":
    main()
