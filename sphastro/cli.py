"""The ``sphastro`` command."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path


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
    p.add_argument("--n-particles", type=int, default=1000, metavar="N",
                   help="particles in -0.5 <= x <= 0.5 (default 1000)")  # fmt: skip
    p.add_argument("--t-end", type=float, default=0.2, metavar="T", help="end time (0.2)")
    p.add_argument("--kernel", default="cubic", metavar="NAME",
                   help="cubic, quintic, wendland2, wendland4, wendland6 (cubic)")  # fmt: skip
    p.add_argument("--left", type=_triple, default=(1.0, 0.0, 1.0), metavar="RHO,V,P",
                   help="left state (1,0,1); use --left=-1,... for a leading minus")  # fmt: skip
    p.add_argument("--right", type=_triple, default=(0.125, 0.0, 0.1), metavar="RHO,V,P")
    p.add_argument("--gamma", type=float, default=1.4, metavar="G", help="adiabatic index (1.4)")
    p.add_argument("--diaphragm", type=float, default=0.0, metavar="X",
                   help="initial discontinuity position in (-0.5, 0.5) (0)")  # fmt: skip
    p.add_argument("--output", type=Path, default=Path("sod_output"), metavar="DIR",
                   help="output directory (./sod_output)")  # fmt: skip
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sphastro",
        description="Smoothed Particle Hydrodynamics with self-gravity for astronomy.",
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"sphastro {__version__}")
    sub = parser.add_subparsers(title="commands", dest="command", required=True)
    _sod_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sphastro`` console script."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
