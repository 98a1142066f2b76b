"""``sphastro analyse``: the diagnostics and figures of a run from its snapshots (a
sphastro run's, or SWIFT's, e.g. of a scene exported with ``--export-swift``)."""

from __future__ import annotations

from pathlib import Path

import astropy.units as u

from .common import log, writable_dir


def add_parser(sub):
    p = sub.add_parser(
        "analyse",
        help="diagnostics and figures of a run from its snapshots (sphastro's or SWIFT's)",
        description="Read the snapshots of DIR (a SWIFT run of an exported scene: its "
        "snapshots/ beside sphastro_export.json, put back in the scene's frame; a "
        "sphastro run's snapshot_NNNN.hdf5; or any directory of SWIFT snapshots) and "
        "write DIR/diagnostics.ecsv (energies, momentum, angular momentum, bound mass, "
        "the planets' separation for a collision), DIR/maps.hdf5, DIR/energy.png and "
        "DIR/maps.png, as 'sphastro collide' does.",
    )
    p.add_argument("directory", type=Path, metavar="DIR", help="the run's directory")
    p.add_argument("--output", type=Path, default=None, metavar="OUT",
                   help="where to write (default: DIR)")  # fmt: skip
    p.add_argument("--no-plot", action="store_true", help="do not write the figures")
    return p


def run(args) -> int:
    from ..analysis import analyse

    if not args.directory.is_dir():
        raise SystemExit(f"sphastro analyse: error: DIR {args.directory}: not a directory")
    out = writable_dir(args.output or args.directory, "--output")
    try:
        result = analyse(args.directory, out, figures=not args.no_plot)
    except (OSError, ValueError, KeyError) as exc:
        raise SystemExit(f"sphastro analyse: error: {exc}") from None
    d = result.diagnostics
    change = d.meta.get("energy_relative_change")
    text = f"{len(d)} snapshots ({d.meta['code']}) from t = {d['time'][0]:.4g} to " \
        f"{d['time'][-1]:.4g}"  # fmt: skip
    if change is not None:
        text += f"; max |dE/E| = {change:.2e}"
    if "bound_mass" in d.colnames:
        text += f"; bound mass at the end {d['bound_mass'][-1].to(u.M_jup):.4f}"
    print(text)
    log.info("wrote %s", out / "diagnostics.ecsv")
    return 0
