"""A relaxed n = 1 Jupiter evolved without damping: does it stay in equilibrium?

Builds (or reads, with ``--planet FILE`` from ``sphastro planet``) a planet, evolves it as
an adiabatic ideal gas with self-gravity for ``--t-end`` dynamical times and prints a
table: RMS density error against Lane-Emden inside 0.8 R, the 90% mass radius, the
largest particle radius, |dE/E| and wall time, at each dynamical time.

    python benchmarks/planet_equilibrium.py --n-particles 10000 --t-end 10
"""

import argparse
import time

import astropy.units as u
import numpy as np

from sphastro import Simulation
from sphastro.scenes import Planet, planet
from sphastro.scenes.planets import density_error, mass_radius


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n-particles", type=int, default=10_000)
    ap.add_argument("--planet", default=None, help="a planet snapshot to start from")
    ap.add_argument("--t-end", type=float, default=10.0, help="dynamical times (10)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if args.planet:
        pl = Planet.read(args.planet)
    else:
        pl = planet(1 * u.M_jup, 1 * u.R_jup, args.n_particles, tolerance=0.015)
        last = pl.relaxation[-1]
        print(
            f"relaxed {pl.particles.n} particles in {last['time_dynamical']:.1f} t_dyn, "
            f"{time.perf_counter() - t0:.1f} s: RMS density error {last['density_error']:.4f}"
        )
    print(f"t_dyn = sqrt(R^3/GM) = {pl.dynamical_time.to(u.min):.2f}")
    sim = Simulation(pl.scene(), progress=False)
    r90_0 = mass_radius(sim.particles, 0.9)
    print(f"{'t/t_dyn':>8} {'rho err':>9} {'r90/r90_0':>10} {'r_max':>7} {'|dE/E|':>9} "
          f"{'steps':>6} {'wall s':>7}")  # fmt: skip
    for t in np.arange(0.0, args.t_end + 1e-9, 1.0):
        sim.run(t * pl.dynamical_time)
        p = sim.particles
        r = np.linalg.norm(p.positions - p.positions.mean(0), axis=1)
        print(
            f"{t:8.1f} {density_error(p, pl.profile):9.4f} {mass_radius(p, 0.9) / r90_0:10.4f} "
            f"{r.max():7.3f} {sim.conservation()['energy_relative_change']:9.2e} "
            f"{sim.steps:6d} {sim.wall_time:7.1f}"
        )
    per = sim.wall_time / max(sim.steps, 1) / p.n * 1e6
    print(f"{per:.2f} us per particle update; timers: {sim.timers.as_dict()}")


if __name__ == "__main__":
    main()
