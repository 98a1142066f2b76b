"""``sphastro sod``: a 1D Riemann problem against the exact solution."""

from __future__ import annotations

import time
from pathlib import Path

import astropy.units as u

from ..scenes.registry import BUILDERS
from .common import (
    add_parameter_option,
    log,
    option_values,
    refuse_overwrite,
    usage_error,
    writable_dir,
)

#: The shock-tube parameters that are options (the scene is dimensionless: plain numbers).
OPTIONS = ("n_particles", "t_end", "kernel", "left", "right", "gamma", "diaphragm")
_METAVARS = {"n_particles": "N", "t_end": "T", "kernel": "NAME", "left": "RHO,V,P",
             "right": "RHO,V,P", "gamma": "G", "diaphragm": "X"}  # fmt: skip
_DOCS = {"left": "left state; use --left=-1,... for a leading minus"}


def add_parser(sub):
    p = sub.add_parser(
        "sod",
        help="Sod's shock tube (or any 1D Riemann problem) against the exact solution",
        description="Run a 1D Riemann problem with SPH and compare with the exact solution. "
        "Defaults are Sod's test: left (1, 0, 1), right (0.125, 0, 0.1), gamma 1.4, t = 0.2. "
        "The problem is dimensionless: every value is a plain number. Prints the L1 errors "
        "and writes DIR/sod.ecsv and DIR/sod.png.",
    )
    builder = BUILDERS["shock_tube"]
    for name in OPTIONS:
        add_parameter_option(p, builder.parameter(name), units=False, metavar=_METAVARS[name],
                             doc=_DOCS.get(name))  # fmt: skip
    p.add_argument("--output", type=Path, default=Path("sod_output"), metavar="DIR",
                   help="output directory (default: ./sod_output)")  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace an earlier sod.ecsv/png")
    p.add_argument("--no-plot", action="store_true", help="do not write sod.png")
    return p


def run(args) -> int:
    from ..io import write_table
    from ..scenes import results_table
    from ..simulation import Simulation

    builder = BUILDERS["shock_tube"]
    values = option_values(args, [builder.parameter(n) for n in OPTIONS])
    try:
        scene = builder.build(**values)
    except (TypeError, ValueError, MemoryError) as exc:
        usage_error(args, str(exc))
    out = writable_dir(args.output, "--output")
    refuse_overwrite([out / "sod.ecsv", out / "sod.png"], args.overwrite, "sod")
    log.info(
        "sphastro sod: %d particles in |x| <= 0.5 (%d in the periodic domain %s), kernel %s, "
        "t_end = %g", scene.parameters["n_in_tube"], scene.particles.n,
        scene.parameters["domain"], args.kernel, args.t_end,
    )  # fmt: skip
    t0 = time.perf_counter()
    sim = Simulation(scene)
    sim.run()
    wall = time.perf_counter() - t0
    table = results_table(sim)
    table.meta["wall_time_including_setup"] = wall * u.s
    write_table(table, out / "sod.ecsv")
    m = table.meta
    print(f"{'quantity':<10} {'L1 error':>11}   (over |x| <= 0.4, volume-weighted)")
    for q in ("density", "velocity", "pressure"):
        print(f"{q:<10} {m[f'L1_{q}']:>11.4e}")
    if m["L1_undefined"]:
        print(f"L1 errors undefined: {m['L1_undefined']}")
    print(
        f"steps {sim.steps}, wall time {sim.wall_time:.3f} s "
        f"({wall:.3f} s with set-up and compilation), |dE/E| = {m['energy_relative_change']:.2e}"
    )
    log.info("wrote %s", out / "sod.ecsv")
    if not args.no_plot:
        from ..io.tables import atomic_path
        from ..plotting import shock_tube_figure

        fig = shock_tube_figure(table)
        with atomic_path(out / "sod.png") as tmp:
            fig.savefig(tmp, dpi=120, format="png")
        log.info("wrote %s", out / "sod.png")
    return 0
