"""Density discontinuities: the kernel-sum density against the evolved one (issue 17).

Each case runs twice, with ``Hydrodynamics(density_estimate="summation")`` (standard
SPH) and ``"evolved"`` (the continuity equation with the forces of Colagrossi & Landrini
2003; see :mod:`sphastro.core.sph`):

* ``box``: :func:`sphastro.scenes.contact.contact_test`, iron against granite at 150 GPa
  on one lattice (unequal masses), ``--box-side``^3 particles, for 1.5 times (1 m)/c
  (c: the granite's sound speed);
* ``box_equal_mass``: the same with each material on its own lattice, of nearly equal
  particle masses (as in a planet), for ``--crossings`` such times;
* ``sod``: Sod's shock tube, ``--sod-particles`` particles, to t = 0.2: the L1 errors
  against the exact solution (a shock, where the evolved density is not tied to the
  particles' spacing);
* ``layered_earth``: the two-layer Tillotson Earth of issue 17 (30% iron, 70% granite,
  0.887 M_earth) at ``--planet-particles``, relaxed with each density until its kinetic
  energy settles (no density tolerance, so both stop on the same criterion), then
  evolved for ``--evolve`` dynamical times: the structure diagnostics of
  :meth:`~sphastro.scenes.layered.LayeredPlanet.structure`.

The table goes to ``--write``/interfaces.ecsv (with the machine, date and command).

Run: ``python benchmarks/interfaces.py [--write docs/data]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.table import QTable

from sphastro import Simulation
from sphastro.io import write_table
from sphastro.physics.hydro import DENSITY_ESTIMATES, Hydrodynamics
from sphastro.scenes.contact import contact_test
from sphastro.scenes.layered import planet_from_woma, woma_profile
from sphastro.scenes.sod import l1_errors, results_table, shock_tube
from sphastro.studies import machine_meta

COLUMNS = ("ratio", "blip0", "blip", "speed", "penetration", "energy_error", "l1_density",
           "l1_velocity", "l1_pressure", "density_error", "radius_error",
           "surface_radius_error", "boundary_shift", "steps", "wall_time")  # fmt: skip


def _row(case: str, estimate: str, wall: float, **values) -> dict:
    row = {"case": case, "density_estimate": estimate}
    row.update({k: float(values.get(k, np.nan)) for k in COLUMNS})
    row["wall_time"] = wall
    return row


def box(estimate: str, n_side: int, equal_mass: bool, crossings: float) -> dict:
    t0 = time.perf_counter()
    r = contact_test(n_side, equal_mass=equal_mass, density_estimate=estimate,
                     crossings=crossings, parallel=True)  # fmt: skip
    r.pop("simulation")
    return _row("box_equal_mass" if equal_mass else "box", estimate,
                time.perf_counter() - t0, **r)  # fmt: skip


def sod(estimate: str, n: int) -> dict:
    scene = shock_tube(n_particles=n)
    eos = scene.physics[0].eos
    scene.physics[0] = Hydrodynamics(eos, density_estimate=estimate)
    sim = Simulation(scene, progress=False)
    t0 = time.perf_counter()
    sim.run(0.2)
    l1 = {f"l1_{k}": v for k, v in l1_errors(results_table(sim)).items()}
    return _row("sod", estimate, time.perf_counter() - t0, steps=sim.steps,
                energy_error=sim.conservation()["energy_relative_change"], **l1)  # fmt: skip


def layered_earth(estimate: str, profile, n: int, evolve: float) -> list[dict]:
    t0 = time.perf_counter()
    planet = planet_from_woma(profile, n, progress=False, tolerance=1.0,
                              density_estimate=estimate)  # fmt: skip
    rows = [_row("layered_earth_relaxed", estimate, time.perf_counter() - t0,
                 steps=planet.relaxation["steps"][-1], **planet.structure())]  # fmt: skip
    sim = Simulation(planet.scene(density_estimate=estimate), progress=False)
    t0 = time.perf_counter()
    sim.run(evolve * planet.units.time)
    rows.append(_row("layered_earth_evolved", estimate, time.perf_counter() - t0,
                     steps=sim.steps,
                     energy_error=sim.conservation()["energy_relative_change"],
                     **planet.structure(sim.particles)))  # fmt: skip
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--box-side", type=int, default=12)
    ap.add_argument("--crossings", type=float, default=4.0)
    ap.add_argument("--sod-particles", type=int, default=1000)
    ap.add_argument("--planet-particles", type=int, default=2000)
    ap.add_argument("--evolve", type=float, default=5.0, help="dynamical times")
    ap.add_argument("--write", type=Path, help="directory for interfaces.ecsv")
    args = ap.parse_args(argv)
    profile = woma_profile(["Til_iron", "Til_granite"], [0.3, 0.7], 0.887 * u.M_earth)
    rows = []
    for estimate in DENSITY_ESTIMATES:
        rows.append(box(estimate, args.box_side, False, 1.5))
        rows.append(box(estimate, args.box_side + 2, True, args.crossings))
        rows.append(sod(estimate, args.sod_particles))
        rows += layered_earth(estimate, profile, args.planet_particles, args.evolve)
    table = QTable(rows=rows)
    table["wall_time"].unit = u.s
    table.meta.update({
        "box_side": args.box_side, "box_equal_mass_side": args.box_side + 2,
        "crossings": args.crossings, "sod_particles": args.sod_particles,
        "planet_particles": args.planet_particles, "evolve_dynamical_times": args.evolve,
        **machine_meta(),
    })  # fmt: skip
    table.pprint_all()
    if args.write:
        write_table(table, args.write / "interfaces.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
