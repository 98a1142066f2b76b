"""
Two gas giants collide
======================

Two Jupiters collide head-on at their mutual escape velocity.

Run with ``python examples/gas_giant_collision.py``; it writes ``collision_maps.png`` and
``collision_energy.png``. The particle number is small so that the example finishes in
about a minute; the set-up the docs discuss uses 2 x 10^4 particles
(``sphastro collide``). Set ``SPHASTRO_EXAMPLE_N`` to change it.
"""

import os

import astropy.units as u
import matplotlib

matplotlib.use("Agg")

from sphastro import scenes  # noqa: E402
from sphastro.plotting import collision_maps_figure, energy_figure  # noqa: E402
from sphastro.runs import run_collision  # noqa: E402

n_planet = int(os.environ.get("SPHASTRO_EXAMPLE_N", "1000"))

# A Jupiter-mass n = 1 polytrope, relaxed into hydrostatic equilibrium. With so few
# particles the SPH equilibrium departs from Lane-Emden by a few per cent (1% at 10^4).
jupiter = scenes.planet(1 * u.M_jup, 1 * u.R_jup, n_particles=n_planet, tolerance=0.08)
print(f"relaxed: RMS density error {jupiter.density_error():.2%}, K = {jupiter.K:.4g}")

# Head-on (impact parameter 0) at the mutual escape velocity, from 4 R_jup apart.
scene = scenes.collision(
    jupiter, jupiter, impact_parameter=0.0, velocity=1.0, separation=2.0, t_end=12 * u.h
)
print("physics in the scene:", [m.name for m in scene.physics])
print(f"contact speed: {scene.parameters['contact_speed']:.1f}")

run = run_collision(scene)
d = run.diagnostics
print(f"steps: {run.simulation.steps}, wall time: {run.simulation.wall_time:.1f} s")
print(f"max |dE/E| = {d.meta['energy_relative_change']:.1e}")
print(f"largest bound remnant at the end: {d['bound_mass'][-1]:.3f}")
print(f"pre-contact separation vs rebound: {d.meta['max_precontact_separation_error']:.2%}")

# The figures stay open so that the docs gallery shows them too.
collision_maps_figure(run.maps, run.extent).savefig("collision_maps.png", dpi=120)
energy_figure(d).savefig("collision_energy.png", dpi=120)
print("wrote collision_maps.png and collision_energy.png")
