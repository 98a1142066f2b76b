"""``sphastro sweep``: an ensemble of collisions on a Dask cluster."""

from __future__ import annotations

import argparse
from pathlib import Path

import astropy.units as u

from ..parameters import Parameter
from .collide import CHECKPOINT_EVERY, N_PARTICLES, TIME_BINS
from .common import ParameterType, add_parameter_option, log, usage_error
from .planet import add_planet_options

#: The options that take comma-separated lists: the sweep's grid.
GRID_OPTIONS = ("impact_parameter", "velocity", "mass_ratio", "separation")
SNAPSHOT_EVERY = Parameter("snapshot_every", "time", None, "simulation time between a "
                           "member's snapshots (default: none, diagnostics and maps only)",
                           minimum=0, strict=True, example="5 * u.h")  # fmt: skip
T_END = Parameter("t_end", "time", 20.0 * u.h, "end time of every member", minimum=0,
                  strict=True, example="20 * u.h")  # fmt: skip


class ListType:
    """An argparse type: comma-separated values, each parsed as the parameter's option
    would be (``0,0.3,0.6``; ``"0.2 R_jup, 0.5 R_jup"``)."""

    def __init__(self, param: Parameter):
        self.one = ParameterType(param, units=True)
        self.__name__ = param.name

    def __call__(self, text: str) -> list:
        items = [t.strip() for t in text.split(",")]
        if not all(items):
            raise argparse.ArgumentTypeError(f"an empty value in {text!r}")
        return [self.one(t) for t in items]


def add_parser(sub):
    from ..ensemble import MEMBER_PARAMETERS

    p = sub.add_parser(
        "sweep",
        help="run an ensemble of collisions on a Dask cluster (local by default)",
        description="One collision per combination of the listed values (comma-separated "
        "lists of --impact-parameter, --velocity, --mass-ratio, --separation), each in "
        "DIR/member_NNNN with its diagnostics and checkpoint, run as tasks on a "
        "dask.distributed cluster: a local one sized to the machine, or --scheduler "
        "ADDRESS. DIR/sweep.ecsv gathers one row per member (parameters, bound, "
        "escaped and disk mass, |dE/E|, steps, wall time, status) and is rewritten as "
        "members finish. A worker lost mid-member is replaced and the member resumes "
        "from its checkpoint; a member that fails is recorded and the others go on; "
        "running the same command again does only the members not yet done.",
    )
    for name in GRID_OPTIONS:
        param = MEMBER_PARAMETERS[name]
        flag = "--" + name.replace("_", "-")
        p.add_argument(flag, dest=name, type=ListType(param), default=None, metavar="A,B,...",
                       help=f"{param.doc}: comma-separated values, each as "
                       f"'sphastro collide {flag}' takes it "
                       f"(default: {param.default:g})")  # fmt: skip
    add_planet_options(p)
    add_parameter_option(p, N_PARTICLES, units=True, metavar="N")
    add_parameter_option(p, T_END, units=True, metavar="T")
    add_parameter_option(p, TIME_BINS, units=True, metavar="K")
    add_parameter_option(p, CHECKPOINT_EVERY, units=True, metavar="WALL")
    add_parameter_option(p, SNAPSHOT_EVERY, units=True, metavar="DT")
    p.add_argument("--output", type=Path, default=Path("sweep_output"), metavar="DIR",
                   help="the sweep's directory (default: ./sweep_output)")  # fmt: skip
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a dask.distributed scheduler (tcp://host:8786) or scheduler file "
                   "(default: a local cluster sized to the machine)")  # fmt: skip
    p.add_argument("--workers", type=_positive, default=None, metavar="W",
                   help="worker processes of the local cluster (default: members, at most "
                   "the cores)")  # fmt: skip
    p.add_argument(
        "--threads-per-member",
        type=_positive,
        default=None,
        metavar="T",
        help="Numba threads of each member (default: cores / workers)",
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="run again the members an earlier sweep recorded as failed",
    )
    return p


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"an integer >= 1, got {text!r}")
    return value


def run(args) -> int:
    from ..ensemble import sweep

    grid = {name: getattr(args, name) for name in GRID_OPTIONS if getattr(args, name)}
    if not grid:
        usage_error(args, "give at least one list: --impact-parameter, --velocity, "
                    "--mass-ratio or --separation")  # fmt: skip
    fixed = {"n_particles": args.n_particles, "time_bins": args.time_bins}
    for name in ("mass", "radius", "polytropic_index", "kernel", "tolerance"):
        fixed[name] = getattr(args, name)
    fixed = {k: v for k, v in fixed.items() if v is not None}
    try:
        table = sweep("collision", grid, args.output, fixed=fixed, t_end=args.t_end,
                      client=args.scheduler, workers=args.workers,
                      threads_per_member=args.threads_per_member,
                      checkpoint_every=args.checkpoint_every,
                      snapshot_every=args.snapshot_every,
                      retry_failed=args.retry_failed)  # fmt: skip
    except (ValueError, TypeError, MemoryError, u.UnitsError, OSError) as exc:
        raise SystemExit(f"sphastro sweep: error: {exc}") from None
    status = list(table["status"])
    ok, failed = status.count("ok"), status.count("failed")
    for row in table:
        if row["status"] == "failed":
            print(f"{row['member']}: failed: {row['error']}")
    print(f"{ok} of {len(table)} members ok, {failed} failed; table {args.output / 'sweep.ecsv'}")
    log.info("wrote %s", args.output / "sweep.ecsv")
    return 0 if failed == 0 else 1
