"""``sphastro run``: a scene described in a YAML file."""

from __future__ import annotations

import time
from pathlib import Path

from .common import log, output_directory


def add_parser(sub):
    p = sub.add_parser(
        "run",
        help="run a scene described in a YAML file",
        description="Read a YAML scene file (initial conditions: a builder with its "
        "arguments or a snapshot; the physics modules with their parameters; t_end; "
        "outputs), check all of it, then run it and write DIR/snapshot_NNNN.hdf5 (and "
        "DIR/diagnostics.ecsv with output.diagnostics_every). Dimensional values carry "
        "their units ('1 h', '0.05 R_jup'). See examples/scenes/ and the format in the "
        "API docs.",
    )
    p.add_argument("scene", type=Path, metavar="FILE", help="the scene file (YAML)")
    p.add_argument("--output", type=Path, default=None, metavar="DIR",
                   help="output directory (default: the file's output.directory)")  # fmt: skip
    p.add_argument(
        "--export-swift",
        type=Path,
        default=None,
        metavar="DIR",
        help="do not run: write the scene as SWIFT initial conditions, parameter "
        "file and configure line to DIR (snapshots every output.snapshot_every)",
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing snapshots")
    return p


def run(args) -> int:
    from ..scenes.files import read_scene_file

    try:
        sf = read_scene_file(args.scene)
    except (OSError, ValueError) as exc:
        raise SystemExit(f"sphastro run: error: {exc}") from None
    if args.export_swift is not None:
        with output_directory(args.export_swift, "--export-swift") as out:
            return _export(sf, out, args)
    with output_directory(args.output or sf.directory, "output directory") as out:
        return _run(sf, out, args.overwrite)


def _export(sf, out, args) -> int:
    from .collide import export_and_report

    try:
        scene = sf.build()
    except (ValueError, TypeError) as exc:
        raise SystemExit(f"sphastro run: error: {exc}") from None
    return export_and_report(scene, out, args, "run", snapshot_every=sf.snapshot_every)


def _run(sf, out, overwrite: bool) -> int:
    from ..scenes.files import run_scene_file

    what = sf.builder or f"snapshot {sf.snapshot}"
    physics = ", ".join(sf.physics) if sf.physics is not None else "the builder's"
    log.info("sphastro run: %s: %s; physics: %s", sf.name, what, physics)
    t0 = time.perf_counter()
    try:
        sim, written = run_scene_file(sf, output=out, overwrite=overwrite)
    except FileExistsError as exc:
        raise SystemExit(f"sphastro run: error: {exc}") from None
    except (ValueError, TypeError, MemoryError) as exc:
        message = str(exc)
        if not message.startswith(str(sf.path)):
            message = f"{sf.path}: {message}"
        raise SystemExit(f"sphastro run: error: {message}") from None
    modules = ", ".join(m.name for m in sim.modules)
    log.info("steps %d, wall time %.2f s (%.2f s with set-up); modules %s", sim.steps,
             sim.wall_time, time.perf_counter() - t0, modules)  # fmt: skip
    log.info("wrote %d snapshots to %s", len(written), out)
    return 0
