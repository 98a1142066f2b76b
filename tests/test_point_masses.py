"""Point-mass orbits with our leapfrog against rebound's IAS15 after ten periods."""

import astropy.units as u
import numpy as np
import pytest

from sphastro import Simulation, scenes
from sphastro.reference import rebound_gravity


def _ias15(scene):
    p = scene.particles
    sim, _, _ = rebound_gravity.simulation(
        p.positions, p.masses, softening=0.0, G=scene.physics[0].G, velocities=p.velocities
    )
    e0 = sim.energy()
    xs, es = rebound_gravity.integrate(sim, [scene.t_end])
    return xs[0], abs(es[0] / e0 - 1)


def _run(scene):
    sim = Simulation(scene, progress=False).run()
    e = sim.energy()["total"] / sim.initial_energy["total"] - 1
    return sim, abs(e)


@pytest.mark.parametrize(
    "build, fine_pos, fine_energy",
    [
        # Measured at dt = P/1600: position error 2.1e-2 a and |dE/E| 7e-7 (Kepler,
        # e = 0.6: the pericentre passage dominates); 4.1e-4 and 3.6e-11 (figure-eight).
        # Bounds: 2.5x the measured values.
        (lambda dt: scenes.kepler(0.6, timestep=dt), 0.05, 2e-6),
        (lambda dt: scenes.figure_eight(timestep=dt), 1e-3, 1e-10),
    ],
    ids=["kepler_e0.6", "figure_eight"],
)
def test_leapfrog_converges_to_ias15_at_second_order(build, fine_pos, fine_energy):
    reference, ias_energy = _ias15(build(None))
    assert ias_energy < 1e-12  # IAS15 is exact to machine precision here
    errors = []
    for dt in (1 / 800, 1 / 1600):
        sim, de = _run(build(dt))
        # ids map our (possibly spatially sorted) particles back to rebound's order.
        errors.append(np.abs(sim.particles.positions - reference[sim.particles.ids]).max())
    assert errors[1] < fine_pos
    assert de < fine_energy
    # Halving the step cuts the error 4x: second order (measured 3.99 and 4.00).
    assert 3.3 < errors[0] / errors[1] < 4.7


def test_point_mass_scene_runs_no_hydro_and_conserves_momentum():
    sim = Simulation(scenes.figure_eight(timestep=1 / 400), progress=False).run()
    assert set(sim.metadata()["timers"]) == {"point_masses", "integration"}
    # Pair forces are antisymmetric: total momentum stays zero to round-off.
    assert np.abs(sim.particles.momentum()).max() < 1e-13


def test_kepler_with_quantities_has_the_physical_period():
    scene = scenes.kepler(0.3, total_mass=1 * u.M_sun, semi_major_axis=1 * u.au)
    period = scene.units.from_code(scene.parameters["period"], "time").to(u.yr)
    # Kepler's third law for 1 au around 1 M_sun: one sidereal year (1.0000174 yr).
    assert abs(period.value - 1.0) < 1e-4


def test_bad_orbit_input_is_named():
    with pytest.raises(ValueError, match="eccentricity"):
        scenes.kepler(1.0)
    with pytest.raises(ValueError, match="mass_ratio"):
        scenes.kepler(0.5, mass_ratio=-1)
    with pytest.raises(ValueError, match="timestep"):
        scenes.figure_eight(timestep=-1)
