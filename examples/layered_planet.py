"""
A layered planet of real materials: an iron core and a granite mantle
=====================================================================

WoMa solves the hydrostatic profile of a two-layer Earth-like planet (30% Tillotson
iron, 70% Tillotson granite, 0.887 Earth masses, isothermal at 2000 K); sphastro places
equal-mass SPH particles on it, relaxes them with each layer's own equation of state,
checks the structure against WoMa's, and evolves the planet on its own, each particle
with its material's EOS (its ``material_id``). Needs ``pip install "sphastro[planets]"``.
"""

import os

import astropy.units as u
import matplotlib.pyplot as plt

from sphastro import Simulation
from sphastro.plotting import layered_profile_figure
from sphastro.scenes import layered_planet

n = int(os.environ.get("SPHASTRO_EXAMPLE_N", "2000"))

# %%
# The planet: materials from the centre out, their mass fractions, the total mass.
earth = layered_planet(["Til_iron", "Til_granite"], [0.3, 0.7], 0.887 * u.M_earth,
                       n_particles=max(n, 2000), progress=False)  # fmt: skip
print(earth.layers)
s = earth.structure()
print(f"relaxed: RMS density error {s['density_error']:.2%} (r < 0.8 R, away from the core "
      f"boundary), radius {s['radius_error']:+.2%}, core mass fraction "
      f"{s['core_mass_fraction_error']:+.1e}")  # fmt: skip

# %%
# On its own for two dynamical times: hydrodynamics with both materials, self-gravity.
sim = Simulation(earth.scene(), progress=False)
sim.run(2 * earth.units.time)
s = earth.structure(sim.particles)
print(f"after {sim.time.to(u.h):.2f}: RMS density error {s['density_error']:.2%}, "
      f"|dE/E| = {sim.conservation()['energy_relative_change']:.1e}")  # fmt: skip

fig = layered_profile_figure(earth)
fig.savefig("layered_planet.png", dpi=110)
plt.show()
