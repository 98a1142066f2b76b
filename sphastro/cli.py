"""The ``sphastro`` command."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

#: The checkpoint a long run keeps in its output directory (see ``sphastro resume``).
CHECKPOINT_NAME = "checkpoint.pkl"
#: Levels of individual time steps of ``sphastro collide`` (see docs/planets.rst).
DEFAULT_TIME_BINS = 3


def _triple(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected RHO,V,P (three numbers), got {text!r}")
    try:
        return tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected RHO,V,P (three numbers), got {text!r}"
        ) from None


def _writable_dir(path: Path, option: str) -> Path:
    """Create ``path`` and check that it can be written, before any work starts."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        # A real write probe: os.access says yes to root even on read-only file systems.
        with tempfile.NamedTemporaryFile(dir=path, prefix=".sphastro-probe-"):
            pass
    except OSError as exc:
        raise SystemExit(f"sphastro: error: {option} {path}: cannot write there ({exc})") from None
    return path


def _sod_parser(sub) -> None:
    p = sub.add_parser(
        "sod",
        help="Sod's shock tube (or any 1D Riemann problem) against the exact solution",
        description="Run a 1D Riemann problem with SPH and compare with the exact solution. "
        "Defaults are Sod's test: left (1, 0, 1), right (0.125, 0, 0.1), gamma 1.4, t = 0.2.",
    )
    p.add_argument(
        "--n-particles",
        type=int,
        default=1000,
        metavar="N",
        help="particles in -0.5 <= x <= 0.5 (default 1000)",
    )
    p.add_argument("--t-end", type=float, default=0.2, metavar="T", help="end time (0.2)")
    p.add_argument(
        "--kernel",
        default="cubic",
        metavar="NAME",
        help="cubic, quintic, wendland2, wendland4, wendland6 (cubic)",
    )
    p.add_argument(
        "--left",
        type=_triple,
        default=(1.0, 0.0, 1.0),
        metavar="RHO,V,P",
        help="left state (1,0,1); use --left=-1,... for a leading minus",
    )
    p.add_argument("--right", type=_triple, default=(0.125, 0.0, 0.1), metavar="RHO,V,P")
    p.add_argument("--gamma", type=float, default=1.4, metavar="G", help="adiabatic index (1.4)")
    p.add_argument(
        "--diaphragm",
        type=float,
        default=0.0,
        metavar="X",
        help="initial discontinuity position in (-0.5, 0.5) (0)",
    )
    p.add_argument(
        "--output",
        type=Path,
        default=Path("sod_output"),
        metavar="DIR",
        help="output directory (./sod_output)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an earlier sod.ecsv/png")
    p.add_argument("--no-plot", action="store_true", help="do not write sod.png")
    p.set_defaults(func=_run_sod)


def _run_sod(args) -> int:
    from .io import write_table
    from .scenes import results_table, shock_tube
    from .simulation import Simulation

    try:
        scene = shock_tube(
            args.left,
            args.right,
            gamma=args.gamma,
            diaphragm=args.diaphragm,
            n_particles=args.n_particles,
            t_end=args.t_end,
            kernel=args.kernel,
        )
    except ValueError as exc:
        raise SystemExit(f"sphastro sod: error: {exc}") from None
    out = _writable_dir(args.output, "--output")
    _refuse_overwrite([out / "sod.ecsv", out / "sod.png"], args.overwrite, "sod")
    n_total = scene.particles.n
    print(
        f"sphastro sod: {scene.parameters['n_in_tube']} particles in |x| <= 0.5 "
        f"({n_total} in the periodic domain {scene.parameters['domain']}), "
        f"kernel {args.kernel}, t_end = {args.t_end:g}"
    )
    t0 = time.perf_counter()
    sim = Simulation(scene)
    sim.run()
    wall = time.perf_counter() - t0
    table = results_table(sim)
    table.meta["wall_time_including_setup_s"] = wall
    write_table(table, out / "sod.ecsv")
    m = table.meta
    print(f"{'quantity':<10} {'L1 error':>11}   (over |x| <= 0.4, volume-weighted)")
    for q in ("density", "velocity", "pressure"):
        print(f"{q:<10} {m[f'L1_{q}']:>11.4e}")
    print(
        f"steps {sim.steps}, wall time {sim.wall_time:.3f} s "
        f"({wall:.3f} s with set-up and compilation), |dE/E| = {m['energy_relative_change']:.2e}"
    )
    print(f"wrote {out / 'sod.ecsv'}")
    if not args.no_plot:
        from .io.tables import atomic_path
        from .plotting import shock_tube_figure

        fig = shock_tube_figure(table)
        with atomic_path(out / "sod.png") as tmp:
            fig.savefig(tmp, dpi=120, format="png")
        print(f"wrote {out / 'sod.png'}")
    return 0


def _quantity(default_unit: str, physical: str):
    """argparse type: a Quantity string ("20 h", "1 Mjup") or a number in default_unit."""

    def parse(text: str):
        import astropy.units as u

        try:
            value = float(text)
        except ValueError:
            try:
                q = u.Quantity(text)
            except (TypeError, ValueError):
                raise argparse.ArgumentTypeError(
                    f"expected a number (in {default_unit}) or a quantity like "
                    f"'2 {default_unit}', got {text!r}"
                ) from None
        else:
            q = value * u.Unit(default_unit)
        try:
            q.to(default_unit)
        except u.UnitConversionError:
            raise argparse.ArgumentTypeError(
                f"expected a {physical} (e.g. '1 {default_unit}'), got {text!r}"
            ) from None
        return q

    return parse


def _refuse_overwrite(paths, overwrite: bool, command: str) -> None:
    """Stop before any work if an output exists and --overwrite was not given."""
    existing = [str(p) for p in paths if Path(p).exists()]
    if existing and not overwrite:
        raise SystemExit(
            f"sphastro {command}: error: {', '.join(existing)} exist(s); "
            "pass --overwrite to replace, or choose another --output"
        )


def _planet_arguments(p) -> None:
    p.add_argument(
        "--mass",
        type=_quantity("Mjup", "mass"),
        default="1 Mjup",
        metavar="M",
        help="planet mass, e.g. '1 Mjup' or '1.9e27 kg' (1 Mjup)",
    )
    p.add_argument(
        "--radius",
        type=_quantity("Rjup", "length"),
        default="1 Rjup",
        metavar="R",
        help="planet radius (1 Rjup)",
    )
    p.add_argument(
        "--polytropic-index",
        type=float,
        default=1.0,
        metavar="n",
        help="n in P = K rho^(1+1/n) (1)",
    )
    p.add_argument("--kernel", default="cubic", metavar="NAME", help="SPH kernel (cubic)")
    p.add_argument(
        "--tolerance",
        type=float,
        default=None,
        metavar="TOL",
        help="stop relaxing at this RMS density error inside 0.8 R (default: set by N, "
        "1.5%% at 10^4 particles, 0.015 (10^4/N)^(2/3), see sphastro.scenes.planet)",
    )


def _planet_parser(sub) -> None:
    p = sub.add_parser(
        "planet",
        help="build a gas giant (polytrope) relaxed into hydrostatic equilibrium",
        description="Place SPH particles on the Lane-Emden profile and relax them with "
        "self-gravity and damping. Writes DIR/planet.hdf5 (SWIFT-style snapshot), "
        "DIR/relaxation.ecsv and DIR/profile.png.",
    )
    _planet_arguments(p)
    p.add_argument(
        "--n-particles", type=int, default=10_000, metavar="N", help="number of particles (10000)"
    )
    p.add_argument(
        "--output",
        type=Path,
        default=Path("planet_output"),
        metavar="DIR",
        help="output directory (./planet_output)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--no-plot", action="store_true", help="do not write profile.png")
    p.set_defaults(func=_run_planet)


def _check_planet_args(args, command: str) -> None:
    """The planet options that can be checked before any work (and before --output is
    created)."""
    from .core.kernels import kernel_id

    problems = []
    if args.n_particles < 100:
        problems.append(f"--n-particles must be >= 100, got {args.n_particles}")
    if not 0 < args.polytropic_index < 5:
        problems.append(f"--polytropic-index must lie in (0, 5), got {args.polytropic_index}")
    if args.tolerance is not None and not args.tolerance > 0:
        problems.append(f"--tolerance must be > 0, got {args.tolerance}")
    for name in ("mass", "radius"):
        if not getattr(args, name).value > 0:
            problems.append(f"--{name} must be > 0, got {getattr(args, name)}")
    try:
        kernel_id(args.kernel)
    except ValueError as exc:
        problems.append(f"--kernel: {exc}")
    if problems:
        raise SystemExit(f"sphastro {command}: error: " + "; ".join(problems))


def _build_planet(args, n, mass, command):
    from .scenes import planet

    try:
        return planet(
            mass,
            args.radius,
            n,
            args.polytropic_index,
            kernel=args.kernel,
            tolerance=args.tolerance,
        )
    except (ValueError, RuntimeError) as exc:
        raise SystemExit(f"sphastro {command}: error: {exc}") from None


def _run_planet(args) -> int:
    from .io import write_table
    from .plotting import planet_profile_figure, save_figure
    from .scenes.planets import default_tolerance

    _check_planet_args(args, "planet")
    out = _writable_dir(args.output, "--output")
    files = [out / "planet.hdf5", out / "relaxation.ecsv", out / "profile.png"]
    _refuse_overwrite(files, args.overwrite, "planet")
    print(
        f"sphastro planet: {args.n_particles} particles, M = {args.mass}, R = {args.radius}, "
        f"n = {args.polytropic_index:g}; relaxing to RMS density error < "
        f"{default_tolerance(args.n_particles) if args.tolerance is None else args.tolerance:g}"
    )
    t0 = time.perf_counter()
    pl = _build_planet(args, args.n_particles, args.mass, "planet")
    wall = time.perf_counter() - t0
    pl.write(files[0])
    write_table(pl.relaxation, files[1])
    last = pl.relaxation[-1]
    print(
        f"relaxed in {last['time_dynamical']:.1f} dynamical times ({last['steps']} steps, "
        f"{wall:.1f} s): RMS density error {last['density_error']:.3%} (r < 0.8 R), "
        f"E_kin/|E_pot| = {last['kinetic_to_potential']:.2e}, K = {pl.K:.4g}"
    )
    print(f"wrote {files[0]}\nwrote {files[1]}")
    if not args.no_plot:
        save_figure(planet_profile_figure(pl), files[2])
        print(f"wrote {files[2]}")
    return 0


def _collide_parser(sub) -> None:
    p = sub.add_parser(
        "collide",
        help="collide two gas giants (hydrodynamics + self-gravity)",
        description="Build (or read) two relaxed planets, put them on the two-body orbit "
        "with the requested contact geometry, and run hydrodynamics with self-gravity. "
        "Writes snapshots, DIR/diagnostics.ecsv, DIR/maps.png and DIR/energy.png.",
    )
    _planet_arguments(p)
    p.add_argument(
        "--n-particles",
        type=int,
        default=20_000,
        metavar="N",
        help="particles in both planets together, shared in proportion to mass (20000)",
    )
    p.add_argument(
        "--mass-ratio",
        type=float,
        default=1.0,
        metavar="Q",
        help="impactor mass / target mass, 0 < Q <= 1; both have --radius, as "
        "n = 1 polytropes of one K do (1)",
    )
    p.add_argument(
        "--impact-parameter",
        type=float,
        default=0.0,
        metavar="B",
        help="impact parameter in units of R_target + R_impactor (0: head-on)",
    )
    p.add_argument(
        "--velocity",
        default="1",
        metavar="V",
        help="speed at contact: a multiple of the mutual escape velocity, or a "
        "quantity like '40 km/s' (1)",
    )
    p.add_argument(
        "--separation",
        type=float,
        default=2.0,
        metavar="D",
        help="initial distance of the centres in units of R_t + R_i (2)",
    )
    p.add_argument(
        "--t-end",
        type=_quantity("h", "time"),
        default="20 h",
        metavar="T",
        help="end time; a number is in hours, any unit is accepted: '1 d' (20 h)",
    )
    p.add_argument(
        "--snapshot-every",
        type=_quantity("h", "time"),
        default="5 h",
        metavar="DT",
        help="time between snapshots (5 h)",
    )
    p.add_argument(
        "--opening-angle",
        type=float,
        default=0.5,
        metavar="THETA",
        help="gravity tree opening angle (0.5)",
    )
    p.add_argument(
        "--time-bins",
        type=int,
        default=DEFAULT_TIME_BINS,
        metavar="K",
        help="levels of individual time steps: particles step with dt_min 2^b, "
        f"b = 0..K; 0 = one global step ({DEFAULT_TIME_BINS})",
    )
    p.add_argument(
        "--target",
        type=Path,
        default=None,
        metavar="FILE",
        help="a planet snapshot from 'sphastro planet' to use for both bodies "
        "(mass ratio 1) instead of building them",
    )
    p.add_argument(
        "--output",
        type=Path,
        default=Path("collision_output"),
        metavar="DIR",
        help="output directory (./collision_output)",
    )
    p.add_argument(
        "--checkpoint-every",
        type=_quantity("min", "time"),
        default="10 min",
        metavar="WALL",
        help="wall time between checkpoints (DIR/checkpoint.pkl, written at output "
        "times; 'sphastro resume DIR' continues from it) (10 min)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--no-plot", action="store_true", help="do not write the figures")
    p.set_defaults(func=_run_collide)


def _resume_parser(sub) -> None:
    p = sub.add_parser(
        "resume",
        help="continue an interrupted 'sphastro collide' run from DIR/checkpoint.pkl",
        description="Continue a run from the checkpoint in its output directory, exactly "
        "(bit-for-bit) as it would have gone on, and write the same outputs.",
    )
    p.add_argument("directory", type=Path, metavar="DIR", help="the run's output directory")
    p.set_defaults(func=_run_resume)


def _run_resume(args) -> int:
    from .runs import resume_collision

    path = args.directory / CHECKPOINT_NAME
    try:
        run = resume_collision(path)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"sphastro resume: error: {exc}") from None
    print(f"sphastro resume: continued from {path}")
    return _finish_collide(run)


def _run_collide(args) -> int:
    import astropy.units as u

    from .runs import run_collision
    from .scenes import Planet, collision
    from .simulation import MAX_TIME_BINS

    if not 0 < args.mass_ratio <= 1:
        raise SystemExit(
            f"sphastro collide: error: --mass-ratio must lie in (0, 1], got {args.mass_ratio}"
        )
    _check_planet_args(args, "collide")
    try:
        velocity = float(args.velocity)
    except ValueError:
        try:
            velocity = _quantity("km/s", "velocity")(args.velocity)
        except argparse.ArgumentTypeError as exc:
            raise SystemExit(f"sphastro collide: error: --velocity: {exc}") from None
    if not 0 <= args.time_bins <= MAX_TIME_BINS:
        raise SystemExit(
            f"sphastro collide: error: --time-bins must lie in [0, {MAX_TIME_BINS}], "
            f"got {args.time_bins}"
        )
    if not args.checkpoint_every.value >= 0:
        raise SystemExit(
            f"sphastro collide: error: --checkpoint-every must be >= 0, got {args.checkpoint_every}"
        )
    out = _writable_dir(args.output, "--output")
    files = [out / "diagnostics.ecsv", out / "maps.png", out / "energy.png"]
    checkpoint = out / CHECKPOINT_NAME
    _refuse_overwrite(
        [*files, checkpoint, *sorted(out.glob("snapshot_*.hdf5"))], args.overwrite, "collide"
    )
    t0 = time.perf_counter()
    if args.target is not None:
        try:
            target = Planet.read(args.target)
        except (OSError, ValueError) as exc:
            raise SystemExit(f"sphastro collide: error: --target {exc}") from None
        impactor = target
        if args.mass_ratio != 1:
            raise SystemExit(
                "sphastro collide: error: --target uses one planet for both "
                "bodies; it needs --mass-ratio 1"
            )
    else:
        q = args.mass_ratio
        n_t = int(round(args.n_particles / (1 + q)))
        print(f"sphastro collide: relaxing the target ({n_t} particles)...")
        target = _build_planet(args, n_t, args.mass, "collide")
        if q == 1:
            impactor = target
        else:
            print(
                f"sphastro collide: relaxing the impactor ({args.n_particles - n_t} particles)..."
            )
            impactor = _build_planet(args, args.n_particles - n_t, q * args.mass, "collide")
    t_relax = time.perf_counter() - t0
    try:
        scene = collision(
            target,
            impactor,
            impact_parameter=args.impact_parameter,
            velocity=velocity,
            separation=args.separation,
            t_end=args.t_end,
            opening_angle=args.opening_angle,
        )
    except (ValueError, u.UnitsError) as exc:
        raise SystemExit(f"sphastro collide: error: {exc}") from None
    par = scene.parameters
    units = scene.units
    print(
        f"sphastro collide: {scene.particles.n} particles, contact at "
        f"{par['contact_speed_km_s']:.1f} km/s ({par['contact_speed_escape']:.2f} v_esc), "
        f"b = {par['impact_parameter_contact']:.2f} (R_t + R_i), to t = {args.t_end}"
    )
    title = (
        f"{scene.particles.n} particles, b = {par['impact_parameter_contact']:.2f}, "
        f"v = {par['contact_speed_km_s']:.1f} km/s"
    )
    run = run_collision(
        scene,
        t_end=float(units.to_code(args.t_end, "time", "--t-end")),
        snapshot_every=float(units.to_code(args.snapshot_every, "time", "--snapshot-every")),
        # Absolute paths, so that 'sphastro resume' may run from another directory.
        output=out.resolve(),
        overwrite=args.overwrite,
        checkpoint=checkpoint.resolve(),
        checkpoint_every_seconds=float(args.checkpoint_every.to_value(u.s)),
        time_bins=args.time_bins,
        extra={
            "files": [f.resolve() for f in files],
            "t_relax": t_relax,
            "no_plot": args.no_plot,
            "title": title,
        },
    )
    return _finish_collide(run)


def _finish_collide(run) -> int:
    """Write the tables and figures of a finished collision run (new or resumed), then
    drop its checkpoint: the run is complete."""
    from .io import write_table
    from .plotting import collision_maps_figure, energy_figure, save_figure

    files, t_relax = run.extra["files"], run.extra["t_relax"]
    d = run.diagnostics
    d.meta["relaxation_wall_time_s"] = t_relax
    write_table(d, files[0])
    m = d.meta
    print(
        f"steps {run.simulation.steps}, wall time {m['wall_time_s']:.1f} s "
        f"(+ {t_relax:.1f} s relaxing the planets)"
    )
    print(
        f"max |dE/E| = {m['energy_relative_change']:.2e}; largest bound remnant "
        f"{d['bound_mass'][-1]:.4f}; ejected {m['ejected_mass_fraction']:.2%} of the mass "
        f"at up to {m['max_ejecta_speed_km_s']:.0f} km/s"
    )
    if m["max_precontact_separation_error"] is not None:
        print(
            f"pre-contact orbit vs rebound: max separation difference "
            f"{m['max_precontact_separation_error']:.2%} over {m['precontact_rows']} outputs"
        )
    print(f"wrote {files[0]} and {len(run.snapshots)} snapshots")
    if not run.extra["no_plot"]:
        title = run.extra["title"]
        save_figure(collision_maps_figure(run.maps, run.extent, title=title), files[1])
        save_figure(energy_figure(d), files[2])
        print(f"wrote {files[1]} and {files[2]}")
    files[0].parent.joinpath(CHECKPOINT_NAME).unlink(missing_ok=True)
    return 0


def _scene_run_parser(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run a scene described in a YAML file",
        description="Read a YAML scene file (initial conditions: a builder with its "
        "arguments or a snapshot; the physics modules with their parameters; t_end; "
        "outputs), check all of it, then run it and write snapshot_NNNN.hdf5 files. "
        "See examples/scenes/.",
    )
    p.add_argument("scene", type=Path, metavar="FILE", help="the scene file (YAML)")
    p.add_argument(
        "--output", type=Path, default=None, metavar="DIR", help="overrides output.directory"
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing snapshots")
    p.set_defaults(func=_run_scene)


def _run_scene(args) -> int:
    from .scenes.files import read_scene_file, run_scene_file

    try:
        sf = read_scene_file(args.scene)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"sphastro run: error: {exc}") from None
    out = _writable_dir(args.output or sf.directory, "output directory")
    what = sf.builder or f"snapshot {sf.snapshot}"
    physics = ", ".join(sf.physics) if sf.physics is not None else "the builder's"
    print(f"sphastro run: {sf.name}: {what}; physics: {physics}")
    t0 = time.perf_counter()
    try:
        sim, written = run_scene_file(sf, output=out, overwrite=args.overwrite)
    except FileExistsError as exc:
        raise SystemExit(f"sphastro run: error: {exc}") from None
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"sphastro run: error: {sf.path}: {exc}") from None
    print(
        f"steps {sim.steps}, wall time {sim.wall_time:.2f} s "
        f"({time.perf_counter() - t0:.2f} s with set-up); modules {', '.join(sim.timers.calls)}"
    )
    print(f"wrote {len(written)} snapshots to {out}")
    return 0


def _bench_parser(sub) -> None:
    p = sub.add_parser(
        "bench",
        help="accuracy against cost: sod, gravity or planet study (table + plot)",
        description="Run an accuracy-versus-cost study (code in sphastro.studies) and write "
        "DIR/STUDY.ecsv (an astropy table, one row per setting) and DIR/STUDY.png. "
        "Wall times are those of this machine (noisy when it is shared).",
    )
    p.add_argument("study", choices=("sod", "gravity", "planet"), help="which study")
    p.add_argument("--quick", action="store_true", help="a small sweep, under 2 minutes")
    p.add_argument("--output", type=Path, default=Path("bench_output"), metavar="DIR",
                   help="output directory (./bench_output)")  # fmt: skip
    p.set_defaults(func=_run_bench)


def _run_bench(args) -> int:
    import importlib

    from .studies import write

    study = importlib.import_module(f".studies.{args.study}", __package__)
    out = _writable_dir(args.output, "--output")
    print(f"sphastro bench {args.study}{' --quick' if args.quick else ''}", flush=True)
    t0 = time.perf_counter()
    table = study.run(args.quick, log=lambda row: print(f"  {row}", flush=True))
    ecsv, png = write(table, study.plot, out, study.NAME)
    print(f"{len(table)} runs in {time.perf_counter() - t0:.1f} s; wrote {ecsv} and {png}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sphastro",
        description="Smoothed Particle Hydrodynamics with self-gravity for astronomy.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"sphastro {__version__}")
    sub = parser.add_subparsers(title="commands", dest="command", required=True)
    _sod_parser(sub)
    _planet_parser(sub)
    _collide_parser(sub)
    _resume_parser(sub)
    _scene_run_parser(sub)
    _bench_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sphastro`` console script."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
