"""Layered planets from WoMa profiles (issue 17): the two-layer Tillotson Earth-like
target (30% iron, 70% granite, 0.887 M_earth) relaxed at 2000 particles keeps WoMa's
structure, and keeps it for 5 dynamical times on its own; the 10^4-particle version with
the issue's tolerances is under ``-m slow``."""

import astropy.units as u
import numpy as np
import pytest

from sphastro import Simulation
from sphastro.eos import Materials

pytest.importorskip("woma", reason="layered planets need WoMa (pip install '.[planets]')")

from sphastro.scenes.layered import (  # noqa: E402
    layered_planet,
    material_eos,
    planet_from_woma,
    woma_profile,
)

EARTH = (["Til_iron", "Til_granite"], [0.3, 0.7], 0.887 * u.M_earth)


@pytest.fixture(scope="module")
def earth_profile():
    return woma_profile(*EARTH)


@pytest.fixture(scope="module")
def earth_2000(earth_profile):
    planet = planet_from_woma(earth_profile, 2000, progress=False)
    sim = Simulation(planet.scene(), progress=False)
    sim.run(5 * planet.units.time)
    return planet, sim


def test_woma_profile(earth_profile):
    """WoMa's two-layer solution: mass and layer masses as asked to WoMa's own tolerance
    (its bisection stops at 0.1% in radius: measured -0.12% in mass, 0.07% in the core
    fraction), radius 0.982 R_earth, core-mantle boundary at 0.49 R."""
    p = earth_profile
    assert p.layer_ids == (100, 101)
    assert p.mass == pytest.approx((0.887 * u.M_earth).to_value(u.kg), rel=2e-3)
    assert p.layer_masses[0] / p.mass == pytest.approx(0.3, rel=2e-3)
    assert (p.radius * u.m).to_value(u.R_earth) == pytest.approx(0.982, abs=0.01)
    assert p.layer_radii[0] / p.radius == pytest.approx(0.49, abs=0.01)
    table = p.table()
    assert list(table["material"]) == ["Til_iron", "Til_granite"]
    assert table["mass"].unit == u.M_earth


def test_relaxed_layered_planet_keeps_the_profile(earth_2000):
    """2000 particles, measured after relaxation and after 5 dynamical times alone:
    density error (r < 0.8 R, a kernel support away from the boundary) 0.39% / 0.30%;
    radius enclosing 90% of the mass -3.5% / -3.5% (the outer kernel-width shell,
    whose SPH density lacks neighbours beyond the surface, is compressed: granite's
    pressure falls to its floor a few percent below its surface density); core mass
    fraction to 7e-4 (one particle in 600); the iron all inside WoMa's core radius;
    |dE/E| over the 5 t_dyn 1.2e-5. Bounds: 1%, 5%, 1/600 (a particle), none outside,
    1e-4: the measured values plus margins of 40% or more, at this N."""
    planet, sim = earth_2000
    before, after = planet.structure(), planet.structure(sim.particles)
    for s in (before, after):
        assert s["density_error"] < 0.01, s
        assert abs(s["radius_error"]) < 0.05, s
        assert abs(s["core_mass_fraction_error"]) < 1 / 600, s
        assert s["inner_layer_mixing"] == 0.0, s
    assert sim.conservation()["energy_relative_change"] < 1e-4
    assert planet.relaxation["density_error"][-1] < planet.parameters["relaxation_tolerance"]
    p = planet.particles
    assert set(np.unique(p.fields["material_id"])) == {100, 101}
    assert np.all(p.velocities == 0)
    t = planet.to_table()
    assert "material_id" in t.colnames and t["density"].unit.physical_type == "mass density"


@pytest.mark.slow  # 30 s; the tiny evolved impact (test_impact.py) relaxes evolved planets
def test_evolved_density_planet(earth_profile):
    """The same Earth relaxed and evolved with the evolved density (which starts each
    particle at its own layer's profile density; the relaxation stops on the kinetic
    criterion). Measured after relaxation / 5 t_dyn: radius enclosing 90% of the mass
    -1.6% / -1.8% (summation: -3.5%: the surface shell keeps its density), density error
    6.0% / 6.2% (the lattice's rearrangement, frozen into the evolved density),
    |dE/E| 3.4e-6. Bounds: 2.5% (the measured value plus 40%, and better than standard
    SPH's), 8%, 1e-5; the iron stays inside WoMa's core radius."""
    planet = planet_from_woma(earth_profile, 2000, progress=False, density_estimate="evolved")
    sim = Simulation(planet.scene(density_estimate="evolved"), progress=False)
    sim.run(5 * planet.units.time)
    for s in (planet.structure(), planet.structure(sim.particles)):
        assert abs(s["radius_error"]) < 0.025, s
        assert s["density_error"] < 0.08, s
        assert s["inner_layer_mixing"] == 0.0, s
    assert sim.conservation()["energy_relative_change"] < 1e-5


def test_a_softer_mantle_fails_the_bounds(earth_2000):
    """The relaxed planet evolved for 5 t_dyn with a mantle 20% softer than granite
    (Tillotson A and B x 0.8) leaves WoMa's structure by more than the bounds above:
    measured density error 1.36% (bound 1%), radius -4.9%. (10% softer: 0.65% and
    -4.2%, inside the bounds: that is this test's sensitivity at 2000 particles.)"""
    from sphastro.eos import Tillotson

    planet, _ = earth_2000
    granite = Tillotson("granite", units=planet.units)
    softer = dict(granite.parameters, A=0.8 * granite.parameters["A"],
                  B=0.8 * granite.parameters["B"])  # fmt: skip
    scene = planet.scene()
    scene.physics[0].eos = Materials([Tillotson("iron", units=planet.units),
                                      Tillotson("granite", parameters=softer)])  # fmt: skip
    sim = Simulation(scene, progress=False)
    sim.run(5 * planet.units.time)
    assert planet.structure(sim.particles)["density_error"] > 0.01


def test_errors():
    with pytest.raises(ValueError, match="mass_fractions: must be positive and sum to 1"):
        layered_planet(["Til_iron", "Til_granite"], [0.3, 0.6])
    with pytest.raises(ValueError, match="mass_fractions: expected one fraction"):
        layered_planet(["Til_iron", "Til_granite"], [1.0])
    with pytest.raises(ValueError, match="materials: unknown \\['Til_gold'\\]"):
        layered_planet(["Til_gold"], [1.0])
    with pytest.raises(u.UnitsError, match="surface_pressure"):
        layered_planet(["Til_iron"], [1.0], surface_pressure=3 * u.K)
    with pytest.raises(TypeError, match="woma_planet: expected a woma.Planet"):
        planet_from_woma(object())
    with pytest.raises(ValueError, match="material_id: 999"):
        material_eos(999)
    # Each material id maps to its EOS: Tillotson granite, the ANEOS forsterite table.
    assert repr(material_eos(101)) == "Tillotson('granite', id 101)"
    assert repr(material_eos(400)) == "Tabulated('ANEOS_forsterite', id 400)"
    assert Materials([material_eos(101), material_eos(400)]).material_ids == (101, 400)


@pytest.mark.slow
def test_layered_earth_at_10000_particles(earth_profile):
    """The issue's target at 10^4 particles: RMS density error <= 3% inside 0.8 R away
    from the core-mantle boundary, core mass fraction exact to 1%, radius within 2%,
    after relaxation and for 5 dynamical times after it. Measured
    (benchmarks/layered_planet.py, docs/data/layered_earth.ecsv): 0.33% / 0.41%,
    4e-5, 0.86% / 0.87%; |dE/E| 1.1e-6."""
    planet = planet_from_woma(earth_profile, 10_000, progress=False)
    sim = Simulation(planet.scene(), progress=False)
    sim.run(5 * planet.units.time)
    for s in (planet.structure(), planet.structure(sim.particles)):
        assert s["density_error"] < 0.03, s
        assert abs(s["core_mass_fraction_error"]) < 0.01, s
        assert abs(s["radius_error"]) < 0.02, s
    assert sim.conservation()["energy_relative_change"] < 1e-4


def test_planet_cli_builds_a_layered_planet(tmp_path, capsys):
    """``sphastro planet --layers``: WoMa's profile relaxed at 2000 particles (as above:
    density error 0.39%), the snapshot with MaterialIDs, the profile table, the figure."""
    import h5py
    from astropy.table import QTable

    from sphastro.cli import main

    out = tmp_path / "earth"
    assert main(["planet", "--layers", "Til_iron:0.3,Til_granite:0.7", "--mass", "0.887 M_earth",
                 "--n-particles", "2000", "--output", str(out), "-q"]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "Til_iron 0.3 + Til_granite 0.7" in text
    error = float(text.split("RMS density error ")[1].split("%")[0])
    assert error < 1.0
    with h5py.File(out / "planet.hdf5") as f:
        assert set(np.unique(f["PartType0/MaterialIDs"][:]).tolist()) == {100, 101}
    profile = QTable.read(out / "planet_profile.ecsv")
    assert profile["density"].unit == u.kg / u.m**3 and profile.meta["layers"] == [100, 101]
    assert (out / "profile.png").is_file() and (out / "relaxation.ecsv").is_file()
    with pytest.raises(SystemExit):
        main(["planet", "--layers", "Til_iron0.3", "--output", str(tmp_path / "x")])
    assert "expected MATERIAL:FRACTION" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="mass_fractions"):
        main(["planet", "--layers", "Til_iron:0.3,Til_granite:0.3", "--output",
              str(tmp_path / "y")])  # fmt: skip
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_a_collision_starts_from_the_relaxed_densities(earth_profile):
    """The collision scene carries each body's relaxed density (in its own units), so an
    evolved density starts from it, not from a kernel sum that smooths each layer
    boundary again."""
    from sphastro.scenes import collision

    bodies = [planet_from_woma(earth_profile, n, progress=False, kinetic_tolerance=1.0,
                               min_time=0.5, density_estimate="evolved")
              for n in (300, 100)]  # fmt: skip
    scene = collision(*bodies, density_estimate="evolved")
    rho = scene.particles.fields["density"]
    for body, part in zip(bodies, (rho[:300], rho[300:]), strict=True):
        factor = (1 * body.units.unit_of("density")).to_value(scene.units.unit_of("density"))
        np.testing.assert_allclose(part, body.particles.fields["density"] * factor, rtol=1e-12)
    assert scene.physics[0].density_estimate == "evolved"
