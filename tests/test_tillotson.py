"""The Tillotson equation of state: each branch against values worked by hand, the sound
speed against finite differences of the pressure, units, and a sound wave in granite
run by the hydro module at the speed the EOS gives."""

import math

import astropy.units as u
import numpy as np
import pytest

from sphastro import ArtificialViscosity, Box, Particles, Scene, Simulation, UnitSystem
from sphastro.eos import TILLOTSON_MATERIALS, Tillotson, eos_from
from sphastro.physics import Hydrodynamics

IRON = TILLOTSON_MATERIALS["iron"]


def test_compressed_cold_iron_by_hand():
    """rho = 1.1 rho_0, u = 0: P = A mu + B mu^2 with mu = 0.1, i.e. 1.28e10 + 1.05e9 Pa."""
    eos = Tillotson("iron")  # no units: SI numbers
    assert eos.pressure(1.1 * 7800.0, 0.0)[0] == pytest.approx(1.385e10, rel=1e-12)


def test_compressed_hot_iron_by_hand():
    """rho = 1.2 rho_0, u = 1e6 J/kg: eta = 1.2, mu = 0.2, w = 1e6 / (9.5e6 x 1.44) + 1;
    P = (0.5 + 1.5 / w) rho u + A mu + B mu^2."""
    rho, u_ = 1.2 * 7800.0, 1e6
    w = 1e6 / (9.5e6 * 1.44) + 1
    by_hand = (0.5 + 1.5 / w) * rho * u_ + 1.28e11 * 0.2 + 1.05e11 * 0.04
    assert Tillotson("iron").pressure(rho, u_)[0] == pytest.approx(by_hand, rel=1e-12)


def test_expanded_hot_iron_by_hand():
    """rho = rho_0 / 2, u = 1e7 J/kg > u_cv: eta = 0.5, mu = -0.5, nu = 1,
    w = 1e7 / (9.5e6 / 4) + 1 = 5.2105; P_e = a rho u + (b rho u / w + A mu e^-beta)
    e^-alpha = 1.95e10 + (1.1227e10 - 4.312e8) x 6.738e-3 = 1.9573e10 Pa."""
    rho, u_ = 3900.0, 1e7
    w = 1e7 / (9.5e6 * 0.25) + 1
    by_hand = 0.5 * rho * u_ + (1.5 * rho * u_ / w - 1.28e11 * 0.5 * math.exp(-5)) * math.exp(-5)
    assert by_hand == pytest.approx(1.9573e10, rel=1e-4)
    assert Tillotson("iron").pressure(rho, u_)[0] == pytest.approx(by_hand, rel=1e-12)


def test_hybrid_iron_interpolates_between_the_branches():
    """eta < 1 and u_iv < u < u_cv: the pressure is linear in u between the cold and the
    expanded expressions; half way, their mean."""
    rho, u_mid = 0.8 * 7800.0, 0.5 * (2.4e6 + 8.67e6)
    eta, mu, nu = 0.8, -0.2, 1 / 0.8 - 1
    w = u_mid / (9.5e6 * eta**2) + 1
    p_c = (0.5 + 1.5 / w) * rho * u_mid + 1.28e11 * mu + 1.05e11 * mu**2
    p_e = 0.5 * rho * u_mid + (1.5 * rho * u_mid / w + 1.28e11 * mu * math.exp(-5 * nu)) * (
        math.exp(-5 * nu**2)
    )
    assert Tillotson("iron").pressure(rho, u_mid)[0] == pytest.approx(0.5 * (p_c + p_e), rel=1e-12)


def test_floor_and_cold_ramp():
    """Tension is floored at P_min (iron, cold and stretched: A mu < 0). Water's cold
    pressure falls linearly to zero between eta_min = 0.925 and eta_zero = 0.875: at
    eta = 0.9 (half way), u = 4e5 J/kg (< u_iv, the cold branch) it is half of
    (0.7 + 0.15 / w) rho u + A mu + B mu^2; below eta_zero only the floor is left."""
    assert Tillotson("iron").pressure(0.9 * 7800.0, 0.0)[0] == IRON["P_min"]
    water = Tillotson("water")
    rho, u_, mu = 0.9 * 998.0, 4e5, -0.1
    w = u_ / (7.0e6 * 0.81) + 1
    cold = (0.7 + 0.15 / w) * rho * u_ + 2.18e9 * mu + 1.325e10 * mu**2
    assert cold > 0
    assert water.pressure(rho, u_)[0] == pytest.approx(0.5 * cold, rel=1e-12)
    assert water.pressure(0.85 * 998.0, u_)[0] == TILLOTSON_MATERIALS["water"]["P_min"]


@pytest.mark.parametrize("material", sorted(TILLOTSON_MATERIALS))
def test_sound_speed_is_that_of_the_pressure(material):
    """c^2 = dP/drho|_u + P/rho^2 dP/du|_rho, by central differences of the pressure
    (relative step 1e-6; agreement to 1e-5), over densities 0.5-2 rho_0 and energies
    through all three branches, away from the branch edges, floors and the ramp (where
    the derivative jumps and c^2 is floored)."""
    m = TILLOTSON_MATERIALS[material]
    eos = Tillotson(material)
    rho0, u_iv, u_cv = m["rho_0"], m["u_iv"], m["u_cv"]
    checked = 0
    for eta in (0.5, 0.7, 0.95, 1.05, 1.3, 2.0):
        for u_ in (0.3 * u_iv, 0.5 * (u_iv + u_cv), 2.0 * u_cv):
            rho = eta * rho0
            p, c = eos.pressure(rho, u_)[0], eos.sound_speed(rho, u_)[0]
            if p <= 10 * m["P_min"] or eta < m["eta_min"] + 0.01:
                continue
            hr, hu = 1e-6 * rho, 1e-6 * u_
            dp_drho = (eos.pressure(rho + hr, u_)[0] - eos.pressure(rho - hr, u_)[0]) / (2 * hr)
            dp_du = (eos.pressure(rho, u_ + hu)[0] - eos.pressure(rho, u_ - hu)[0]) / (2 * hu)
            c_sq = dp_drho + p / rho**2 * dp_du
            if c_sq <= m["A"] / rho0:  # floored there
                continue
            assert c**2 == pytest.approx(c_sq, rel=1e-5), (material, eta, u_)
            checked += 1
    assert checked >= 8


def test_bulk_sound_speed_at_the_reference_density():
    """Just above rho_0 and cold, c -> sqrt(A / rho_0) (4051 m/s for iron)."""
    c = Tillotson("iron").sound_speed(7800.0 * (1 + 1e-9), 0.0)[0]
    assert c == pytest.approx(math.sqrt(1.28e11 / 7800.0), rel=1e-6)


def test_units_are_converted_once():
    """In Earth units the code pressure times the code unit of pressure is the SI one."""
    units = UnitSystem(1 * u.R_earth, 1 * u.M_earth)
    eos = Tillotson("granite", units=units)
    rho = units.to_code(3000 * u.kg / u.m**3, "density", "rho")
    e = units.to_code(1e6 * u.J / u.kg, "specific energy", "u")
    p = eos.pressure(rho, e)[0] * units.unit_of("pressure")
    assert p.to_value(u.Pa) == pytest.approx(Tillotson("granite").pressure(3000.0, 1e6)[0],
                                             rel=1e-12)  # fmt: skip
    again = eos_from(eos.config(), units)
    assert again.pressure(rho, e)[0] == eos.pressure(rho, e)[0]
    with pytest.raises(ValueError, match="material: unknown Tillotson material 'cheese'"):
        Tillotson("cheese")


def test_a_sound_wave_in_granite_runs_at_the_eos_sound_speed():
    """1D granite at rho_0 and u = 1e5 J/kg (compressed branch), a standing wave of
    amplitude 1e-4 c: after a quarter period (from the EOS's c) v has passed through
    zero. Measured projection -8.8e-4 at N = 256 (the speed to 0.06%); bound 1.5e-3;
    a sound speed 1% off leaves 1.6e-2."""
    n = 256
    x = ((np.arange(n) + 0.5) / n)[:, None]  # metres; SI (dimensionless units)
    rho0, u0 = 2680.0, 1e5
    eos = Tillotson("granite")
    c = eos.sound_speed(rho0, u0)[0]
    amplitude = 1e-4 * c
    v = amplitude * np.sin(2 * np.pi * x)
    p = Particles(x, v, masses=rho0 / n, internal_energy=u0)
    visc = ArtificialViscosity(alpha_min=0.0, conductivity=0.0)
    scene = Scene(p, [Hydrodynamics(eos, viscosity=visc)], UnitSystem.dimensionless(),
                  box=Box.periodic_box([0.0], [1.0]))  # fmt: skip
    sim = Simulation(scene, progress=False).run(0.25 / c)
    xs, vx = sim.particles.positions[:, 0], sim.particles.velocities[:, 0]
    projection = 2 * np.mean(vx * np.sin(2 * np.pi * xs)) / amplitude
    assert abs(projection) < 1.5e-3, projection
    assert sim.conservation()["energy_relative_change"] < 1e-8
