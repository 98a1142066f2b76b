"""The SelfGravity module: collisionless and gas spheres conserve energy and momentum."""

import numpy as np
import pytest
from tests_helpers import plummer_sphere, uniform_sphere

from sphastro import (
    Box,
    Hydrodynamics,
    IdealGas,
    Particles,
    Scene,
    SelfGravity,
    Simulation,
    UnitSystem,
)


def test_collisionless_plummer_sphere_conserves_energy_and_momentum():
    n = 3000
    x = plummer_sphere(n, seed=2)
    rng = np.random.default_rng(0)
    r = np.linalg.norm(x, axis=1)
    v = rng.normal(size=(n, 3))
    v *= (np.sqrt(0.5 * r**2 / (r**2 + 1) ** 1.5) / np.linalg.norm(v, axis=1))[:, None]
    v -= v.mean(axis=0)  # centre-of-mass frame
    scene = Scene(Particles(x, v, masses=1.0 / n), [SelfGravity(1.0, softening=0.02)],
                  UnitSystem.dimensionless())  # fmt: skip
    sim = Simulation(scene, progress=False).run(2.0)
    e0, e1 = sim.initial_energy["total"], sim.energy()["total"]
    # Leapfrog with the tree's force errors (~1e-3 at theta = 0.5): measured 7e-5; bound
    # 3x that (deterministic run; the former 1e-3 let a 10x worse tree pass).
    assert abs(e1 / e0 - 1) < 2e-4
    # The tree is not exactly antisymmetric: momentum drifts at the force-error level.
    p_scale = np.sum(sim.particles.masses * np.linalg.norm(sim.particles.velocities, axis=1))
    assert np.linalg.norm(sim.particles.momentum()) / p_scale < 1e-3
    assert set(sim.metadata()["timers"]) >= {"self_gravity", "self_gravity/tree_walk"}


def test_gas_sphere_with_kernel_softening_at_h():
    """Hydro + self-gravity, softening = each particle's h (Price & Monaghan 2007): a
    cold uniform sphere starts to collapse; total energy (kinetic + internal +
    potential) is conserved to the integration error."""
    n = 2000
    x = uniform_sphere(n, seed=4)
    p = Particles(x, np.zeros_like(x), masses=1.0 / n, internal_energy=0.05)
    scene = Scene(p, [Hydrodynamics(IdealGas(5 / 3)), SelfGravity(1.0, "smoothing_length")],
                  UnitSystem.dimensionless())  # fmt: skip
    sim = Simulation(scene, progress=False).run(0.3)
    e = sim.energy()
    assert e["potential"] < 0 and e["kinetic"] > 0
    # Measured |dE/E| ~ 1e-4 after 0.3 (a third of the free-fall time).
    assert abs(e["total"] / sim.initial_energy["total"] - 1) < 2e-3
    # It falls inwards: the mean radius shrinks.
    assert np.linalg.norm(sim.particles.positions, axis=1).mean() < np.linalg.norm(x, axis=1).mean()


def test_self_gravity_input_checks():
    with pytest.raises(ValueError, match="softening"):
        SelfGravity(1.0, softening="h")
    with pytest.raises(ValueError, match="method"):
        SelfGravity(1.0, method="fmm")
    p = Particles(np.random.default_rng(0).random((20, 3)), np.zeros((20, 3)), masses=1.0)
    with pytest.raises(ValueError, match="smoothing_length"):
        Simulation(Scene(p, [SelfGravity(1.0, "smoothing_length")], UnitSystem.dimensionless()))
    with pytest.raises(ValueError, match="periodic"):
        Simulation(Scene(p, [SelfGravity(1.0, 0.01)], UnitSystem.dimensionless(),
                         box=Box.periodic_box(np.zeros(3), np.ones(3))))  # fmt: skip


def test_max_softening_caps_the_softening_at_h():
    """eps_i = min(h_i, eps_max): the accelerations equal those of direct summation with
    those softening lengths, and particles with h below the cap are unaffected."""
    from sphastro import gravity
    from sphastro.physics.base import Derivatives

    n = 600
    rng = np.random.default_rng(5)
    x = uniform_sphere(n, seed=6)
    h = rng.uniform(0.05, 0.4, n)
    p = Particles(x, np.zeros_like(x), masses=1.0 / n, internal_energy=0.05,
                  smoothing_length=h)  # fmt: skip
    sg = SelfGravity(1.0, "smoothing_length", max_softening=0.2, method="direct")
    scene = Scene(p, [Hydrodynamics(IdealGas(5 / 3)), sg], UnitSystem.dimensionless())
    sim = Simulation(scene, progress=False)
    d = Derivatives.zeros(sim.particles, ())
    sg.compute(sim.particles, d, sim.ctx)
    eps = np.minimum(sim.particles.smoothing_length, 0.2)
    assert np.any(sim.particles.smoothing_length > 0.2)
    ref = gravity.accelerations(sim.particles.positions, sim.particles.masses, softening=eps,
                                G=1.0, method="direct", kernel="cubic")  # fmt: skip
    np.testing.assert_allclose(d.acceleration, ref, rtol=1e-12, atol=1e-12)
    assert sg.parameters()["max_softening"] == 0.2
    with pytest.raises(ValueError, match="max_softening"):
        SelfGravity(1.0, 0.01, max_softening=0.2)
    with pytest.raises(ValueError, match="max_softening"):
        SelfGravity(1.0, "smoothing_length", max_softening=-1.0)


@pytest.mark.parametrize("method", ["tree", "direct"])
def test_only_the_active_particles_get_new_gravity(method):
    """Individual time steps: with ``ctx.active`` set, the rows of the active particles
    are computed (direct summation: exactly those of a full evaluation; the tree walks
    each group with the sphere of its active targets only, so its approximation differs
    within its accuracy) and the others are left untouched."""
    from sphastro import gravity
    from sphastro.physics.base import Derivatives

    n = 2000
    x = uniform_sphere(n, seed=3)
    p = Particles(x, np.zeros_like(x), masses=1.0 / n, internal_energy=0.05)
    sg = SelfGravity(1.0, 0.02, kernel="cubic", method=method)
    scene = Scene(p, [sg], UnitSystem.dimensionless())
    sim = Simulation(scene, progress=False)
    full = Derivatives.zeros(sim.particles, ())
    sg.compute(sim.particles, full, sim.ctx)
    full_pot = sg._pot.copy()
    sg._acc[:] = 7.0  # marks the rows not recomputed
    active = np.random.default_rng(4).random(n) < 0.3
    sim.ctx.active = active
    part = Derivatives.zeros(sim.particles, ())
    sg.compute(sim.particles, part, sim.ctx)
    sim.ctx.active = None
    if method == "direct":
        np.testing.assert_allclose(part.acceleration[active], full.acceleration[active],
                                   rtol=1e-12)  # fmt: skip
        np.testing.assert_allclose(sg._pot[active], full_pot[active], rtol=1e-12)
    else:
        # Both against direct summation: the tree's error at theta = 0.5 (p99 ~5e-4
        # for this sphere), with a tighter sphere for the partial walk.
        ref = gravity.accelerations(sim.particles.positions, sim.particles.masses,
                                    softening=0.02, G=1.0, method="direct",
                                    kernel="cubic")[active]  # fmt: skip
        scale = np.linalg.norm(ref, axis=1)
        for got in (part.acceleration[active], full.acceleration[active]):
            err = np.linalg.norm(got - ref, axis=1) / scale
            assert np.percentile(err, 99) < 5e-3
    assert np.all(part.acceleration[~active] == 7.0)


def test_relative_criterion_uses_the_last_acceleration():
    """SelfGravity(force_accuracy=): the first evaluation, with no last acceleration, is
    geometric (at the cap theta = 1.0: p99 error 1.1e-2 on this Plummer sphere); the next
    uses the accelerations it left (p99 6.6e-4), as gravity.accelerations(force_accuracy=)
    does with its geometric pass, to the same numbers."""
    from sphastro import gravity
    from sphastro.physics.base import Derivatives

    n = 5000
    x = plummer_sphere(n, seed=2)
    p = Particles(x, np.zeros_like(x), masses=1.0 / n)
    sg = SelfGravity(1.0, 0.0, opening_angle=1.0, force_accuracy=1e-3)
    sim = Simulation(Scene(p, [sg], UnitSystem.dimensionless()), progress=False)
    kw = dict(softening=0.0, G=1.0, opening_angle=1.0)
    x, m = sim.particles.positions, sim.particles.masses  # (in the simulation's order)
    geometric = gravity.accelerations(x, m, **kw)
    relative = gravity.accelerations(x, m, force_accuracy=1e-3, **kw)
    # The Simulation's first evaluation (at its start), then the next.
    np.testing.assert_allclose(sg._acc, geometric, rtol=1e-12, atol=0)
    d = Derivatives.zeros(sim.particles, ())
    sg.compute(sim.particles, d, sim.ctx)
    np.testing.assert_allclose(d.acceleration, relative, rtol=1e-12, atol=0)
    assert not np.allclose(geometric, relative, rtol=1e-6)
    with pytest.raises(ValueError, match="force_accuracy: applies to method='tree'"):
        SelfGravity(1.0, 0.0, method="direct", force_accuracy=1e-3)


def test_local_expansions_can_be_switched_off():
    """SelfGravity(local_expansions=False) walks as gravity.accelerations does without
    them (to round-off), and differs from the default within the tree's accuracy: at
    theta = 0.5 on this sphere both have p99 errors of 5.9e-4 against direct summation,
    and they differ by 7.1e-5 (p99, measured; bound about 3x that)."""
    from sphastro import gravity
    from sphastro.physics.base import Derivatives

    n = 5000
    x = plummer_sphere(n, seed=2)
    out = {}
    for local in (True, False):
        p = Particles(x, np.zeros_like(x), masses=1.0 / n)
        sg = SelfGravity(1.0, 0.0, local_expansions=local)
        sim = Simulation(Scene(p, [sg], UnitSystem.dimensionless()), progress=False)
        d = Derivatives.zeros(sim.particles, ())
        sg.compute(sim.particles, d, sim.ctx)
        xs, m = sim.particles.positions, sim.particles.masses
        walk = gravity.accelerations(xs, m, softening=0.0, G=1.0, local_expansions=local)
        np.testing.assert_allclose(d.acceleration, walk, rtol=1e-12, atol=0)
        assert sg.config()["local_expansions"] is local
        out[local] = d.acceleration
    diff = np.linalg.norm(out[True] - out[False], axis=1) / np.linalg.norm(out[False], axis=1)
    assert 1e-9 < np.percentile(diff, 99) < 2e-4
    with pytest.raises(TypeError, match="local_expansions"):
        SelfGravity(1.0, 0.0, local_expansions="yes")
