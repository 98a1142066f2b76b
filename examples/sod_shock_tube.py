"""
Sod's shock tube
================

Sod's shock tube with SPH, compared with the exact Riemann solution.

Run with ``python examples/sod_shock_tube.py``; it writes ``sod_example.png``.
"""

import matplotlib

matplotlib.use("Agg")

from sphastro import Simulation, scenes  # noqa: E402
from sphastro.plotting import shock_tube_figure  # noqa: E402

# Sod's problem: left (rho, v, P) = (1, 0, 1), right (0.125, 0, 0.1), gamma = 1.4.
# 500 particles in |x| <= 0.5; the scene lists only hydrodynamics.
scene = scenes.shock_tube(n_particles=500, t_end=0.2, kernel="cubic")
print("physics in the scene:", [m.name for m in scene.physics])

sim = Simulation(scene).run()
table = scenes.results_table(sim)  # an astropy QTable beside the exact solution

print(f"steps: {sim.steps}, wall time: {sim.wall_time:.2f} s")
for q in ("density", "velocity", "pressure"):
    print(f"L1({q}) = {table.meta['L1_' + q]:.3e}")
print(f"|dE/E| = {table.meta['energy_relative_change']:.1e}")
print("where the time went:", table.meta["run"]["timers"])

fig = shock_tube_figure(table)
fig.savefig("sod_example.png", dpi=120)
print("wrote sod_example.png")
