"""What an equation of state costs per particle update, beside the hydro loops.

For ``--n`` particles in a periodic box of iron (30% of the particles) and rock,
each at a state inside the materials' tables, it times the EOS update (pressure and
sound speed of every particle: what the hydro module calls once per evaluation) of an
ideal gas, Tillotson granite, the ANEOS forsterite table, and the iron/rock mixtures of
both (:class:`sphastro.eos.Materials`); then one full hydro evaluation (neighbour search,
density, EOS, forces) of the same box with the ANEOS mixture, by the simulation's own
timers. Each time is the best of ``--repeat``, after a warm-up (compilation). Writes
``--write``/bench_eos.ecsv.

Run: ``python benchmarks/eos_cost.py [--n 32768] [--repeat 5] [--write docs/data]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.table import QTable

from sphastro import Box, Particles, Scene, Simulation, UnitSystem
from sphastro.eos import IdealGas, Materials, Tabulated, Tillotson
from sphastro.io import write_table
from sphastro.physics import Hydrodynamics
from sphastro.studies import machine_meta


def best(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=32_768)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--write", type=Path)
    args = ap.parse_args(argv)
    n = args.n
    side = round(n ** (1 / 3))
    n = side**3
    rng = np.random.default_rng(0)
    iron = np.arange(n) < int(0.3 * n)
    # States of a layered Earth's interior: iron 9000-13000 kg/m^3, rock 3000-6500,
    # u 1e6-8e6 J/kg (SI throughout: a dimensionless scene).
    rho = np.where(iron, rng.uniform(9000, 13000, n), rng.uniform(3000, 6500, n))
    e = rng.uniform(1e6, 8e6, n)
    p, c = np.empty(n), np.empty(n)
    aneos_mix = Materials([Tabulated("ANEOS_iron"), Tabulated("ANEOS_forsterite")])
    til_mix = Materials([Tillotson("iron"), Tillotson("granite")])
    ids_aneos = np.where(iron, 401, 400).astype(np.int64)
    ids_til = np.where(iron, 100, 101).astype(np.int64)
    cases = [
        ("ideal gas", IdealGas(5 / 3), None),
        ("Tillotson granite", Tillotson("granite"), None),
        ("ANEOS forsterite table", Tabulated("ANEOS_forsterite"), None),
        ("Tillotson iron + granite (Materials)", til_mix, ids_til),
        ("ANEOS iron + forsterite (Materials)", aneos_mix, ids_aneos),
    ]
    rows = []
    for name, eos, ids in cases:
        t = best(lambda eos=eos, ids=ids: eos.update(rho, e, p, c, ids), args.repeat)
        rows.append((name, t / n * 1e9))
        print(f"{name:40s} {t / n * 1e9:8.1f} ns per particle")
    # One hydro evaluation of the box with the ANEOS mixture, by its own timers.
    dx = 1.0 / side
    g = (np.arange(side) + 0.5) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x += rng.normal(0, 0.05 * dx, x.shape)
    parts = Particles(x, np.zeros_like(x), rho * dx**3, e, fields={"material_id": ids_aneos})
    scene = Scene(parts, [Hydrodynamics(aneos_mix)], UnitSystem.dimensionless(),
                  box=Box.periodic_box([0, 0, 0], [1, 1, 1]))  # fmt: skip
    sim = Simulation(scene, progress=False)
    t_eval = best(sim._evaluate, args.repeat)
    rows.append(("hydro evaluation (ANEOS Materials)", t_eval / n * 1e9))
    print(f"{'hydro evaluation (ANEOS Materials)':40s} {t_eval / n * 1e9:8.1f} ns per particle")
    table = QTable(rows=rows, names=("case", "time_per_particle"))
    table["time_per_particle"].unit = u.ns
    table.meta.update({"n_particles": n, "repeat": args.repeat, **machine_meta()})
    if args.write:
        write_table(table, args.write / "bench_eos.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
