"""``sphastro collide``: two gas giants collide (hydrodynamics + self-gravity)."""

from __future__ import annotations

import time
from pathlib import Path

import astropy.units as u

from ..budget import check_memory
from ..outputs import MAX_OUTPUT_TIMES
from ..parameters import Parameter
from ..runs import CHECKPOINT_NAME
from ..scenes.collision import PARAMETERS as COLLISION
from ..scenes.registry import BUILDERS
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
             "opening_angle": "THETA", "force_accuracy": "ALPHA", "courant": "C",
             "h_tolerance": "TOL", "max_softening": "EPS",
             "max_smoothing_length": "H"}  # fmt: skip
_DOCS = {"t_end": "end time"}

#: The options of this command that are not builder parameters, declared likewise.
MASS_RATIO = Parameter("mass_ratio", None, 1.0, "impactor mass / target mass, 0 < Q <= 1; "
                       "both have --radius, as n = 1 polytropes of one K do", minimum=0,
                       strict=True, maximum=1)  # fmt: skip
#: The fewest particles a planet is built with (the planet builder's bound).
MIN_PLANET_PARTICLES = BUILDERS["planet"].parameter("n_particles").minimum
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
    p.add_argument("--export-swift", type=Path, default=None, metavar="DIR",
                   help="do not run: write the scene as SWIFT initial conditions, parameter "
                   "file and configure line to DIR (snapshots every --snapshot-every to "
                   "--t-end; 'sphastro analyse DIR' reads SWIFT's run back)")  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--no-plot", action="store_true", help="do not write the figures")
    return p


def _check(args, target) -> None:
    """The checks across options, before any work (before the planets are relaxed):
    the particle counts and memory, and the contact geometry from the planets' masses
    and radii (those of ``target``, the planet of --target, if given)."""
    from ..scenes.collision import check_geometry

    if target is None:
        check_planet_options(args)
        n_t, n_i = _counts(args)
        if min(n_t, n_i) < MIN_PLANET_PARTICLES:
            usage_error(args, f"argument --n-particles: {args.n_particles} particles at "
                        f"--mass-ratio {args.mass_ratio:g} give the impactor {n_i}, fewer "
                        f"than {MIN_PLANET_PARTICLES:g}")  # fmt: skip
        masses = (args.mass, args.mass_ratio * args.mass)
        radii = (args.radius, args.radius)
        n_total = n_t + n_i
    else:
        masses, radii = (target.mass, target.mass), (target.radius, target.radius)
        n_total = 2 * target.particles.n
    snapshots = float((args.t_end / args.snapshot_every).decompose()) + 1
    if snapshots > MAX_OUTPUT_TIMES:
        usage_error(args, f"argument --snapshot-every: {snapshots:.3g} snapshots to --t-end "
                    f"(more than {MAX_OUTPUT_TIMES}); give a longer interval")  # fmt: skip
    try:
        # the collision holds both planets, and relaxation one at a time
        check_memory(n_total, "hydro_3d", "--n-particles")
        check_geometry(masses, radii, args.impact_parameter, args.velocity, args.separation)
    except (ValueError, MemoryError) as exc:
        usage_error(args, str(exc))


def _counts(args) -> tuple[int, int]:
    """Particles of the target and the impactor built from the options."""
    n_t = int(round(args.n_particles / (1 + args.mass_ratio)))
    return n_t, args.n_particles - n_t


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
    n_t, n_i = _counts(args)
    log.info("sphastro collide: relaxing the target (%d particles)...", n_t)
    target = build_planet(args, n_t, args.mass, "collide")
    if q == 1:
        return target, target
    log.info("sphastro collide: relaxing the impactor (%d particles)...", n_i)
    return target, build_planet(args, n_i, q * args.mass, "collide")


def run(args) -> int:
    if args.target is not None and args.mass_ratio != 1:
        usage_error(args, "--target uses one planet for both bodies; it needs --mass-ratio 1")
    given = _read_target(args)
    _check(args, given)
    if args.export_swift is not None:
        with output_directory(args.export_swift, "--export-swift") as out:
            return _export(args, given, out)
    with output_directory(args.output, "--output") as out:
        _refuse(args, out)
        scene, t_relax = _scene(args, given)
        # The scene holds its own copies of the particles: the planet read, kept to the
        # end, would add its arrays (about 45 bytes a particle of the collision) to the
        # run's memory peak.
        del given
        return _collide(args, scene, t_relax, out)


def _scene(args, given):
    """The collision scene of the options (planets relaxed or read), and the seconds
    spent relaxing."""
    from ..scenes import collision

    t0 = time.perf_counter()
    target, impactor = _planets(args, given)
    t_relax = time.perf_counter() - t0
    try:
        scene = collision(target, impactor, **option_values(args, OPTIONS))
    except (TypeError, ValueError, u.UnitsError) as exc:
        raise SystemExit(f"sphastro collide: error: {exc}") from None
    return scene, t_relax


def _export(args, given, out: Path) -> int:
    scene, _ = _scene(args, given)
    return export_and_report(scene, out, args, "collide", snapshot_every=args.snapshot_every)


def export_and_report(scene, out: Path, args, command: str, **options) -> int:
    """Write the SWIFT export of ``scene`` to ``out`` and print how to build and run it
    (``sphastro collide`` and ``sphastro run`` with ``--export-swift``)."""
    from ..io import export_swift

    try:
        export = export_swift(scene, out, overwrite=args.overwrite, **options)
    except FileExistsError as exc:
        raise SystemExit(f"sphastro {command}: error: --export-swift {exc}; pass "
                         "--overwrite to replace") from None  # fmt: skip
    except (ValueError, TypeError, u.UnitsError) as exc:
        raise SystemExit(f"sphastro {command}: error: --export-swift: {exc}") from None
    print(f"SWIFT export of {scene.particles.n} particles in {out}:\n"
          f"  build: ./configure {' '.join(export.configure)}\n"
          f"  run (in {out}): {' '.join(export.command)}\n"
          f"  then: sphastro analyse {out}")  # fmt: skip
    return 0


def _refuse(args, out: Path) -> None:
    """Refuse, before any relaxation, to overwrite a run's files in ``out`` unless
    ``--overwrite``."""
    files = [out / "diagnostics.ecsv", out / "maps.png", out / "energy.png"]
    refuse_overwrite([*files, out / CHECKPOINT_NAME, *sorted(out.glob("snapshot_*.hdf5"))],
                     args.overwrite, "collide")  # fmt: skip


def _collide(args, scene, t_relax: float, out: Path) -> int:
    from ..runs import run_collision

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
    total = sum(sim.step_limits.values())
    if total:
        shares = sorted(sim.step_limits.items(), key=lambda kv: -kv[1])
        log.info("particle steps set by: %s",
                 ", ".join(f"{name} {count / total:.1%}" for name, count in shares))  # fmt: skip
    mass_unit = u.M_earth if "disk_mass" in d.colnames else u.M_jup
    print(
        f"max |dE/E| = {m['energy_relative_change']:.2e}; largest bound remnant "
        f"{d['bound_mass'][-1].to_value(mass_unit):.4f} {mass_unit}; ejected "
        f"{m['ejected_mass_fraction']:.2%} of the mass at up to "
        f"{m['max_ejecta_speed'].to_value(u.km / u.s):.0f} km/s; angular momentum "
        f"conserved to {m['angular_momentum_relative_change']:.1e}"
    )
    if "disk_mass" in d.colnames:  # the Moon-forming impact
        from ..scenes.impact import lunar_masses

        print(f"disk at t = {d['time'][-1].to(u.h):.3g}: {lunar_masses(d['disk_mass'][-1]):.2f} "
              f"lunar masses, iron fraction {d['disk_iron_fraction'][-1]:.3f}; predicted "
              f"satellite {lunar_masses(d['satellite_mass'][-1]):.2f} lunar masses")  # fmt: skip
    if m.get("max_precontact_separation_error") is not None:
        print(
            f"pre-contact orbit vs rebound: max separation difference "
            f"{m['max_precontact_separation_error']:.2%} over {m['precontact_rows']} outputs"
        )
    else:
        print(
            f"pre-contact orbit vs rebound: undefined (contact at t = "
            f"{m['contact_time'].to(u.h):.3g} comes before the first diagnostics row after "
            f"the start; the {len(d)} rows span --t-end evenly)"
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
