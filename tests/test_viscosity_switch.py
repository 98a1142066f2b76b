"""The artificial-viscosity switch (Morris & Monaghan 1997) on its own, and the strength of
the viscous force: the Sod and Toro L1 bounds alone let a switch decaying 4x too slowly,
or a doubled viscous force, pass.

The switch evolves :math:`d\\alpha/dt = \\max(-\\nabla\\cdot v, 0)(\\alpha_{max} - \\alpha) -
(\\alpha - \\alpha_{min})\\,\\sigma c / h`: it rises in compression, decays on
:math:`\\tau = h / (\\sigma c)` behind a shock, and stays at :math:`\\alpha_{min}` where
nothing compresses.
"""

import numpy as np
import pytest

from sphastro import (
    ArtificialViscosity,
    Box,
    Hydrodynamics,
    IdealGas,
    Particles,
    Scene,
    Simulation,
    UnitSystem,
    scenes,
)
from sphastro.scenes.planets import copy_particles

VISC = ArtificialViscosity()  # the defaults under test: alpha 0.1..1, sigma = 0.1


def test_alpha_decays_on_the_morris_monaghan_time_scale():
    """Gas at rest (no compression) started at alpha_max: alpha - alpha_min falls as
    exp(-t sigma c / h). After two decay times the measured value is within 1% of the
    exponential (the KDK integration of a linear decay with dt ~ tau / 40); a decay 4x
    too slow would leave 3x more."""
    n = 200
    x = (np.arange(n) + 0.5) / n
    p = Particles(x[:, None], np.zeros((n, 1)), masses=1.0 / n, internal_energy=1.0,
                  fields={"alpha": np.full(n, VISC.alpha_max)})  # fmt: skip
    hydro = Hydrodynamics(IdealGas(1.4))
    scene = Scene(p, [hydro], UnitSystem.dimensionless(),
                  box=Box.periodic_box([0.0], [1.0]))  # fmt: skip
    sim = Simulation(scene, progress=False)
    f = sim.particles.fields
    tau = float(np.median(sim.particles.smoothing_length / (VISC.decay * f["sound_speed"])))
    sim.run(2 * tau)
    expected = (VISC.alpha_max - VISC.alpha_min) * np.exp(-2.0)
    got = f["alpha"] - VISC.alpha_min
    np.testing.assert_allclose(got, expected, rtol=0.01)


@pytest.fixture(scope="module")
def sod():
    sim = Simulation(scenes.shock_tube(n_particles=1000), progress=False).run()
    return sim


def _profile(sim):
    p = sim.particles
    order = np.argsort(p.positions[:, 0])
    f = p.fields
    return (p.positions[order, 0], f["alpha"][order], f["density"][order],
            p.smoothing_length[order], f["sound_speed"][order])  # fmt: skip


def test_alpha_rises_in_the_shock_and_stays_at_alpha_min_where_nothing_moves(sod):
    x, alpha, *_ = _profile(sod)
    exact = scenes.exact_solution(sod.scene)
    smin, smax = exact.wave_speeds()
    t = sod.time
    at_shock = np.abs(x - smax * t) < 0.01
    # Measured peak 0.47 at N = 1000 (the switch gets about half way to alpha_max in the
    # shock's few compressing steps); bound 0.4. Without its source term it stays at 0.1.
    assert alpha[at_shock].max() > 0.4
    # Ahead of every wave (the margins of test_sod's unpolluted-tube check) nothing has
    # compressed the gas since t = 0: alpha never left alpha_min.
    quiet = (np.abs(x) <= 0.5) & ((x < smin * t - 0.12) | (x > smax * t + 0.07))
    assert np.count_nonzero(quiet) > 100
    assert np.abs(alpha[quiet] - VISC.alpha_min).max() < 1e-6


def test_alpha_decays_behind_the_shock_at_sigma_c_over_h(sod):
    """A post-shock particle was shocked at t_s = (x - u* t) / (v_s - u*); alpha - alpha_min
    should fall as exp(-(t - t_s) sigma c / h) with the post-shock c and h. Measured: the
    fitted rate is 0.72 of sigma c / h (the post-shock velocity noise keeps feeding the
    source term, on average 11% of the decay term there); the bound is 0.72 within 30%.
    A switch decaying 4x too slowly gives 0.25."""
    x, alpha, _, h, c = _profile(sod)
    exact = scenes.exact_solution(sod.scene)
    t = sod.time
    v_s = exact.wave_speeds()[1]
    u_star = exact.u_star
    post = (x > u_star * t + 0.01) & (x < v_s * t - 0.01)
    excess = alpha[post] - VISC.alpha_min
    since = t - (x[post] - u_star * t) / (v_s - u_star)
    fit = (excess > 1e-3) & (excess < 0.3)
    assert np.count_nonzero(fit) > 10
    rate = -np.polyfit(since[fit], np.log(excess[fit]), 1)[0]
    expected = VISC.decay * np.median(c[post] / h[post])
    assert 0.72 / 1.3 < rate / expected < 0.72 * 1.3, (rate, expected)


def _derivatives(particles, box, viscosity):
    """Accelerations and du/dt of one evaluation on ``particles`` (a copy)."""
    p = copy_particles(particles)
    if viscosity.alpha_max == 0:
        p.fields["alpha"] = np.zeros(p.n)
    scene = Scene(p, [Hydrodynamics(IdealGas(1.4), viscosity=viscosity)],
                  UnitSystem.dimensionless(), box=box)  # fmt: skip
    sim = Simulation(scene, progress=False)
    return sim.particles, sim.derivs.acceleration.copy(), sim.derivs.rates["internal_energy"].copy()


def test_viscous_heating_balances_the_viscous_force(sod):
    """Mid-run Sod state (t = 0.2, shock and all), one evaluation with viscosity and one
    without (conductivity off in both, the same densities and pressures): the viscous
    force's power is returned as heat, sum m (v . da + du) = 0, to round-off relative to
    the viscous power (measured 1e-16). A viscous force doubled without its heating
    (or heating halved) breaks it by 100%."""
    on = ArtificialViscosity(conductivity=0.0)
    off = ArtificialViscosity(alpha_max=0.0, alpha_min=0.0, conductivity=0.0, switch="none")
    p, a_on, du_on = _derivatives(sod.particles, sod.scene.box, on)
    _, a_off, du_off = _derivatives(sod.particles, sod.scene.box, off)
    power = p.masses * np.sum(p.velocities * (a_on - a_off), axis=1)
    heating = p.masses * (du_on - du_off)
    assert np.abs(power).sum() > 0  # the shock is there: viscosity does work
    assert abs(power.sum() + heating.sum()) < 1e-12 * np.abs(power).sum()
    # Viscosity only takes kinetic energy: it heats (the sum is positive).
    assert heating.sum() > 0
