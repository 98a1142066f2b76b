"""The Balsara (1995) shear limiter: the curl of the velocity it rests on, its factor
:math:`f = |\\nabla\\cdot v| / (|\\nabla\\cdot v| + |\\nabla\\times v| + 10^{-4} c/h)`, and
what it is for: a Kelvin-Helmholtz mode that a constant :math:`\\alpha = 1` damps grows
with it (McNally et al. 2012's test, :func:`sphastro.scenes.kelvin_helmholtz`)."""

import numpy as np
import pytest

from sphastro import (
    ArtificialViscosity,
    Hydrodynamics,
    IdealGas,
    Particles,
    Scene,
    Simulation,
    UnitSystem,
    scenes,
)
from sphastro.scenes.kelvin_helmholtz import kelvin_helmholtz, kh_amplitude

LIMITED = ArtificialViscosity(balsara=True)


def _lattice_flow(velocity, n=12):
    """A cubic lattice of the open unit cube with v = velocity(x - centre): one
    evaluation of the hydro module with the limiter, and the particles further than a
    kernel support from the faces (whose sums are complete)."""
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    p = Particles(x, velocity(x - 0.5), masses=1.0 / n**3, internal_energy=1.0)
    hydro = Hydrodynamics(IdealGas(5 / 3), viscosity=LIMITED)
    sim = Simulation(Scene(p, [hydro], UnitSystem.dimensionless()), progress=False)
    reach = hydro.kappa * sim.particles.smoothing_length.max()
    pos = sim.particles.positions
    inner = np.all((pos > reach) & (pos < 1 - reach), axis=1)
    assert inner.sum() >= 8
    return sim.particles, hydro._shear, inner


def test_curl_of_a_rigid_rotation_is_twice_its_angular_velocity():
    """v = Omega x r about an oblique axis: curl v = 2 Omega, div v = 0, so f = 0.
    On a cubic lattice the SPH sum is exact to round-off (sum_j m_j x_ij x_ij F/r is
    -rho Omega times the identity, by the grad-h identity and the lattice's symmetry),
    so 1e-10. A wrong velocity component in one term of the cross product (w_y for
    w_z in the y component) is off by 8% on this axis and fails."""
    omega = np.array([0.3, -0.5, 0.8])
    p, shear, inner = _lattice_flow(lambda r: np.cross(omega, r))
    f = p.fields
    np.testing.assert_allclose(f["curl_v"][inner], 2 * np.linalg.norm(omega), rtol=1e-10)
    assert np.all(np.abs(f["div_v"][inner]) < 1e-12)
    assert np.all(shear[inner] < 1e-10)


def test_balsara_factor_is_one_in_pure_compression():
    """v = -r: div v = -3, curl v = 0, so f = 3 / (3 + 1e-4 c/h), 0.99965 here (c = 1.054,
    h = 0.09997): the limiter leaves the viscosity of a shock. The curl is round-off, so
    f matches to 1e-12."""
    p, shear, inner = _lattice_flow(lambda r: -r)
    f = p.fields
    assert np.all(f["curl_v"][inner] < 1e-12)
    c_over_h = f["sound_speed"][inner] / p.smoothing_length[inner]
    np.testing.assert_allclose(shear[inner], 3.0 / (3.0 + 1e-4 * c_over_h), rtol=1e-12)
    assert np.all(shear[inner] > 0.999)


def test_balsara_must_be_a_bool():
    with pytest.raises(TypeError, match="balsara"):
        ArtificialViscosity(balsara="yes")


def test_limiter_changes_nothing_in_1d():
    """1D has no curl: Sod's tube with the limiter is bit for bit the one without."""
    runs = []
    for balsara in (False, True):
        scene = scenes.shock_tube(n_particles=200)
        visc = ArtificialViscosity(balsara=balsara)
        scene.physics[0] = Hydrodynamics(scene.physics[0].eos, viscosity=visc)
        runs.append(Simulation(scene, progress=False).run(0.05))
    np.testing.assert_array_equal(runs[0].particles.velocities, runs[1].particles.velocities)
    assert "curl_v" not in runs[1].particles.fields


def test_limited_run_resumes_bit_for_bit(tmp_path):
    """The factors come from the stored div v and curl v: a checkpointed run resumes
    exactly."""
    scene = kelvin_helmholtz(32, viscosity=ArtificialViscosity(switch="none", balsara=True))
    sim = Simulation(scene, progress=False)
    sim.run(max_steps=10)
    sim.save_checkpoint(tmp_path / "kh.hdf5")
    sim.run(max_steps=20)
    again = Simulation.resume(tmp_path / "kh.hdf5").run(max_steps=20)
    np.testing.assert_array_equal(sim.particles.positions, again.particles.positions)
    np.testing.assert_array_equal(sim.particles.fields["curl_v"],
                                  again.particles.fields["curl_v"])  # fmt: skip


#: Measured (96^2, 2026-12-20) with a constant alpha = 1: the mode's amplitude grew by
#: M(0.9)/M(0.3) = 2.75 with the limiter; without it, it fell to 0.22 of its value.
KH_GROWTH_LIMITED = 2.75


def test_kelvin_helmholtz_mode_grows_under_constant_alpha_with_the_limiter():
    """McNally et al.'s shear layer at 96^2 (equal densities), alpha = 1 throughout (as
    SWIFT's planetary scheme has a constant alpha with this limiter): from t = 0.3
    (past the seed's transient) to 0.9 (still linear) the mode must grow at least
    2.75/1.3 (a 30% margin for the round-off a lattice's chaotic small scales
    amplify); without the limiter it decays (0.22), which fails. The growth rate must
    stay below the sharp interface's 2 k U = 2 pi (measured 1.68): smoothing and
    compressibility only lower it. Energy: |dE/E| measured 1.9e-6 at 0.9; bound 1e-5
    (5x, the time integration's error being what it measures)."""
    scene = kelvin_helmholtz(96, viscosity=ArtificialViscosity(switch="none", balsara=True))
    sim = Simulation(scene, progress=False)
    sim.run(0.3)
    early = kh_amplitude(sim.particles)
    sim.run(0.9)
    late = kh_amplitude(sim.particles)
    assert late / early > KH_GROWTH_LIMITED / 1.3
    assert np.log(late / early) / 0.6 < scene.parameters["growth_bound"]
    assert abs(sim.conservation()["energy_relative_change"]) < 1e-5


def test_kelvin_helmholtz_arguments_are_checked():
    with pytest.raises(ValueError, match="n_side"):
        kelvin_helmholtz(16)
    with pytest.raises(ValueError, match="layer"):
        kelvin_helmholtz(64, layer=0.3)
    with pytest.raises(ValueError, match="density_contrast"):
        kelvin_helmholtz(64, density_contrast=-1.0)
    with pytest.raises(ValueError, match="amplitude"):
        kelvin_helmholtz(64, amplitude=float("nan"))
    with pytest.raises(TypeError, match="pressure: expected a plain number"):
        import astropy.units as u

        kelvin_helmholtz(64, pressure=2.5 * u.Pa)


def test_kh_amplitude_of_the_seed_is_its_amplitude():
    """M = A for the seed A sin(4 pi x) on the lattice (the sums of sin^2 over the
    lattice's columns are exactly half)."""
    scene = kelvin_helmholtz(64, amplitude=0.02)
    assert kh_amplitude(scene.particles) == pytest.approx(0.02, rel=1e-9)


def test_collision_takes_the_limiter_and_checks_it(tiny_planet):
    """``collision(balsara=True)`` (``sphastro collide/impact --balsara true``) gives its
    hydro module the limiter; the default leaves it off; a non-bool is refused by name."""
    from sphastro.scenes import collision

    on = collision(tiny_planet, tiny_planet, balsara=True).physics[0]
    off = collision(tiny_planet, tiny_planet).physics[0]
    assert on.viscosity.balsara and not off.viscosity.balsara
    assert on.viscosity.switch == off.viscosity.switch  # nothing else changed
    with pytest.raises(TypeError, match="balsara"):
        collision(tiny_planet, tiny_planet, balsara="maybe")
