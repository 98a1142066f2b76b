"""``sphastro impact``: the Moon-forming giant impact (Canup 2004's canonical case)."""

from __future__ import annotations

import time
from pathlib import Path

import astropy.units as u

from ..budget import check_memory
from ..parameters import Parameter
from ..physics.hydro import DENSITY_ESTIMATES
from ..runs import CHECKPOINT_NAME
from ..scenes.collision import PARAMETERS as COLLISION
from .collide import CHECKPOINT_EVERY, TIME_BINS, finish
from .common import add_parameter_option, log, output_directory, refuse_overwrite, usage_error

N_PARTICLES = Parameter("n_particles", None, 10_000, "particles of both bodies together, "
                        "shared in proportion to mass (the impactor's 13% needs >= 100)",
                        kind="integer", minimum=800)  # fmt: skip
EOS = Parameter("eos", None, "ANEOS", "core and mantle materials: ANEOS iron and forsterite, "
                "or Tillotson iron and granite", kind="choice",
                choices=("ANEOS", "Tillotson"))  # fmt: skip
IMPACT_PARAMETER = Parameter("impact_parameter", None, 0.7, "impact parameter at contact, "
                             "in units of R_t + R_i", minimum=0, maximum=1)  # fmt: skip
VELOCITY = Parameter("velocity", None, 1.0, "contact speed in units of the mutual escape "
                     "speed", minimum=0, strict=True)  # fmt: skip
T_END = Parameter("t_end", "time", 24 * u.h, "end time", minimum=0, strict=True,
                  example="24 * u.h")  # fmt: skip
SNAPSHOT_EVERY = Parameter("snapshot_every", "time", 4 * u.h, "simulation time between "
                           "snapshots DIR/snapshot_NNNN.hdf5", minimum=0, strict=True,
                           example="4 * u.h")  # fmt: skip
DENSITY = Parameter("density_estimate", None, "summation", "the density: the kernel sum "
                    "(standard SPH) or 'evolved' by the continuity equation (no pressure "
                    "blip where iron meets rock; less accurate in shocks)", kind="choice",
                    choices=DENSITY_ESTIMATES)  # fmt: skip
BALSARA = next(p for p in COLLISION if p.name == "balsara")
OPTIONS = (N_PARTICLES, EOS, IMPACT_PARAMETER, VELOCITY, T_END, SNAPSHOT_EVERY, TIME_BINS,
           CHECKPOINT_EVERY, DENSITY, BALSARA)  # fmt: skip


def add_parser(sub):
    p = sub.add_parser(
        "impact",
        help="the Moon-forming giant impact (layered Earth and Theia, real materials)",
        description="Build a 0.887 M_earth target and a 0.133 M_earth impactor, 30% iron "
        "and 70% rock (WoMa profiles, relaxed), collide them at the mutual escape speed "
        "with impact parameter 0.7 and run to 24 h (Canup 2004). Writes snapshots, "
        "DIR/diagnostics.ecsv (with the disk's mass, angular momentum, iron fraction and "
        "the predicted satellite mass over time), DIR/maps.png and DIR/energy.png, and "
        f"keeps DIR/{CHECKPOINT_NAME} while it runs ('sphastro resume DIR'). Needs WoMa: "
        "pip install 'sphastro[planets]'.",
    )
    metavars = {"n_particles": "N", "eos": "NAME", "impact_parameter": "B", "velocity": "V",
                "t_end": "T", "snapshot_every": "DT", "time_bins": "K",
                "checkpoint_every": "WALL", "density_estimate": "D",
                "balsara": "BALSARA"}  # fmt: skip
    for param in OPTIONS:
        add_parameter_option(p, param, units=True, metavar=metavars[param.name])
    p.add_argument("--output", type=Path, default=Path("impact_output"), metavar="DIR",
                   help="output directory (default: ./impact_output)")  # fmt: skip
    p.add_argument("--overwrite", action="store_true", help="replace existing outputs")
    p.add_argument("--no-plot", action="store_true", help="do not write the figures")
    return p


def run(args) -> int:
    try:
        check_memory(args.n_particles, "hydro_3d", "--n-particles")
    except MemoryError as exc:
        usage_error(args, str(exc))
    try:
        import woma  # noqa: F401
    except ImportError:
        raise SystemExit("sphastro impact: error: needs WoMa (GPL-3) for the planets' "
                         "profiles and EOS tables: pip install 'sphastro[planets]'"
                         ) from None  # fmt: skip
    with output_directory(args.output, "--output") as out:
        return _impact(args, out)


def _impact(args, out: Path) -> int:
    from ..runs import run_collision
    from ..scenes import moon_forming_impact

    files = [out / "diagnostics.ecsv", out / "maps.png", out / "energy.png"]
    refuse_overwrite([*files, out / CHECKPOINT_NAME, *sorted(out.glob("snapshot_*.hdf5"))],
                     args.overwrite, "impact")  # fmt: skip
    log.info("sphastro impact: building and relaxing the target and the impactor (%d "
             "particles, %s)...", args.n_particles, args.eos)  # fmt: skip
    t0 = time.perf_counter()
    try:
        scene = moon_forming_impact(args.n_particles, eos=args.eos, t_end=args.t_end,
                                    impact_parameter=args.impact_parameter,
                                    velocity=args.velocity,
                                    density_estimate=args.density_estimate,
                                    balsara=args.balsara)  # fmt: skip
    except (TypeError, ValueError, u.UnitsError, RuntimeError) as exc:
        raise SystemExit(f"sphastro impact: error: {exc}") from None
    scene.parameters["relaxation_wall_time"] = (time.perf_counter() - t0) * u.s
    scene.parameters["figures"] = not args.no_plot
    par = scene.parameters
    log.info("sphastro impact: %d particles, contact at %.2f km/s, b = %.2f, to t = %s",
             scene.particles.n, par["contact_speed"].to_value(u.km / u.s),
             par["impact_parameter_contact"], scene.t_end.to(u.h))  # fmt: skip
    result = run_collision(scene, time_bins=args.time_bins, output=out,
                           snapshot_every=args.snapshot_every,
                           checkpoint_every=args.checkpoint_every,
                           overwrite=args.overwrite)  # fmt: skip
    return finish(result, out)
