"""A collision sweep on this machine's LocalCluster: the example of docs/scaling_out.rst.

Four members (impact parameter 0 and 0.5 times R_t + R_i, contact speed 1 and 1.5 times
the mutual escape speed), two Jupiters of ``--n-particles`` together, to ``--t-end``,
run by :func:`sphastro.ensemble.sweep` with its defaults (workers and threads sized to
the machine). The sweep table, with the total wall time and the cluster's size in its
meta, goes to ``--write``/bench_sweep.ecsv. Nothing else should run meanwhile.

Run: ``python benchmarks/sweep.py [--n-particles 4000] [--t-end "6 h"] [--write docs/data]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import astropy.units as u

from sphastro.ensemble import sweep
from sphastro.io import write_table
from sphastro.studies import machine_meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-particles", type=int, default=4000)
    ap.add_argument("--t-end", default="6 h")
    ap.add_argument("--write", type=Path, help="directory for bench_sweep.ecsv")
    args = ap.parse_args(argv)
    grid = {"impact_parameter": [0.0, 0.5], "velocity": [1.0, 1.5]}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        table = sweep("collision", grid, Path(tmp) / "sweep",
                      fixed={"n_particles": args.n_particles},
                      t_end=u.Quantity(args.t_end))  # fmt: skip
        wall = time.perf_counter() - t0
    table.meta.update({
        "total_wall_time": wall * u.s,
        "n_particles": args.n_particles,
        "t_end": u.Quantity(args.t_end),
        **machine_meta(),
    })  # fmt: skip
    table.pprint_all()
    print(f"total wall time {wall:.0f} s (planets relaxed once, members on the local cluster)")
    if args.write:
        write_table(table, args.write / "bench_sweep.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
