"""Physical viscosity and heat conduction: decay rates, conservation, units, wiring.

Decay rates are measured on lattice scenes whose initial state is a single Fourier mode
(an exact eigenvector of the SPH operators there), so the fitted rate is the discrete
operator's own and the error against nu k^2 / kappa k^2 is its discretisation error.
Runs use the serial loops: the problems are small, and on a shared two-core machine the
threaded loops spend more time waiting than computing.
"""

import astropy.units as u
import numpy as np
import pytest

from sphastro import (
    Box,
    HeatConduction,
    IdealGas,
    Particles,
    Scene,
    Simulation,
    UnitSystem,
    Viscosity,
    scenes,
)
from sphastro.physics import Hydrodynamics
from sphastro.scenes.diffusion import measure_decay, no_artificial_dissipation

GAMMA = 5.0 / 3.0


def _hydro(**kw):
    return Hydrodynamics(IdealGas(GAMMA), viscosity=no_artificial_dissipation(),
                         parallel=False, **kw)  # fmt: skip


# -- decay rates --------------------------------------------------------------------------
def test_shear_wave_decays_at_nu_k2_and_converges():
    """v_y = A sin(kx) decays as exp(-nu k^2 t). Measured (quintic): -1.86% at 32
    particles per wavelength, -0.47% at 64: second order (ratio 0.25). It is the kernel
    smoothing of the gradient-of-gradient operator, -k^2 sigma^2 with sigma^2 = h^2/2 the
    quintic's variance: -1.9% at 32 per wavelength (h = dx)."""
    err32 = measure_decay(scenes.shear_wave(32, parallel=False), samples=4).relative_error
    err64 = measure_decay(scenes.shear_wave(64, parallel=False), samples=4).relative_error
    assert abs(err32) < 0.02
    assert abs(err64) < 0.006  # the 2% goal at 64 per wavelength, with a 3x margin
    assert abs(err64) < 0.35 * abs(err32)  # second order would give 0.25


def test_temperature_wave_1d_decays_at_kappa_k2_and_converges():
    """u = u0 + A sin(kx) decays as exp(-kappa k^2 t). Measured (quintic): -0.43%, -0.13%,
    -0.058% at 32, 64, 128 particles per wavelength; the acoustic coupling of the scene
    biases the rate by only 1e-4 (c_s / kappa k = 0.017)."""
    errs = [
        measure_decay(scenes.temperature_wave(n, parallel=False), samples=4).relative_error
        for n in (32, 64, 128)
    ]
    assert abs(errs[0]) < 0.01
    assert abs(errs[1]) < 0.4 * abs(errs[0])
    assert abs(errs[2]) < 0.6 * abs(errs[1])  # approaching a ~4e-4 lattice floor


def test_temperature_wave_2d_decays_at_kappa_k2():
    """Measured (quintic, 32 per wavelength): -0.38%."""
    scene = scenes.temperature_wave(32, dim=2, parallel=False)
    fit = measure_decay(scene, samples=4)
    assert abs(fit.relative_error) < 0.01
    assert scene.parameters["acoustic_bias"] < 2e-4


@pytest.mark.slow
@pytest.mark.parametrize("dim, n, bound", [(1, 256, 1e-3), (2, 64, 2e-3), (2, 128, 1e-3)])
def test_temperature_wave_converged(dim, n, bound):
    """Measured: -4.0e-4 (1D, 256), -3.5e-4 (2D, 64)."""
    fit = measure_decay(scenes.temperature_wave(n, dim=dim, parallel=False), samples=4)
    assert abs(fit.relative_error) < bound


@pytest.mark.slow
def test_shear_wave_converged():
    """Measured (quintic, 128 per wavelength): about -1.2e-3, a quarter of the 64 error."""
    fit = measure_decay(scenes.shear_wave(128, parallel=False), samples=4)
    assert abs(fit.relative_error) < 2e-3


def test_cubic_spline_conduction_plateaus_on_a_lattice():
    """Known: with the cubic spline at h = 1.1 dx the 1D lattice sums that normalise the
    second derivative are 1% off at every resolution (measured +0.95%, +1.03% at 64, 128
    per wavelength), which is why the scenes default to the quintic."""
    errs = []
    for n in (64, 128):
        scene = scenes.temperature_wave(n, kernel="cubic", parallel=False)
        errs.append(measure_decay(scene, samples=2).relative_error)
    assert 0.005 < errs[0] < 0.015
    assert abs(errs[1] - errs[0]) < 0.002  # a plateau, not convergence


def test_bulk_viscosity_damps_a_1d_sound_wave():
    """A standing sound wave (v = A sin kx, c_s = 1) loses energy at 2 Gamma with the
    linear damping rate Gamma = nu_b k^2 / 2 (only bulk viscosity acts in 1D). Measured
    from the kinetic energy after two periods (the density is uniform again then):
    -0.1% at N = 64. Total energy is conserved to 1e-4 of the energy dissipated."""
    n, nu_b, k, amp = 64, 0.01, 2 * np.pi, 1e-3
    x = ((np.arange(n) + 0.5) / n)[:, None]
    p = Particles(x, amp * np.sin(k * x), masses=1.0 / n,
                  internal_energy=1 / (GAMMA * (GAMMA - 1)))  # fmt: skip
    scene = Scene(p, [_hydro(), Viscosity(bulk=nu_b)], UnitSystem.dimensionless(),
                  box=Box.periodic_box([0.0], [1.0]))  # fmt: skip
    sim = Simulation(scene, progress=False)
    e0 = sim.energy()
    sim.run(2.0)
    e1 = sim.energy()
    rate = -np.log(e1["kinetic"] / e0["kinetic"]) / (2 * 2.0)
    assert rate / (0.5 * nu_b * k * k) == pytest.approx(1.0, abs=0.01)
    assert abs(e1["total"] - e0["total"]) < 1e-3 * (e0["kinetic"] - e1["kinetic"])


# -- conservation -------------------------------------------------------------------------
def test_viscous_heating_conserves_total_energy():
    """A strong shear wave (A = 0.1 c_s) loses 86% of its kinetic energy in one e-folding
    time of the amplitude; all of it reappears as heat. Measured |dE| / dE_kin: 2.2e-5,
    5.6e-6, 1.4e-6 for time-step factors 0.25, 0.125, 0.0625: the integrator's second-order
    error; the spatial discretisation conserves energy exactly."""
    errors = []
    for factor in (0.25, 0.125):
        scene = scenes.shear_wave(32, amplitude=0.1, parallel=False)
        scene.physics[1].timestep_factor = factor
        sim = Simulation(scene, progress=False)
        e0 = sim.energy()
        sim.run()
        e1 = sim.energy()
        lost = e0["kinetic"] - e1["kinetic"]
        assert lost > 0.8 * e0["kinetic"]
        errors.append(abs(e1["total"] - e0["total"]) / lost)
        # The heating sigma : grad v / rho is non-negative particle by particle.
        assert sim.particles.fields["viscous_heating"].min() >= 0.0
    assert errors[0] < 1e-4
    assert 3.0 < errors[0] / errors[1] < 5.0  # second order in dt


def _disordered_2d(n=16, seed=1, u_noise=0.1, v_noise=0.0):
    """A periodic lattice jittered by 0.2 spacings, with noisy u (and v)."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x = (x + rng.uniform(-0.2, 0.2, x.shape) / n) % 1.0
    v = v_noise * rng.normal(size=x.shape)
    uu = 0.01 * (1 + u_noise * rng.uniform(-1, 1, len(x)))
    return Particles(x, v, masses=1.0 / len(x), internal_energy=uu)


def test_conduction_on_disordered_particles_is_stable_and_conservative():
    """Noisy u on a jittered lattice: at the default time-step factor the noise decays
    monotonically. Conduction conserves sum m u exactly (each pair exchanges heat
    antisymmetrically, and both kicks of the step conserve it); the total energy changes
    by 2e-11, the hydro integration error of the jittered lattice's pressure forces."""
    p = _disordered_2d()
    scene = Scene(p, [_hydro(), HeatConduction(1.0)], UnitSystem.dimensionless(),
                  box=Box.periodic_box([0.0, 0.0], [1.0, 1.0]))  # fmt: skip
    sim = Simulation(scene, progress=False)
    spread = [np.std(sim.particles.internal_energy)]
    for _ in range(10):
        sim.run(sim.time + 2e-3)
        spread.append(np.std(sim.particles.internal_energy))
    assert np.all(np.diff(spread) < 0)
    assert spread[-1] < 0.3 * spread[0]
    assert sim.steps > 30
    assert sim.conservation()["energy_relative_change"] < 1e-9


def test_viscosity_on_disordered_particles_conserves_momentum_and_energy():
    """Random velocities on a jittered lattice, shear and bulk viscosity: the pair forces
    are antisymmetric, so momentum is conserved to round-off (measured 2e-16). 80% of the
    kinetic energy is dissipated; the total energy changes by 3.5e-3, 1.0e-3 of that for
    time-step factors 0.25, 0.125: second order, larger than for the smooth shear wave
    because noise lives at high wavenumber, where nu k^2 dt is largest."""
    errors = []
    for factor in (0.25, 0.125):
        p = _disordered_2d(u_noise=0.0, v_noise=0.01)
        visc = Viscosity(0.05, bulk=0.05, timestep_factor=factor)
        scene = Scene(p, [_hydro(), visc], UnitSystem.dimensionless(),
                      box=Box.periodic_box([0.0, 0.0], [1.0, 1.0]))  # fmt: skip
        sim = Simulation(scene, progress=False)
        e0 = sim.energy()
        sim.run(0.7)
        e1 = sim.energy()
        assert sim.conservation()["momentum_relative_change"] < 1e-13
        assert e1["kinetic"] < 0.25 * e0["kinetic"]
        errors.append(abs(e1["total"] - e0["total"]) / (e0["kinetic"] - e1["kinetic"]))
    assert errors[0] < 1e-2
    assert 3.0 < errors[0] / errors[1] < 5.0


def test_conduction_time_step_limit_is_needed():
    """The sawtooth mode of a 1D lattice changes by 1 - z + z^2/2 per step (z = lambda dt,
    lambda h^2 / kappa = 4.6 for the cubic spline): stable for C < 0.43. Measured: at the
    default C = 0.1 a sawtooth shrinks 0.65x per step; at C = 1 it grows 6-7x per step
    (conduction sets the step here: the gas is cold, the Courant limit is 500x longer)."""
    amplitudes = {}
    for factor in (0.1, 1.0):
        n = 32
        x = ((np.arange(n) + 0.5) / n)[:, None]
        uu = 0.01 * (1 + 1e-6 * (-1.0) ** np.arange(n))
        p = Particles(x, np.zeros_like(x), masses=1.0 / n, internal_energy=uu)
        scene = Scene(p, [_hydro(), HeatConduction(1.0, timestep_factor=factor)],
                      UnitSystem.dimensionless(), box=Box.periodic_box([0.0], [1.0]))  # fmt: skip
        sim = Simulation(scene, progress=False, sort=False)
        sim.run(max_steps=12, t_end=1.0)
        amplitudes[factor] = np.ptp(sim.particles.internal_energy) / (2e-8)
    assert amplitudes[0.1] < 0.05  # 0.65^12 = 6e-3
    assert amplitudes[1.0] > 1e3


# -- time step, wiring, counters ----------------------------------------------------------
def test_time_step_limits_join_the_integrator():
    """With nu large the viscous limit C h^2 / nu is the global step; with nu small the
    hydro Courant limit is."""
    scene = scenes.shear_wave(32, kinematic=10.0, parallel=False)
    sim = Simulation(scene, progress=False)
    visc = sim.modules[1]
    h = sim.particles.smoothing_length.min()
    assert visc.timestep(sim.particles, sim.derivs, sim.ctx) == pytest.approx(0.25 * h * h / 10)
    assert sim.timestep() == visc.timestep(sim.particles, sim.derivs, sim.ctx)
    scene = scenes.shear_wave(32, kinematic=1e-6, parallel=False)
    sim = Simulation(scene, progress=False)
    assert sim.timestep() == sim.modules[0].timestep(sim.particles, sim.derivs, sim.ctx)


def test_modules_not_in_a_scene_are_never_called(monkeypatch):
    """A shock tube lists only hydro: the Navier-Stokes modules never run (their compute
    would raise here), and the per-module counters have no entry for them."""

    def boom(*args, **kw):
        raise AssertionError("called")

    monkeypatch.setattr(Viscosity, "compute", boom)
    monkeypatch.setattr(HeatConduction, "compute", boom)
    sim = Simulation(scenes.shock_tube(n_particles=100, t_end=0.02, parallel=False),
                     progress=False).run()  # fmt: skip
    timers = sim.metadata()["timers"]
    assert "hydro" in timers
    assert not any(k.startswith(("viscosity", "heat_conduction")) for k in timers)


def test_modules_in_a_scene_are_called_once_per_evaluation():
    scene = scenes.temperature_wave(16, parallel=False)
    scene.physics.insert(1, Viscosity(0.01))
    sim = Simulation(scene, progress=False).run(max_steps=10, t_end=1.0)
    timers = sim.metadata()["timers"]
    for name in ("hydro", "viscosity", "heat_conduction", "viscosity/stress"):
        assert timers[name]["calls"] == sim.steps + 1  # one evaluation at start-up
    assert sim.metadata()["module_parameters"]["heat_conduction"]["diffusivity"] == 1.0
    assert sim.modules[-1].kappa == 1.0  # the code value the loop uses


def test_serial_and_parallel_loops_agree():
    """Gather loops sum each particle's pairs in the same order in both builds."""
    out = []
    for parallel in (False, True):
        p = _disordered_2d(v_noise=0.01)
        physics = [_hydro(), Viscosity(0.05, bulk=0.02, parallel=parallel),
                   HeatConduction(0.1, parallel=parallel)]  # fmt: skip
        box = Box.periodic_box([0, 0], [1.0, 1.0])
        scene = Scene(p, physics, UnitSystem.dimensionless(), box=box)
        sim = Simulation(scene, progress=False)
        out.append((sim.derivs.acceleration.copy(), sim.derivs.rates["internal_energy"].copy()))
    np.testing.assert_array_equal(out[0][0], out[1][0])
    np.testing.assert_array_equal(out[0][1], out[1][1])


@pytest.mark.parametrize("module", [Viscosity(0.1), HeatConduction(0.1)])
def test_modules_need_hydro_earlier_in_the_scene(module):
    p = _disordered_2d()
    box = Box.periodic_box([0, 0], [1.0, 1.0])
    units = UnitSystem.dimensionless()
    with pytest.raises(ValueError, match="which no module listed before it provides"):
        Simulation(Scene(p, [module, _hydro()], units, box=box))
    with pytest.raises(ValueError, match="which no module listed before it provides"):
        Simulation(Scene(_disordered_2d(), [module], units, box=box))


# -- inputs and units ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "make, name",
    [
        (lambda: Viscosity(-1.0), "kinematic"),
        (lambda: Viscosity(np.nan), "kinematic"),
        (lambda: Viscosity(np.inf), "kinematic"),
        (lambda: Viscosity(1.0, bulk=-0.1), "bulk"),
        (lambda: Viscosity(-1e-6 * u.m**2 / u.s), "kinematic"),
        (lambda: HeatConduction(-1.0), "diffusivity"),
        (lambda: HeatConduction(np.nan * u.m**2 / u.s), "diffusivity"),
        (lambda: Viscosity(1.0, timestep_factor=0.0), "timestep_factor"),
        (lambda: HeatConduction(1.0, timestep_factor=np.nan), "timestep_factor"),
    ],
)
def test_invalid_coefficients_are_rejected(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_coefficients_need_area_per_time_units():
    with pytest.raises(u.UnitConversionError, match="kinematic"):
        Viscosity(1.0 * u.m / u.s)
    with pytest.raises(u.UnitConversionError, match="diffusivity"):
        HeatConduction(1.0 * u.kg)
    with pytest.raises(TypeError, match="bulk"):
        Viscosity(1.0, bulk="a lot")


def _physical_shear_wave(**kw):
    units = UnitSystem(length=u.cm, mass=u.g, time=u.s)
    args = dict(wavelength=2 * u.cm, density=1e-3 * u.g / u.cm**2, sound_speed=1 * u.cm / u.s,
                amplitude=1e-3 * u.cm / u.s, kinematic=3e-4 * u.m**2 / u.s, units=units,
                parallel=False)  # fmt: skip
    args.update(kw)
    return scenes.shear_wave(32, **args), units


def test_plain_floats_need_a_dimensionless_scene():
    """In a scene with physical units a bare number is ambiguous: rejected when the module
    is set up (and by the scene builder, which converts its inputs too)."""
    scene, _ = _physical_shear_wave()
    scene.physics[1] = Viscosity(1.0)
    with pytest.raises(u.UnitTypeError, match="kinematic"):
        Simulation(scene)
    with pytest.raises(u.UnitTypeError, match="sound_speed"):
        _physical_shear_wave(sound_speed=1.0)
    scene = scenes.temperature_wave(16, parallel=False)
    scene.physics[1] = HeatConduction(1.0 * u.m**2 / u.s)
    with pytest.raises(u.UnitConversionError, match="diffusivity"):
        Simulation(scene)


def test_shear_wave_in_physical_units():
    """A 2 cm shear wave in gas with nu = 3 cm^2/s (given in m^2/s), c_s = 1 cm/s: the
    Quantities are converted once (code units cm, g, s) and the decay rate
    nu k^2 = 29.6 1/s comes out as in the dimensionless scene (the same discrete operator:
    -1.9% at 32 per wavelength)."""
    scene, units = _physical_shear_wave()
    assert scene.parameters["decay_rate"] == pytest.approx(3.0 * np.pi**2)
    fit = measure_decay(scene, samples=4)
    rate = units.from_code(fit.rate, "frequency")
    assert rate.to_value(1 / u.s) == pytest.approx(3.0 * np.pi**2, rel=0.02)
    assert abs(fit.relative_error) < 0.02
    assert fit.simulation.modules[1].nu == pytest.approx(3.0)


def test_scene_inputs_are_validated():
    with pytest.raises(ValueError, match="n_per_wavelength"):
        scenes.shear_wave(4)
    with pytest.raises(ValueError, match="rows"):
        scenes.shear_wave(32, rows=4)
    with pytest.raises(ValueError, match="amplitude"):
        scenes.temperature_wave(32, internal_energy=0.01, amplitude=0.02)
    with pytest.raises(ValueError, match="dim"):
        scenes.temperature_wave(32, dim=3)
    with pytest.raises(ValueError, match="density"):
        scenes.shear_wave(32, density=-1.0)
