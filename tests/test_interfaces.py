"""The evolved density (``Hydrodynamics(density_estimate="evolved")``) at material
contacts, against standard SPH's kernel-sum density (issue 17).

Bounds are the values measured at these resolutions (``benchmarks/interfaces.py``
prints them for both estimates) plus the margins stated beside them.
"""

import astropy.units as u
import numpy as np
import pytest

from sphastro import Simulation
from sphastro.physics.hydro import Hydrodynamics
from sphastro.scenes.contact import contact_test, two_material_box
from sphastro.scenes.sod import l1_errors, results_table, shock_tube


def test_evolved_density_holds_a_contact_of_unequal_masses_exactly():
    """Iron against granite on one lattice (masses rho dx^3), at rest at one pressure:
    with the evolved density each particle keeps its material's density and
    :math:`\\sum_j V_j \\nabla W_{ij}` vanishes on the lattice, so the Colagrossi &
    Landrini forces are zero and nothing moves (round-off: measured |P/P0 - 1| 3e-14,
    speed 2e-15 c). The kernel sum smooths the jump instead: |P/P0 - 1| 0.297 at the
    start (tests/test_materials.py). The standard force with the sharp densities
    (:math:`P_i/\\rho_i^2 + P_j/\\rho_j^2`) would push the contact apart: the test
    fails with it."""
    r = contact_test(12, density_estimate="evolved")
    assert r["blip0"] < 1e-12 and r["blip"] < 1e-10, r
    assert r["speed"] < 1e-10, r
    assert r["energy_error"] < 1e-12, r


def test_evolved_density_holds_a_contact_of_equal_masses():
    """Each material on its own lattice (nearly equal masses, as in a planet; 14 and 17
    points per metre, 3684 particles), 1.5 (1 m)/c (c: the granite's sound speed).

    Measured: evolved, largest |P/P0 - 1| 0.028 at the end, largest speed 2.4% of the
    granite's sound speed, |dE/E| 2.1e-6; summation, |P/P0 - 1| 0.324 at the start and
    0.241 at the end, speed 2.8%, |dE/E| 8.4e-5. Bounds: 0.04 and 3.5% (the measured
    values plus 40% and 50%: the mismatched lattices' noise sets both), 1e-5, and
    standard SPH's blip above 0.2 (the reason for the option; it is set by the kernel
    and the lattices, not by chance)."""
    evolved = contact_test(14, equal_mass=True, density_estimate="evolved")
    summed = contact_test(14, equal_mass=True, density_estimate="summation")
    assert evolved["blip"] < 0.04, evolved
    assert evolved["speed"] < 0.035, evolved
    assert evolved["energy_error"] < 1e-5, evolved
    assert summed["blip"] > 0.2, summed
    # The materials keep to their halves: the outermost iron started half a spacing
    # from each contact (penetration -0.5) and moved by less than 0.3 spacings.
    assert evolved["penetration"] < -0.2, evolved


def test_evolved_density_in_a_shock_tube():
    """Sod's tube at 1000 particles: the evolved density is not tied to the particles'
    spacing, and a shock leaves the post-shock plateau about 7% dense (measured L1
    errors: density 0.0120, pressure 0.0122, |dE/E| 5.1e-7, against 0.0022 and 0.0019
    with the kernel sum). Bounds: the measured values plus 15%, so the comparison in the
    docs stays true, and energy conserved to 1e-6."""
    out = {}
    for estimate in ("summation", "evolved"):
        scene = shock_tube(n_particles=1000)
        scene.physics[0] = Hydrodynamics(scene.physics[0].eos, density_estimate=estimate)
        sim = Simulation(scene, progress=False)
        sim.run(0.2)
        out[estimate] = l1_errors(results_table(sim))
        assert sim.conservation()["energy_relative_change"] < 1e-6
    assert out["evolved"]["density"] < 0.0138, out
    assert out["evolved"]["pressure"] < 0.014, out
    assert out["summation"]["density"] < out["evolved"]["density"] / 3, out


def test_evolved_density_resumes_bit_for_bit(tmp_path):
    """The evolved density is state: a checkpointed run resumes to the same particles."""
    scene, *_ = two_material_box(6, equal_mass=True, density_estimate="evolved")
    sim = Simulation(scene, progress=False)
    sim.run(2e-5 * u.s)  # the box's code units are m, kg, s
    sim.save_checkpoint(tmp_path / "c.hdf5")
    sim.run(5e-5 * u.s)
    again = Simulation.resume(tmp_path / "c.hdf5")
    again.run(5e-5 * u.s)
    assert again.steps == sim.steps > 5
    for name in ("density", "pressure"):
        np.testing.assert_array_equal(again.particles.fields[name], sim.particles.fields[name])
    np.testing.assert_array_equal(again.particles.positions, sim.particles.positions)


def test_density_estimate_is_checked():
    with pytest.raises(ValueError, match="density_estimate"):
        Hydrodynamics(1.4, density_estimate="smoothed")
    with pytest.raises(ValueError, match="n_side"):
        two_material_box(1)
