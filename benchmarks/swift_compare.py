"""sphastro against SWIFT on the same scene: a collision exported with
:func:`sphastro.io.export_swift`, run by a real SWIFT binary, read back and analysed by
:func:`sphastro.analysis.analyse_snapshots`, beside sphastro's own run of the scene.

The scene is ``sphastro collide``'s default (two Jupiters, head-on at the mutual escape
speed from 4 R_J) with ``--n-particles`` in both planets, to ``--t-end`` (1 h: the
approach and first contact). Both codes write snapshots at the same times; the table
holds, per time, the planets' separation (with rebound's point-mass orbit), the energy
budget and the bound mass of each code, and its meta the wall times and steps. The
density maps of the last snapshot go to ``swift_compare_maps.npz``.

SWIFT must be built for the export's configure line (``configure.txt``; for this scene
the build of ``shared/tools/build-swift``). Run::

    SWIFT_BIN=/path/to/swift python benchmarks/swift_compare.py [--n-particles 20000]
        [--t-end "1 h"] [--write docs/data]

Nothing else should run on the machine meanwhile (both codes on one thread).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import astropy.units as u
import numba
import numpy as np
from astropy.table import QTable

from sphastro.analysis import analyse_snapshots, find_snapshots
from sphastro.io import export_swift, write_table
from sphastro.runs import reference_orbit, run_collision
from sphastro.scenes import Planet, collision, planet
from sphastro.studies import machine_meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-particles", type=int, default=20_000)
    ap.add_argument("--t-end", default="1 h")
    ap.add_argument("--snapshot-every", default="10 min")
    ap.add_argument("--target", type=Path, help="a relaxed planet file to use for both")
    ap.add_argument("--swift", default=os.environ.get("SWIFT_BIN"), help="SWIFT binary")
    ap.add_argument("--write", type=Path, help="directory for swift_compare.ecsv and maps")
    ap.add_argument("--keep", type=Path, help="keep the runs in this directory")
    args = ap.parse_args(argv)
    if not args.swift:
        ap.error("give --swift or set SWIFT_BIN")
    numba.set_num_threads(1)
    t_end, snap_every = u.Quantity(args.t_end), u.Quantity(args.snapshot_every)
    work = Path(args.keep or tempfile.mkdtemp(prefix="swift_compare_"))
    work.mkdir(parents=True, exist_ok=True)
    if args.target is not None:
        target = Planet.read(args.target)
    else:
        t0 = time.perf_counter()
        target = planet(n_particles=args.n_particles // 2, progress=False)
        print(f"relaxed the planet in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
        target.write(work / "planet.hdf5")
    scene = collision(target, target, t_end=t_end)

    export = export_swift(scene, work / "swift", snapshot_every=snap_every, overwrite=True)
    t0 = time.perf_counter()
    with open(work / "swift" / "swift.log", "w") as log:
        subprocess.run([args.swift, *export.command[1:]], cwd=export.directory, stdout=log,
                       stderr=subprocess.STDOUT, check=True)  # fmt: skip
    swift_wall = time.perf_counter() - t0
    swift_steps = _swift_steps(export.directory / "swift.log")
    swift_own = _swift_statistics_energy(export.directory / "statistics.txt")

    sc = collision(target, target, t_end=t_end)
    run = run_collision(sc, output=work / "sphastro", snapshot_every=snap_every,
                        overwrite=True, progress=False, n_maps=0)  # fmt: skip
    ours = analyse_snapshots(find_snapshots(work / "sphastro"), n_maps=1, pixels=120)
    theirs = analyse_snapshots(find_snapshots(work / "swift"), n_maps=1, pixels=120)
    a, b = ours.diagnostics, theirs.diagnostics
    if len(a) != len(b):
        raise RuntimeError(f"{len(a)} sphastro snapshots against {len(b)} of SWIFT")
    times = sc.units.to_code(a["time"], "time", "time")
    table = QTable()
    table["time"] = a["time"].to(u.h)
    table["separation_rebound"] = sc.units.from_code(reference_orbit(sc, np.asarray(times)),
                                                     "length").to(u.R_jup)  # fmt: skip
    for name, d in (("sphastro", a), ("swift", b)):
        table[f"separation_{name}"] = d["separation"].to(u.R_jup)
        for k in ("kinetic_energy", "internal_energy", "potential_energy", "total_energy"):
            table[f"{k}_{name}"] = d[k].to(u.J)
        table[f"bound_mass_{name}"] = d["bound_mass"].to(u.M_jup)
    table.meta.update({
        "n_particles": int(sc.particles.n),
        "t_end": t_end,
        "sphastro_wall_time": run.simulation.wall_time * u.s,
        "sphastro_steps": int(run.simulation.steps),
        "swift_wall_time": swift_wall * u.s,
        "swift_steps": swift_steps,
        "sphastro_energy_relative_change": float(a.meta["energy_relative_change"]),
        "swift_energy_relative_change": float(b.meta["energy_relative_change"]),
        "swift_statistics_energy_relative_change": swift_own,
        "configure": " ".join(export.configure),
        **machine_meta(),
        "how": "one thread each, the two codes run one after the other",
    })  # fmt: skip
    table.pprint_all()
    for key, value in table.meta.items():
        print(f"{key}: {value}")
    if args.write:
        write_table(table, args.write / "swift_compare.ecsv")
        (_, img_a), (_, img_b) = ours.maps[-1], theirs.maps[-1]
        np.savez_compressed(args.write / "swift_compare_maps.npz",
                            sphastro=img_a.to_value(u.g / u.cm**2).astype(np.float32),
                            swift=img_b.to_value(u.g / u.cm**2).astype(np.float32),
                            extent_rjup=float(ours.extent.to_value(u.R_jup)),
                            time_h=float(u.Quantity(ours.maps[-1][0]).to_value(u.h)))  # fmt: skip
    return 0


def _swift_statistics(path: Path) -> dict[str, np.ndarray]:
    """The columns of SWIFT's ``statistics.txt`` by their header text."""
    columns = {}
    for line in path.read_text().splitlines():
        if line.startswith("# (") and ")" in line:
            number, text = line[3:].split(")", 1)
            columns[text.strip()] = int(number)
    d = np.loadtxt(path)
    return {name: d[:, k] for name, k in columns.items()}


def _swift_column(stats: dict[str, np.ndarray], start: str) -> np.ndarray:
    """The column of :func:`_swift_statistics` whose header text begins with ``start``."""
    return stats[next(k for k in stats if k.startswith(start))]


def _swift_total_energy(stats: dict[str, np.ndarray]) -> np.ndarray:
    """Kinetic + internal + potential energy per row of ``statistics.txt``."""
    names = ("Total kinetic energy", "Total internal", "Total potential energy")
    return sum(_swift_column(stats, n) for n in names)


def _swift_statistics_energy(path: Path) -> float:
    """The largest |E - E0| / |E0| in SWIFT's own ``statistics.txt`` (kinetic + internal +
    potential, its columns 13-15), at its step ends rather than at the snapshots."""
    e = _swift_total_energy(_swift_statistics(path))
    return float(np.max(np.abs(e - e[0])) / abs(e[0]))


def _swift_steps(log: Path) -> int:
    """The number of steps SWIFT took: the last step number of its step lines."""
    steps = 0
    for line in log.read_text().splitlines():
        parts = line.split()
        if len(parts) > 10 and parts[0].isdigit():
            steps = max(steps, int(parts[0]))
    return steps


if __name__ == "__main__":
    sys.exit(main())
