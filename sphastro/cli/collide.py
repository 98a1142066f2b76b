"""``sphastro collide``: two gas giants collide (hydrodynamics + self-gravity)."""

from __future__ import annotations

import time
from pathlib import Path

import astropy.units as u

from ..parameters import Parameter
from ..runs import CHECKPOINT_NAME
from ..scenes.collision import PARAMETERS as COLLISION
from ..timebins import MAX_TIME_BINS
from .common import (
    add_parameter_option,
    log,
    option_values,
    output_directory,
    refuse_overwrite,
    usage_error,
)
from .planet import add_planet_options, build_planet, check_planet_options

#: Levels of individual time steps of ``sphastro collide`` (see docs/planets.rst).
DEFAULT_TIME_BINS = 3

#: The collision builder's parameters that are options (``parallel`` is not).
OPTIONS = tuple(p for p in COLLISION if p.name != "parallel")
_METAVARS = {"impact_parameter": "B", "velocity": "V", "separation": "D", "t_end": "T",
             "opening_angle": "THETA", "courant": "C", "h_tolerance": "TOL",
             "max_softening": "EPS", "max_smoothing_length": "H"}  # fmt: skip
_DOCS = {"t_end": "end time"}

#: The options of this command that are not builder parameters, declared likewise.
MASS_RATIO = Parameter("mass_ratio", None, 1.0, "impactor mass / target mass, 0 < Q <= 1; "
                       "both have --radius, as n = 1 polytropes of one K do", minimum=0,
                       strict=True, maximum=1)  # fmt: skip
N_PARTICLES = Parameter("n_particles", None, 20_000, "particles in both planets together, "
                        "shared in proportion to mass", kind="integer", minimum=100)  # fmt: skip
SNAPSHOT_EVERY = Parameter("snapshot_every", "time", 5 * u.h, "simulation time between "
                           "snapshots DIR/snapshot_NNNN.hdf5", minimum=0, strict=True,
                           example="5 * u.h")  # fmt: skip
CHECKPOINT_EVERY = Parameter("checkpoint_every", "time", 10 * u.min, "wall time between "
                             f"checkpoints DIR/{CHECKPOINT_NAME} ('sphastro resume DIR' "
                             "continues from it; 0: after every step)", minimum=0,
                             example="10 * u.min")  # fmt: skip
TIME_BINS = Parameter("time_bins", None, DEFAULT_TIME_BINS, "levels of individual time "
                      "steps: particles step with dt_min 2^b, b = 0..K; 0: one global step",
                      kind="integer", minimum=0, maximum=MAX_TIME_BINS)  # fmt: skip


def add_parser(sub):
    p = sub.add_parser(
        "collide",
        help="collide two gas giants (hydrodynamics + self-gravity)",
        description="Build (or read) two relaxed planets, put them on the two-body orbit "
        "with the requested contact geometry, and run hydrodynamics with self-gravity. "
        f"Writes snapshots, DIR/diagnostics.ecsv, DIR/maps.hdf5, DIR/maps.png and "
        f"DIR/energy.png, and keeps DIR/{CHECKPOINT_NAME} while it runs. Times and "
        "lengths take units ('20 h', '0.5 R_jup'); --impact-parameter, --velocity and "
        "--separation also take plain numbers, in units of the planets (see each option).",
    )
    add_planet_options(p)
    add_parameter_option(p, N_PARTICLES, units=True, metavar="N")
    add_parameter_option(p, MASS_RATIO, units=True, metavar="Q")
    for param in OPTIONS:
        add_parameter_option(p, param, units=True, metavar=_METAVARS.get(param.name),
                             doc=_DOCS.get(param.name))  # fmt: skip
    add_parameter_option(p, SNAPSHOT_EVERY, units=True, metavar="DT")
    add_parameter_option(p, TIME_BINS, units=True, metavar="K")
    p.add_argument("--target", type=Path, default=None, metavar="FILE",
                   help="a planet snapshot from 'sphastro planet' to use for both bodies "
                   "(mass ratio 1) instead of building them")  # fmt: skip
    p.add_argument("--output", type=Path, default=Path("collision_output"), metavar="DIR",
                   help="output directory (default: ./collision_output)")  # fmt: skip
    add_parameter_option(p, CHECKPOINT_EVERY, units=True, metavar="WALL")
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--no-plot", action="store_true", help="do not write the figures")
    return p


def _check(args) -> None:
    """The checks across options, before any work."""
    check_planet_options(args)
    if args.target is not None and args.mass_ratio != 1:
        usage_error(args, "--target uses one planet for both bodies; it needs --mass-ratio 1")
    b = args.impact_parameter
    if not isinstance(b, u.Quantity) and b > 1:
        usage_error(args, f"argument --impact-parameter: a fraction of R_t + R_i must lie in "
                    f"[0, 1] for a collision, got {b:g}")  # fmt: skip
    d = args.separation
    if not isinstance(d, u.Quantity) and d <= 1:
        usage_error(args, f"argument --separation: the planets overlap at {d:g} (R_t + R_i); "
                    "give more than 1")  # fmt: skip


def _read_target(args):
    """The planet of --target (None without), read before any output exists."""
    from ..scenes import Planet

    if args.target is None:
        return None
    try:
        return Planet.read(args.target)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"sphastro collide: error: --target {exc}") from None


def _planets(args, target):
    """The target and impactor: the one of --target, or built and relaxed."""
    if target is not None:
        return target, target
    q = args.mass_ratio
    n_t = int(round(args.n_particles / (1 + q)))
    log.info("sphastro collide: relaxing the target (%d particles)...", n_t)
    target = build_planet(args, n_t, args.mass, "collide")
    if q == 1:
        return target, target
    log.info("sphastro collide: relaxing the impactor (%d particles)...", args.n_particles - n_t)
    return target, build_planet(args, args.n_particles - n_t, q * args.mass, "collide")


def run(args) -> int:
    _check(args)
    given = _read_target(args)
    with output_directory(args.output, "--output") as out:
        return _collide(args, given, out)


def _collide(args, given, out: Path) -> int:
    from ..runs import run_collision
    from ..scenes import collision

    files = [out / "diagnostics.ecsv", out / "maps.png", out / "energy.png"]
    refuse_overwrite([*files, out / CHECKPOINT_NAME, *sorted(out.glob("snapshot_*.hdf5"))],
                     args.overwrite, "collide")  # fmt: skip
    t0 = time.perf_counter()
    target, impactor = _planets(args, given)
    t_relax = time.perf_counter() - t0
    try:
        scene = collision(target, impactor, **option_values(args, OPTIONS))
    except (TypeError, ValueError, u.UnitsError) as exc:
        raise SystemExit(f"sphastro collide: error: {exc}") from None
    # What the end of the run (also a resumed one) needs; stored in the checkpoint.
    scene.parameters["relaxation_wall_time"] = t_relax * u.s
    scene.parameters["figures"] = not args.no_plot
    par = scene.parameters
    log.info(
        "sphastro collide: %d particles, contact at %.1f km/s (%.2f v_esc), b = %.2f "
        "(R_t + R_i), to t = %s", scene.particles.n, par["contact_speed"].to_value(u.km / u.s),
        par["contact_speed_escape"], par["impact_parameter_contact"], scene.t_end.to(u.h),
    )  # fmt: skip
    run = run_collision(
        scene,
        time_bins=args.time_bins,
        output=out,
        snapshot_every=args.snapshot_every,
        checkpoint_every=args.checkpoint_every,
        overwrite=args.overwrite,
    )
    return finish(run, out)


def title(scene) -> str:
    """The figure title, from the scene's parameters."""
    par = scene.parameters
    return (f"{scene.particles.n} particles, b = {par['impact_parameter_contact']:.2f}, "
            f"v = {par['contact_speed'].to_value(u.km / u.s):.1f} km/s")  # fmt: skip


def finish(run, out: Path) -> int:
    """Write the table and figures of a finished collision run (new or resumed), then
    drop its checkpoint: the run is complete."""
    from ..io import write_table
    from ..plotting import collision_maps_figure, energy_figure, save_figure

    sim = run.simulation
    par = sim.scene.parameters
    t_relax = par.get("relaxation_wall_time", 0.0 * u.s)
    d = run.diagnostics
    d.meta["relaxation_wall_time"] = t_relax
    write_table(d, out / "diagnostics.ecsv")
    m = d.meta
    log.info("steps %d, wall time %.1f s (+ %.1f s relaxing the planets)", sim.steps,
             sim.wall_time, t_relax.to_value(u.s))  # fmt: skip
    print(
        f"max |dE/E| = {m['energy_relative_change']:.2e}; largest bound remnant "
        f"{d['bound_mass'][-1].to_value(u.M_jup):.4f} M_jup; ejected "
        f"{m['ejected_mass_fraction']:.2%} of the mass at up to "
        f"{m['max_ejecta_speed'].to_value(u.km / u.s):.0f} km/s"
    )
    if m.get("max_precontact_separation_error") is not None:
        print(
            f"pre-contact orbit vs rebound: max separation difference "
            f"{m['max_precontact_separation_error']:.2%} over {m['precontact_rows']} outputs"
        )
    log.info("wrote %s and %d snapshots", out / "diagnostics.ecsv", len(run.snapshots))
    if par.get("figures", True):
        files = [out / "maps.png", out / "energy.png"]
        save_figure(collision_maps_figure(run.maps, run.extent, title=title(sim.scene)),
                    files[0])  # fmt: skip
        save_figure(energy_figure(d), files[1])
        log.info("wrote %s and %s", *files)
    (out / CHECKPOINT_NAME).unlink(missing_ok=True)
    return 0
