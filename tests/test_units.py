"""The units boundary: Quantities in, floats inside, clear errors naming the argument."""

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

from sphastro import Particles, UnitSystem


def test_round_trip_and_G_equals_one():
    units = UnitSystem(length=u.R_jup, mass=u.M_jup)
    assert units.G == pytest.approx(1.0, rel=1e-12)
    v = units.to_code(30 * u.km / u.s, "velocity", "velocity")
    back = units.from_code(v, "velocity")
    assert back.to_value(u.km / u.s) == pytest.approx(30.0, rel=1e-12)
    # The time unit is sqrt(R^3 / (G M)) for Jupiter: about 0.5 h.
    t0 = np.sqrt((1 * u.R_jup) ** 3 / (const.G * u.M_jup)).to(u.s)
    assert (1 * units.time).to(u.s).value == pytest.approx(t0.value, rel=1e-12)


def test_explicit_time_unit_gives_physical_G():
    units = UnitSystem(length=u.m, mass=u.kg, time=u.s)
    assert units.G == pytest.approx(const.G.si.value, rel=1e-12)
    assert units.to_code(2 * u.km, "length", "radius") == pytest.approx(2000.0)


def test_wrong_physical_type_names_the_argument():
    units = UnitSystem(length=u.R_jup, mass=u.M_jup)
    with pytest.raises(u.UnitConversionError, match="radius"):
        units.to_code(3 * u.kg, "length", "radius")
    with pytest.raises(u.UnitTypeError, match="velocity"):
        units.to_code(3.0, "velocity", "velocity")
    with pytest.raises(u.UnitConversionError, match="length"):
        UnitSystem(length=u.kg, mass=u.kg)


def test_nan_and_inf_are_refused_by_name():
    units = UnitSystem(length=u.R_jup, mass=u.M_jup)
    with pytest.raises(ValueError, match="separation"):
        units.to_code([1.0, np.nan] * u.R_jup, "length", "separation")
    with pytest.raises(ValueError, match="time"):
        UnitSystem(length=u.m, mass=u.kg, time=np.inf * u.s)


def test_dimensionless_system_takes_plain_floats():
    units = UnitSystem.dimensionless()
    assert units.to_code(0.2, "time", "t_end") == 0.2
    assert units.from_code(0.5, "density") == 0.5


def test_particles_validate_before_any_work():
    x = np.linspace(0, 1, 5)[:, None]
    with pytest.raises(ValueError, match="masses"):
        Particles(x, np.zeros_like(x), masses=-1.0)
    with pytest.raises(ValueError, match="zero particles"):
        Particles(np.zeros((0, 1)), np.zeros((0, 1)), masses=1.0)
    with pytest.raises(ValueError, match="positions"):
        Particles(np.full((3, 1), np.nan), np.zeros((3, 1)), masses=1.0)
    with pytest.raises(ValueError, match="internal_energy"):
        Particles(x, np.zeros_like(x), masses=1.0, internal_energy=-np.ones(5))
    with pytest.raises(ValueError, match="velocities"):
        Particles(x, np.zeros((4, 1)), masses=1.0)
