"""Gravity benchmark: our direct sum and octree against rebound's, cost and accuracy against N.

A thin wrapper over :mod:`sphastro.studies.gravity` (also ``sphastro bench gravity``):
prints the table as it goes and writes ``DIR/gravity_benchmark.ecsv`` and
``DIR/gravity_benchmark.png``. Run:
``python benchmarks/gravity.py [--sizes N ...] [--serial] [--quick] [--output DIR]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sphastro.studies import gravity as study
from sphastro.studies import write


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=lambda s: int(float(s)), nargs="+",
                    default=list(study.FULL_SIZES), help="particle numbers (1e3 1e4 1e5 1e6)")  # fmt: skip  # noqa: E501
    ap.add_argument("--serial", action="store_true", help="run our code single-threaded")
    ap.add_argument("--quick", action="store_true", help="N = 1e3 and 1e4 only (< 1 minute)")
    ap.add_argument("--output", type=Path, default=Path(__file__).parent / "output",
                    help="output folder (default benchmarks/output/)")  # fmt: skip
    args = ap.parse_args()
    print(study.HEAD)
    print("-" * len(study.HEAD))
    table = study.run(
        args.quick,
        sizes=None if args.quick else args.sizes,
        parallel=not args.serial,
        log=lambda r: print(study.format_row(r), flush=True),
    )
    print("-" * len(study.HEAD))
    for line in table.meta["summary"]:
        print(line)
    ecsv, png = write(table, study.plot, args.output, "gravity_benchmark")
    print(f"wrote {ecsv} and {png}")


if __name__ == "__main__":
    main()
