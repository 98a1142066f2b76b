"""``sphastro bench``: accuracy against cost (sod, gravity, planet or collision study)."""

from __future__ import annotations

import time
from pathlib import Path

from .common import log, writable_dir


def add_parser(sub):
    from ..studies import STUDIES

    p = sub.add_parser(
        "bench",
        help="accuracy against cost: sod, gravity, planet or collision study (table + plot)",
        description="Run an accuracy-versus-cost study (code in sphastro.studies) and write "
        "DIR/STUDY.ecsv (an astropy table, one row per setting) and DIR/STUDY.png. "
        "Wall times are those of this machine (noisy when it is shared).",
    )
    p.add_argument("study", choices=STUDIES, help="which study")
    p.add_argument("--quick", action="store_true", help="a small sweep, under 2 minutes")
    p.add_argument("--output", type=Path, default=Path("bench_output"), metavar="DIR",
                   help="output directory (default: ./bench_output)")  # fmt: skip
    return p


def run(args) -> int:
    import importlib

    from ..studies import write

    study = importlib.import_module(f"sphastro.studies.{args.study}")
    out = writable_dir(args.output, "--output")
    log.info("sphastro bench %s%s", args.study, " --quick" if args.quick else "")
    t0 = time.perf_counter()
    table = study.run(args.quick, log=lambda row: log.info("  %s", row))
    ecsv, png = write(table, study.plot, out, study.NAME)
    log.info("%d runs in %.1f s; wrote %s and %s", len(table), time.perf_counter() - t0, ecsv,
             png)  # fmt: skip
    return 0
