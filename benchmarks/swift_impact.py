"""The Moon-forming impact run by SWIFT and by sphastro from the same initial conditions.

Builds :func:`sphastro.scenes.moon_forming_impact` (ANEOS iron and forsterite, from
WoMa's tables) at ``--n-particles``, exports it with :func:`sphastro.io.export_swift`
(MaterialIDs 400/401, both table files in the parameter file), runs the SWIFT binary
``--swift`` on it to ``--t-end``, runs sphastro on the same scene, and compares, at the
end: the bound remnant, the disk (:func:`sphastro.diagnostics.disk_properties`) and
its iron fraction, and the energy change of each (SWIFT's from its snapshots). SWIFT
runs with one thread (its export's command), sphastro with its Numba threads: the wall
times are recorded, not compared. Writes ``--write``/swift_impact.ecsv.

Run: ``python benchmarks/swift_impact.py --swift PATH [--n-particles 3000] [--t-end "6 h"]
[--write docs/data]``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import astropy.units as u
from astropy.table import QTable

from sphastro.analysis import analyse_snapshots
from sphastro.diagnostics import bound_remnant, disk_properties
from sphastro.io import export_swift, read_swift_run, write_table
from sphastro.runs import run_collision
from sphastro.scenes import moon_forming_impact
from sphastro.scenes.impact import MOON_DENSITY, lunar_masses
from sphastro.scenes.planets import rescale_particles
from sphastro.studies import machine_meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--swift", required=True, help="SWIFT binary (planetary hydro and EOS)")
    ap.add_argument("--n-particles", type=int, default=3000)
    ap.add_argument("--t-end", default="6 h")
    ap.add_argument("--write", type=Path)
    args = ap.parse_args(argv)
    t_end = u.Quantity(args.t_end)
    scene = moon_forming_impact(args.n_particles, eos="ANEOS", t_end=t_end, progress=False)
    units = scene.units
    rho_s = float(units.to_code(MOON_DENSITY, "density", "satellite density"))
    with tempfile.TemporaryDirectory() as tmp:
        e = export_swift(scene, Path(tmp) / "swift", t_end=t_end, snapshot_every=t_end / 2)
        t0 = time.perf_counter()
        subprocess.run([args.swift, *e.command[1:]], cwd=e.directory, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        t_swift = time.perf_counter() - t0
        snaps = read_swift_run(e.directory)
        swift_energy = analyse_snapshots(snaps, n_maps=0).diagnostics.meta["energy_relative_change"]
        last = snaps[-1]
        swift_particles = rescale_particles(last.to_particles(), last.units, units)
        swift_time = last.time
    run = run_collision(scene, progress=False, n_maps=0)
    rows = []
    for code, p, wall, de, t in (
        ("SWIFT", swift_particles, t_swift, swift_energy, swift_time),
        ("sphastro", run.simulation.particles, run.simulation.wall_time,
         run.diagnostics.meta["energy_relative_change"], run.simulation.time),
    ):  # fmt: skip
        rem = bound_remnant(p, units.G)
        d = disk_properties(p, units.G, rem, 1.0, satellite_density=rho_s)
        mass = units.from_code(1.0, "mass")
        rows.append({
            "code": code, "time": u.Quantity(t).to(u.h),
            "bound_mass": (rem.mass * mass).to(u.M_earth),
            "disk_mass_lunar": lunar_masses(d["mass"] * mass),
            "disk_iron_fraction": d["iron_fraction"],
            "satellite_mass_lunar": lunar_masses(d["satellite_mass"] * mass),
            "energy_relative_change": float(de), "wall_time": wall * u.s,
        })  # fmt: skip
    table = QTable(rows=rows)
    table.meta.update({"n_particles": args.n_particles, "t_end": t_end,
                       "swift_command": " ".join(e.command),
                       "configure": " ".join(e.configure), **machine_meta()})  # fmt: skip
    table.pprint_all()
    if args.write:
        write_table(table, args.write / "swift_impact.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
