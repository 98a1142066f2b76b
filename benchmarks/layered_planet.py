"""Layered planets of issue 17: WoMa profile, relaxation, 5 dynamical times.

A two-layer Tillotson planet (``--planet earth``: 30% iron core, 70% granite mantle,
0.887 M_earth, isothermal at 2000 K, surface pressure 1e5 Pa; ``--planet earth_aneos``:
the same with ANEOS iron and forsterite tables; or ``--planet jupiter``:
a 5% HM80 rock core under an adiabatic CD21 H-He envelope, 1 M_jup, 165 K and 1 bar at
the surface) is solved by WoMa, relaxed into
``--n-particles`` SPH particles by :func:`sphastro.scenes.layered.planet_from_woma`, and
then evolved on its own (no damping, each material at its particles' own u) for
``--evolve`` dynamical times. The structure diagnostics of
:meth:`~sphastro.scenes.layered.LayeredPlanet.structure` after relaxation and after the
evolution, the energy conservation and the wall times go to
``--write``/layered_PLANET.ecsv; the radial profiles (SPH density in radial bins, per
material, against WoMa's) to ``--write``/layered_PLANET_profile.ecsv. Nothing else
should run meanwhile.

Run: ``python benchmarks/layered_planet.py [--planet earth|earth_aneos|jupiter]
[--n-particles 10000] [--evolve 5] [--tolerance TOL] [--write docs/data]``.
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
from sphastro.scenes.layered import planet_from_woma, woma_profile
from sphastro.scenes.planets import _radii
from sphastro.studies import machine_meta

#: The planets: materials from the centre out, mass fractions, mass, surface state and
#: WoMa's temperature-density relation per layer.
PLANETS = {
    "earth": (["Til_iron", "Til_granite"], [0.3, 0.7], 0.887 * u.M_earth, 1e5 * u.Pa,
              2000 * u.K, ["power=0", "power=0"]),
    "earth_aneos": (["ANEOS_iron", "ANEOS_forsterite"], [0.3, 0.7], 0.887 * u.M_earth,
                    1e5 * u.Pa, 2000 * u.K, ["power=0", "power=0"]),
    "jupiter": (["HM80_rock", "CD21_HHe"], [0.05, 0.95], 1.0 * u.M_jup, 1e5 * u.Pa,
                165 * u.K, ["power=0", "adiabatic"]),
}  # fmt: skip


def radial_profile(planet, particles, bins: int = 40) -> QTable:
    """Median SPH density of each material in radial bins (SI), with WoMa's there."""
    r = _radii(particles)
    rho = particles.fields["density"] * float((1 * planet.units.unit_of("density")).si.value)
    ids = particles.fields["material_id"]
    edges = np.linspace(0.0, r.max(), bins + 1)
    rows = []
    for mid in planet.profile.layer_ids:
        sel = ids == mid
        k = np.digitize(r[sel], edges) - 1
        for b in range(bins):
            inside = k == b
            if inside.sum() >= 5:
                rc = 0.5 * (edges[b] + edges[b + 1])
                ref = float(planet.profile.density(np.array([rc]), planet.units)[0])
                ref *= float((1 * planet.units.unit_of("density")).si.value)
                rows.append((mid, rc, float(np.median(rho[sel][inside])), ref,
                             int(inside.sum())))  # fmt: skip
    t = QTable(rows=rows, names=("material_id", "radius", "density", "woma_density", "count"))
    t["density"].unit = t["woma_density"].unit = u.kg / u.m**3
    t["radius"] = t["radius"] * planet.radius.to(u.R_earth)
    return t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-particles", type=int, default=10_000)
    ap.add_argument("--evolve", type=float, default=5.0, help="dynamical times")
    ap.add_argument("--planet", choices=sorted(PLANETS), default="earth",
                    help="earth: the Tillotson target; earth_aneos: the same with ANEOS iron "
                    "and forsterite (the impact's); jupiter: a 5%% HM80 rock core in a "
                    "CD21 H-He envelope (adiabatic), 1 M_jup")  # fmt: skip
    ap.add_argument(
        "--tolerance",
        type=float,
        default=None,
        help="relaxation tolerance (default: planet_from_woma's)",
    )
    ap.add_argument("--write", type=Path, help="directory for the two tables")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    materials, fractions, mass, p_s, t_s, kinds = PLANETS[args.planet]
    profile = woma_profile(materials, fractions, mass, surface_pressure=p_s,
                           surface_temperature=t_s, temperature_profile=kinds)  # fmt: skip
    t_woma = time.perf_counter() - t0
    t0 = time.perf_counter()
    planet = planet_from_woma(profile, args.n_particles, progress=False,
                              tolerance=args.tolerance)  # fmt: skip
    t_relax = time.perf_counter() - t0
    rows = [{"stage": "relaxed", "time": 0.0, "wall_time": t_relax, "energy_error": np.nan,
             **planet.structure()}]  # fmt: skip
    sim = Simulation(planet.scene(), progress=False)
    t0 = time.perf_counter()
    sim.run(args.evolve * planet.units.time)
    t_run = time.perf_counter() - t0
    rows.append({"stage": "evolved", "time": args.evolve, "wall_time": t_run,
                 "energy_error": sim.conservation()["energy_relative_change"],
                 **planet.structure(sim.particles)})  # fmt: skip
    table = QTable(rows=rows)
    table["time"].unit = u.dimensionless_unscaled
    table["wall_time"].unit = u.s
    table.meta.update({
        "n_particles": args.n_particles, "materials": ",".join(materials),
        "mass_fractions": ",".join(map(str, fractions)), "mass": mass,
        "surface_temperature": t_s, "temperature_profiles": ",".join(kinds),
        "radius": planet.radius, "dynamical_time": planet.dynamical_time,
        "woma_wall_time": t_woma * u.s, "relaxation_steps": int(planet.relaxation["steps"][-1]),
        "relaxation_time_dynamical": float(planet.relaxation["time_dynamical"][-1]),
        "evolve_steps": sim.steps, **machine_meta(),
    })  # fmt: skip
    table.pprint_all()
    profile_table = radial_profile(planet, sim.particles)
    profile_table.meta.update(table.meta)
    if args.write:
        write_table(table, args.write / f"layered_{args.planet}.ecsv")
        write_table(profile_table, args.write / f"layered_{args.planet}_profile.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
