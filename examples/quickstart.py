"""
Quick start: a planet, a collision, and its snapshots in swiftsimio
===================================================================

Build a relaxed Jupiter, collide two of them head-on, write snapshots and a diagnostics
table on one output schedule, and read the snapshots back with swiftsimio, in physical
units only: every number a user gives or gets here is an astropy Quantity.
"""

import os
import tempfile
from pathlib import Path

import astropy.units as u
import matplotlib.pyplot as plt
import swiftsimio

from sphastro import Simulation, scenes
from sphastro.outputs import Diagnostics, Snapshots

n_planet = int(os.environ.get("SPHASTRO_EXAMPLE_N", "1000"))
out = Path(os.environ.get("SPHASTRO_EXAMPLE_OUTPUT", tempfile.mkdtemp(prefix="quickstart_")))

# %%
# A planet: an n = 1 polytrope of Jupiter's mass and radius, relaxed into hydrostatic
# equilibrium (a function the builder calls; it returns when the density matches
# Lane-Emden to the resolution's error floor).
jupiter = scenes.planet(1 * u.M_jup, 1 * u.R_jup, n_particles=n_planet, tolerance=0.08)
particles = jupiter.to_table()
print(f"{len(particles)} particles; the outermost at {particles['x'].max():.2f}")

# %%
# Two of them on a head-on orbit that brings them into contact at the mutual escape
# speed. The scene lists its physics (hydrodynamics and self-gravity, nothing else).
scene = scenes.collision(jupiter, jupiter, velocity=1.0, separation=2.0)
print("physics in the scene:", [m.name for m in scene.physics])
print(f"contact speed {scene.parameters['contact_speed']:.1f}")

# %%
# One run, one output schedule: snapshots every half hour, a diagnostics row every
# 10 minutes. The time steps are cut to land exactly on every output time.
sim = Simulation(scene, time_bins=3)
diagnostics = Diagnostics(out / "diagnostics.ecsv", every=10 * u.min)
snapshots = Snapshots(out, every=0.5 * u.h, overwrite=True)
sim.run(2 * u.h, outputs=[diagnostics, snapshots])
print(f"t = {sim.time:.2f} after {sim.steps} steps; energy {sim.energy()['total']:.4e}")
print(f"max |dE/E| = {diagnostics.table.meta['energy_relative_change']:.1e}")

# %%
# The snapshots are in SWIFT's layout: swiftsimio reads them with their units.
data = swiftsimio.load(str(snapshots.files[-1]))
rho = data.gas.densities.to("g/cm**3")
print(f"{snapshots.files[-1].name}: t = {data.metadata.time.to('hr'):.2f}, "
      f"max density {rho.max():.3f}")  # fmt: skip

# %%
# The energy budget from the diagnostics table (an astropy QTable, with units).
table = diagnostics.table
fig, ax = plt.subplots(figsize=(6, 3.5))
for name in ("kinetic_energy", "internal_energy", "potential_energy", "total_energy"):
    ax.plot(table["time"].to_value(u.h), table[name].to_value(u.J), label=name)
ax.set_xlabel("time [h]")
ax.set_ylabel("energy [J]")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out / "quickstart_energy.png", dpi=110)
print(f"wrote {out / 'quickstart_energy.png'}")
