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
    p.add_argument("--layers", type=_layers, default=None, metavar="MAT:F,...",
                   help="a layered planet of real materials instead of a polytrope: "
                   "WoMa/SWIFT material names and mass fractions from the centre out, "
                   "e.g. 'HM80_rock:0.05,CD21_HHe:0.95' (a gas giant with a rocky core) "
                   "or 'Til_iron:0.3,Til_granite:0.7'; WoMa solves the profile (its radius "
                   "replaces --radius; needs pip install 'sphastro[planets]')")  # fmt: skip
    p.add_argument("--surface-temperature", type=_quantity("K"), default=None, metavar="T",
                   help="with --layers: the surface temperature (default 2000 K, or 165 K "
                   "for an H-He envelope)")  # fmt: skip
    p.add_argument("--surface-pressure", type=_quantity("Pa"), default=None, metavar="P",
                   help="with --layers: the surface pressure (default '1e5 Pa')")  # fmt: skip
    p.add_argument("--output", type=Path, default=Path("planet_output"), metavar="DIR",
                   help="output directory (default: ./planet_output)")  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--no-plot", action="store_true", help="do not write profile.png")
    return p


def _layers(text: str):
    """``MAT:F,MAT:F`` -> (materials, fractions), checked for shape (values later)."""
    import argparse

    try:
        pairs = [item.split(":") for item in text.split(",")]
        materials = [name.strip() for name, _ in pairs]
        fractions = [float(f) for _, f in pairs]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected MATERIAL:FRACTION,... (e.g. 'Til_iron:0.3,Til_granite:0.7'), got {text!r}"
        ) from None
    return materials, fractions


def _quantity(unit: str):
    import argparse

    import astropy.units as u

    def parse(text: str):
        try:
            q = u.Quantity(text)
            q.to(unit)
        except (TypeError, ValueError, u.UnitsError):
            raise argparse.ArgumentTypeError(
                f"expected a Quantity in {unit}, got {text!r}"
            ) from None
        return q

    return parse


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
    if getattr(args, "layers", None) is not None:
        return _layered(args)
    with output_directory(args.output, "--output") as out:
        return _planet(args, out)


def _layered(args) -> int:
    """``sphastro planet --layers``: a WoMa profile relaxed into SPH particles."""
    import astropy.units as u

    from ..io import write_table
    from ..plotting import layered_profile_figure, save_figure

    materials, fractions = args.layers
    gas = any("HHe" in name for name in materials)
    t_s = args.surface_temperature or (165 * u.K if gas else 2000 * u.K)
    p_s = args.surface_pressure or 1e5 * u.Pa
    try:
        from ..scenes.layered import planet_from_woma, woma_profile

        log.info("sphastro planet: solving the profile of %s with WoMa...", args.layers)
        profile = woma_profile(materials, fractions, args.mass, surface_pressure=p_s,
                               surface_temperature=t_s,
                               temperature_profile=_temperature_profiles(materials))  # fmt: skip
    except ImportError as exc:
        raise SystemExit(f"sphastro planet: error: --layers {exc}") from None
    except (ValueError, RuntimeError, u.UnitsError) as exc:
        raise SystemExit(f"sphastro planet: error: --layers: {exc}") from None
    with output_directory(args.output, "--output") as out:
        files = [out / "planet.hdf5", out / "relaxation.ecsv", out / "profile.png"]
        refuse_overwrite([*files, out / "planet_profile.ecsv"], args.overwrite, "planet")
        t0 = time.perf_counter()
        try:
            pl = planet_from_woma(profile, args.n_particles, kernel=args.kernel,
                                  tolerance=args.tolerance)  # fmt: skip
        except (ValueError, RuntimeError) as exc:
            raise SystemExit(f"sphastro planet: error: {exc}") from None
        wall = time.perf_counter() - t0
        pl.write(files[0])
        write_table(pl.relaxation, files[1])
        s = pl.structure()
        print(f"{' + '.join(f'{m} {f:g}' for m, f in zip(materials, fractions, strict=True))}: "
              f"M = {pl.mass:.4g}, R = {pl.radius:.4g} (WoMa); relaxed in {wall:.1f} s: RMS "
              f"density error {s['density_error']:.2%}, radius (90% of the mass) "
              f"{s['radius_error']:+.2%}, core mass fraction "
              f"{s['core_mass_fraction_error']:+.1e}")  # fmt: skip
        if not args.no_plot:
            save_figure(layered_profile_figure(pl), files[2])
        log.info("wrote %s", ", ".join(str(f) for f in files))
    return 0


def _temperature_profiles(materials) -> list[str]:
    """WoMa's temperature-density relation per layer: adiabatic for an H-He envelope
    (a convective gas giant), isothermal otherwise."""
    return ["adiabatic" if "HHe" in name else "power=0" for name in materials]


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
