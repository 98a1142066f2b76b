"""Gas giants: Lane-Emden references, the polytrope EOS, relaxed planets in equilibrium."""

import math

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

from sphastro import Polytrope, Simulation
from sphastro.reference import lane_emden
from sphastro.scenes import Planet, planet
from sphastro.scenes.planets import density_error, mass_radius, stretched_lattice

# --- Lane-Emden -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "n, xi1, omega",
    # Chandrasekhar (1939), Table 4: first zero and -xi1^2 theta'(xi1).
    [(0.5, 2.75270, 3.78865), (1.5, 3.65375, 2.71406), (3.0, 6.89685, 2.01824)],
)
def test_lane_emden_matches_chandrasekhars_table(n, xi1, omega):
    s = lane_emden.solution(n)
    # The table gives six figures.
    assert s.xi1 == pytest.approx(xi1, abs=1e-5)
    assert s.omega == pytest.approx(omega, abs=1e-5)


def test_numerical_lane_emden_converges_to_the_analytic_n1_solution():
    # n = 1 + 1e-9 goes through the numerical integrator; its theta must be sin(xi)/xi.
    num = lane_emden.solution(1.0 + 1e-9)
    xi = np.linspace(0.0, 3.1, 50)
    assert np.allclose(num.theta_at(xi), lane_emden.solution(1.0).theta_at(xi), atol=1e-7)
    assert num.xi1 == pytest.approx(math.pi, rel=1e-7)


def test_n1_polytrope_has_the_textbook_constants():
    p = lane_emden.polytrope(mass=2.0, radius=3.0, n=1.0, G=1.5)
    assert p.central_density == pytest.approx(math.pi * 2.0 / (4 * 3.0**3))
    assert p.K == pytest.approx(2 * 1.5 * 3.0**2 / math.pi)
    # Mass enclosed by R is M, and M(<r) inverts.
    assert p.enclosed_mass(3.0) == pytest.approx(2.0)
    assert p.enclosed_mass(p.radius_of_mass_fraction(0.3)) == pytest.approx(0.6, rel=1e-5)
    # Integrating rho 4 pi r^2 gives the mass (checks density and mass profile agree).
    r = np.linspace(0, 3.0, 20001)
    m = np.trapezoid(4 * np.pi * r**2 * p.density(r), r)
    assert m == pytest.approx(2.0, rel=1e-6)


def test_lane_emden_rejects_indices_without_a_finite_radius():
    with pytest.raises(ValueError, match="polytropic_index"):
        lane_emden.solution(5.0)


# --- Polytrope EOS ----------------------------------------------------------------------


def test_polytrope_eos_is_on_its_adiabat():
    eos = Polytrope(0.7, 2.0)
    rho = np.array([0.1, 1.0, 3.0])
    p, c = np.empty(3), np.empty(3)
    eos.update(rho, np.zeros(3), p, c)
    assert np.allclose(p, 0.7 * rho**2)
    assert np.allclose(c, np.sqrt(2.0 * p / rho))
    # u = P / ((gamma - 1) rho): an ideal gas of the same gamma with this u has pressure P.
    assert np.allclose((2.0 - 1.0) * rho * eos.internal_energy(rho), p)


def test_polytrope_takes_K_as_a_quantity_and_reports_it_in_units():
    from sphastro import UnitSystem

    units = UnitSystem(1 * u.R_jup, 1 * u.M_jup)
    K_jup = 2 * const.G * (1 * u.R_jup) ** 2 / math.pi  # n = 1 Jupiter
    eos = Polytrope(K_jup, 2.0, units=units)
    # In units with G = R = M = 1 the n = 1 constant is 2/pi.
    assert eos.K == pytest.approx(2 / math.pi, rel=1e-12)
    assert eos.K_quantity.unit.is_equivalent(u.Pa / (u.kg / u.m**3) ** 2)
    assert eos.K_quantity.to_value(u.m**5 / u.kg / u.s**2) == pytest.approx(
        K_jup.to_value(u.m**5 / u.kg / u.s**2)
    )


@pytest.mark.parametrize("K, message", [(-1.0, "K"), (float("nan"), "K"), (1 * u.Pa, "units")])
def test_polytrope_rejects_bad_K(K, message):
    with pytest.raises(ValueError, match=message):
        Polytrope(K, 2.0)


# --- planets ----------------------------------------------------------------------------


def test_stretched_lattice_follows_the_mass_profile():
    prof = lane_emden.polytrope(1.0, 1.0, 1.0)
    x = stretched_lattice(4000, prof)
    r = np.sort(np.linalg.norm(x, axis=1))
    q = (np.arange(4000) + 0.5) / 4000
    assert np.allclose(prof.enclosed_mass(r), q, atol=1e-6)
    assert r.max() < 1.0


N_SMALL = 1500


@pytest.fixture(scope="module")
def small_jupiter():
    # 1500 particles: h is ~0.15 R, too coarse for the 2% of a 10^4 planet; the density
    # error of the relaxed SPH equilibrium is resolution-limited at about 3.5% here
    # (measured: 3.1% at N = 2000, 1.15% at N = 10^4), so the tolerance is 4.5%.
    return planet(1 * u.M_jup, 1 * u.R_jup, N_SMALL, tolerance=0.045, progress=False)


def test_relaxed_planet_is_in_units_and_matches_lane_emden(small_jupiter):
    pl = small_jupiter
    assert isinstance(pl, Planet)
    assert pl.particles.n == N_SMALL
    assert np.isclose(pl.particles.masses.sum(), 1.0)  # code mass unit = M_jup
    assert pl.dynamical_time.to_value(u.min) == pytest.approx(
        np.sqrt((1 * u.R_jup) ** 3 / (const.G * u.M_jup)).to_value(u.min)
    )
    t = pl.relaxation
    # The table's last density error is what the particles have (recomputed here from
    # their densities and the analytic n = 1 profile rho = (pi/4) sin(pi r)/(pi r), r from
    # the centre of mass, inside 0.8 R), not just the relaxation's stopping value.
    p = pl.particles
    com = np.sum(p.masses[:, None] * p.positions, axis=0) / p.masses.sum()
    r = np.linalg.norm(p.positions - com, axis=1)
    exact = np.pi / 4 * np.sinc(r)
    inner = r < 0.8
    rms = np.sqrt(np.mean((p.fields["density"][inner] / exact[inner] - 1) ** 2))
    assert t["density_error"][-1] == pytest.approx(rms, rel=1e-12)
    # The profile, shell by shell: the mean density of each fifth of 0.8 R sits below
    # Lane-Emden by the resolution floor at N = 1500 (measured -3.9%, -3.9%, -4.0%,
    # -2.8%); bound 5% (+25%). A wrong K, mass or radius scaling is off by far more.
    edges = np.linspace(0.0, 0.8, 5)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        shell = (r >= lo) & (r < hi)
        assert abs(np.mean(p.fields["density"][shell] / exact[shell]) - 1) < 0.05, (lo, hi)
    # Returned at rest: the relaxation's damping is over, its residual motion removed.
    assert np.all(p.velocities == 0)
    assert t["time"].unit == u.h
    assert t["time_dynamical"][-1] >= 2.0  # the minimum relaxation time
    assert pl.K.to_value(u.m**5 / u.kg / u.s**2) == pytest.approx(
        (2 * const.G * (1 * u.R_jup) ** 2 / np.pi).to_value(u.m**5 / u.kg / u.s**2)
    )


def test_relaxed_planet_stays_in_equilibrium_without_damping(small_jupiter):
    pl = small_jupiter
    err0 = pl.density_error()
    r90 = mass_radius(pl.particles, 0.9)
    scene = pl.scene(t_end=5.0 * pl.dynamical_time)  # adiabatic gas, no damping
    assert [m.name for m in scene.physics] == ["hydro", "self_gravity"]
    sim = Simulation(scene, progress=False).run()
    p = sim.particles
    # The equilibrium holds: the profile error does not grow by more than half a percent
    # point, the 90% mass radius moves by < 2%, and no particle leaves the planet.
    assert density_error(p, pl.profile) < err0 + 0.005
    assert abs(mass_radius(p, 0.9) / r90 - 1) < 0.02
    r = np.linalg.norm(p.positions - p.positions.mean(0), axis=1)
    assert r.max() < 1.2
    # Energy: leapfrog + tree gravity, |dE/E| well below 1e-3.
    assert sim.conservation()["energy_relative_change"] < 1e-3


def test_planet_round_trips_through_a_snapshot(small_jupiter, tmp_path):
    path = small_jupiter.write(tmp_path / "planet.hdf5")
    back = Planet.read(path)
    assert back.particles.n == N_SMALL
    assert back.mass.to_value(u.M_jup) == pytest.approx(1.0)
    assert back.radius.to_value(u.R_jup) == pytest.approx(1.0)
    assert np.allclose(back.particles.positions, small_jupiter.particles.positions, rtol=1e-12)
    assert np.allclose(
        back.particles.fields["density"], small_jupiter.particles.fields["density"], rtol=1e-12
    )
    assert back.density_error() == pytest.approx(small_jupiter.density_error(), rel=1e-9)


def test_planet_rejects_bad_input_before_work():
    with pytest.raises(ValueError, match="n_particles"):
        planet(n_particles=10)
    with pytest.raises(ValueError, match="polytropic_index"):
        planet(polytropic_index=5.0)
    with pytest.raises(u.UnitConversionError, match="length"):
        planet(radius=1 * u.kg)
