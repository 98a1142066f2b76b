"""``sphastro planet``: a gas giant (polytrope) relaxed into hydrostatic equilibrium."""

from __future__ import annotations

import time
from pathlib import Path

from ..budget import check_memory
from ..scenes.registry import BUILDERS
from .common import (
    add_parameter_option,
    log,
    option_values,
    output_directory,
    refuse_overwrite,
    usage_error,
)

#: The planet builder's parameters that are options of ``planet`` and ``collide``.
OPTIONS = ("mass", "radius", "polytropic_index", "kernel", "tolerance")
_METAVARS = {"mass": "M", "radius": "R", "polytropic_index": "n", "kernel": "NAME",
             "tolerance": "TOL"}  # fmt: skip


def add_planet_options(p) -> None:
    """The options that describe a planet (shared with ``sphastro collide``)."""
    builder = BUILDERS["planet"]
    for name in OPTIONS:
        add_parameter_option(p, builder.parameter(name), units=True, metavar=_METAVARS[name])


def add_parser(sub):
    p = sub.add_parser(
        "planet",
        help="build a gas giant (polytrope) relaxed into hydrostatic equilibrium",
        description="Place SPH particles on the Lane-Emden profile and relax them with "
        "self-gravity and damping. Writes DIR/planet.hdf5 (SWIFT-style snapshot), "
        "DIR/relaxation.ecsv and DIR/profile.png.",
    )
    add_planet_options(p)
    add_parameter_option(p, BUILDERS["planet"].parameter("n_particles"), units=True,
                         metavar="N")  # fmt: skip
    p.add_argument("--output", type=Path, default=Path("planet_output"), metavar="DIR",
                   help="output directory (default: ./planet_output)")  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--no-plot", action="store_true", help="do not write profile.png")
    return p


def check_planet_options(args) -> None:
    """What the declarations cannot say (a bound excluded), before any work."""
    if not args.polytropic_index < 5:
        usage_error(args, f"argument --polytropic-index: must lie in (0, 5), got "
                    f"{args.polytropic_index:g}")  # fmt: skip


def build_planet(args, n_particles: int, mass, command: str):
    """Build and relax one planet from the options."""
    from ..scenes import planet

    values = option_values(args, [BUILDERS["planet"].parameter(n) for n in OPTIONS])
    values.update(n_particles=n_particles, mass=mass)
    try:
        return planet(**values)
    except (ValueError, RuntimeError, MemoryError) as exc:
        raise SystemExit(f"sphastro {command}: error: {exc}") from None


def run(args) -> int:
    check_planet_options(args)
    try:
        check_memory(args.n_particles, "hydro_3d", "--n-particles")
    except MemoryError as exc:
        usage_error(args, str(exc))
    with output_directory(args.output, "--output") as out:
        return _planet(args, out)


def _planet(args, out: Path) -> int:
    from ..io import write_table
    from ..plotting import planet_profile_figure, save_figure
    from ..scenes.planets import default_tolerance

    files = [out / "planet.hdf5", out / "relaxation.ecsv", out / "profile.png"]
    refuse_overwrite(files, args.overwrite, "planet")
    tol = default_tolerance(args.n_particles) if args.tolerance is None else args.tolerance
    log.info("sphastro planet: %d particles, M = %s, R = %s, n = %g; relaxing to RMS density "
             "error < %g", args.n_particles, args.mass, args.radius, args.polytropic_index,
             tol)  # fmt: skip
    t0 = time.perf_counter()
    pl = build_planet(args, args.n_particles, args.mass, "planet")
    wall = time.perf_counter() - t0
    pl.write(files[0])
    write_table(pl.relaxation, files[1])
    last = pl.relaxation[-1]
    print(
        f"relaxed in {last['time_dynamical']:.1f} dynamical times ({last['steps']} steps, "
        f"{wall:.1f} s): RMS density error {last['density_error']:.3%} (r < 0.8 R), "
        f"E_kin/|E_pot| = {last['kinetic_to_potential']:.2e}, K = {pl.K:.4g}"
    )
    log.info("wrote %s", files[0])
    log.info("wrote %s", files[1])
    if not args.no_plot:
        save_figure(planet_profile_figure(pl), files[2])
        log.info("wrote %s", files[2])
    return 0
