"""Quantities in, Quantities out, at every edge a user touches; one output schedule; the
module contract (what modules provide and require, the fields they write)."""

import logging

import astropy.units as u
import h5py
import numpy as np
import pytest
from astropy.table import QTable

from sphastro import (
    Damping,
    Hydrodynamics,
    IdealGas,
    Particles,
    PointMasses,
    Scene,
    SelfGravity,
    Simulation,
    UnitSystem,
    Viscosity,
    scenes,
)
from sphastro.fields import Field, known_fields
from sphastro.outputs import Checkpoints, DensityMaps, Diagnostics, Monitor, Snapshots
from sphastro.parameters import Parameter
from sphastro.physics import PhysicsModule
from sphastro.physics.base import MODULES

AU_MSUN = UnitSystem(u.au, u.M_sun)


# --- Particles ----------------------------------------------------------------------------


def test_particles_refuse_quantities_and_point_to_from_quantities():
    """The code-unit container must not drop a unit silently (30 km/s is not 30 code
    units of velocity)."""
    with pytest.raises(TypeError, match=r"velocities: .*from_quantities"):
        Particles(positions=[[1.0, 0, 0]], velocities=[[0, 30, 0]] * u.km / u.s, masses=1.0)
    with pytest.raises(TypeError, match="masses"):
        Particles([[1.0, 0, 0]], [[0, 0, 0]], masses=[1.0] * u.kg)


def test_from_quantities_converts_each_field_by_its_physical_type():
    p = Particles.from_quantities(
        AU_MSUN,
        positions=[[1, 0, 0], [0, 2, 0]] * u.au,
        velocities=[[0, 30, 0], [0, 0, 0]] * u.km / u.s,
        masses=[1, 2] * u.M_earth,
        internal_energy=[1e6, 2e6] * u.J / u.kg,
        density=[1, 2] * u.g / u.cm**3,
    )
    # Code velocity unit: 1 au / (1 yr / 2 pi) = 29.78 km/s.
    v_unit = (1 * AU_MSUN.unit_of("velocity")).to_value(u.km / u.s)
    assert p.velocities[0, 1] == pytest.approx(30.0 / v_unit, rel=1e-12)
    assert p.masses[1] == pytest.approx((2 * u.M_earth).to_value(u.M_sun), rel=1e-12)
    assert p.fields["density"][1] == pytest.approx(
        float(AU_MSUN.to_code(2 * u.g / u.cm**3, "density", "rho")), rel=1e-12
    )
    with pytest.raises(u.UnitConversionError, match="velocities"):
        Particles.from_quantities(AU_MSUN, positions=[[1, 0, 0]] * u.au,
                                  velocities=[[0, 1, 0]] * u.kg, masses=[1] * u.M_sun)  # fmt: skip
    with pytest.raises(u.UnitTypeError, match="positions"):
        Particles.from_quantities(AU_MSUN, positions=[[1, 0, 0]], masses=[1] * u.M_sun)


def test_to_table_has_the_documented_columns_with_units():
    p = Particles.from_quantities(
        AU_MSUN, positions=[[1, 0, 0], [0, 2, 0]] * u.au, masses=[1, 2] * u.M_earth,
        smoothing_length=[0.1, 0.1] * u.au, density=[1, 2] * u.g / u.cm**3,
        material_id=np.array([100, 101]),
    )  # fmt: skip
    t = p.to_table(AU_MSUN)
    assert isinstance(t, QTable)
    assert t.colnames == ["x", "y", "z", "vx", "vy", "vz", "mass", "density",
                          "internal_energy", "smoothing_length", "ids", "material_id"]  # fmt: skip
    assert t["y"][1].to_value(u.au) == pytest.approx(2.0)
    assert t["density"][1].to_value(u.g / u.cm**3) == pytest.approx(2.0)
    assert t["vx"].unit.physical_type == "speed"
    assert list(t["material_id"]) == [100, 101]


# --- Simulation: times, energies ------------------------------------------------------------


def test_simulation_takes_and_gives_quantities():
    scene = scenes.kepler(total_mass=1 * u.M_sun, semi_major_axis=1 * u.au)
    sim = Simulation(scene, progress=False)
    assert sim.time == 0 * u.h
    sim.run(0.1 * u.yr)
    assert sim.time.to_value(u.yr) == pytest.approx(0.1, rel=1e-12)  # lands exactly
    e = sim.energy()
    assert set(e) == {"kinetic", "internal", "potential", "total"}
    assert e["total"].unit.physical_type == "energy"
    assert sim.momentum().unit.physical_type == "momentum"
    assert sim.angular_momentum().unit.physical_type == "angular momentum"
    # A plain number for a dimensional scene says what to pass and the code unit.
    with pytest.raises(TypeError, match=r"t_end: .*Quantity.*code unit of time here is"):
        sim.run(2.0)
    with pytest.raises(ValueError, match="before the simulation's time"):
        sim.run(0.05 * u.yr)
    with pytest.raises(u.UnitConversionError, match="t_end"):
        sim.run(3 * u.kg)


def test_dimensionless_scenes_keep_plain_floats():
    sim = Simulation(scenes.shock_tube(n_particles=100, t_end=0.01), progress=False).run()
    assert isinstance(sim.time, float) and sim.time == pytest.approx(0.01)
    assert isinstance(sim.energy()["total"], float)
    with pytest.raises(u.UnitConversionError, match="t_end"):
        sim.run(1 * u.s)


# --- Module parameters ------------------------------------------------------------------------


def _two_body_scene(module):
    p = Particles.from_quantities(AU_MSUN, positions=[[0, 0, 0], [1, 0, 0]] * u.au,
                                  velocities=[[0, 0, 0], [0, 30, 0]] * u.km / u.s,
                                  masses=[1, 3e-6] * u.M_sun)  # fmt: skip
    return Scene(p, [module], AU_MSUN)


def test_module_parameters_take_quantities_of_their_type():
    pm = PointMasses(softening=0.01 * u.au, timestep=1 * u.day)
    _two_body_scene(pm)
    assert pm.softening == pytest.approx(0.01)
    assert pm.fixed_timestep == pytest.approx(float(AU_MSUN.to_code(1 * u.day, "time", "dt")))
    assert pm.G == pytest.approx(1.0)
    assert pm.config()["softening"] == 0.01 * u.au  # as given, with its unit
    sg = SelfGravity(softening=1.5e6 * u.km, method="direct")
    _two_body_scene(sg)
    assert sg.softening == pytest.approx((1.5e6 * u.km).to_value(u.au))
    d = Damping(timescale=2 * u.yr)
    _two_body_scene(d)
    assert d.timescale == pytest.approx(float(AU_MSUN.to_code(2 * u.yr, "time", "tau")))
    hydro = Hydrodynamics(IdealGas(5 / 3), h_max=0.5 * u.au)
    hydro.bind(AU_MSUN)
    assert hydro.h_max == pytest.approx(0.5)


@pytest.mark.parametrize(
    "make, message, error",
    [
        (lambda: PointMasses(softening=0.01), "softening: a plain number", u.UnitTypeError),
        (lambda: SelfGravity(softening=0.2), "code unit of length here is", u.UnitTypeError),
        (lambda: Damping(timescale=3.0), "timescale", u.UnitTypeError),
        (lambda: PointMasses(softening=1 * u.s), "softening", u.UnitConversionError),
        (lambda: PointMasses(softening=-1 * u.au), "softening: must be >= 0", ValueError),
        (lambda: SelfGravity(opening_angle="0.5"), "opening_angle", TypeError),
        (lambda: SelfGravity(softening=float("nan") * u.au), "finite", ValueError),
        (lambda: Damping(timescale=0 * u.s), "timescale: must be > 0", ValueError),
    ],
)
def test_bad_module_parameters_are_refused_naming_them(make, message, error):
    with pytest.raises(error, match=message):
        _two_body_scene(make())


def test_a_plain_zero_means_zero_in_any_unit_system():
    pm = PointMasses(softening=0)
    _two_body_scene(pm)
    assert pm.softening == 0.0


def test_every_module_declares_its_parameters_once():
    """The registry serves YAML, CLI and checkpoints; each declared parameter has a doc
    and every constructor argument is declared (and nothing else)."""
    import inspect

    assert {"hydro", "self_gravity", "point_masses", "damping", "viscosity",
            "heat_conduction"} <= set(MODULES)  # fmt: skip
    for name, cls in MODULES.items():
        declared = [p.name for p in cls.PARAMETERS]
        args = [a for a in inspect.signature(cls.__init__).parameters if a != "self"]
        assert declared == args, name
        assert all(p.doc for p in cls.PARAMETERS), name


# --- The contract -------------------------------------------------------------------------


def test_requirements_must_be_provided_by_an_earlier_module():
    scene = scenes.shear_wave(16, rows=12, parallel=False)
    with pytest.raises(ValueError, match=r"viscosity requires \['neighbour_lists'"):
        Scene(scene.particles, [Viscosity(0.1), scene.physics[0]], scene.units, box=scene.box)
    # Softening at h needs smoothing lengths from an earlier module.
    p = Particles(np.random.default_rng(0).random((20, 3)), np.zeros((20, 3)), masses=1.0)
    with pytest.raises(ValueError, match="self_gravity requires"):
        Scene(p, [SelfGravity(softening="smoothing_length")], UnitSystem.dimensionless())


class _Tracer(PhysicsModule):
    """A module that declares one output field (a passive tracer)."""

    name = "test_tracer"
    fields = (Field("tracer", "TracerValues", "length", "A passive length-valued tracer"),)
    PARAMETERS = (Parameter("scale", "length", 1.0, "tracer scale"),)

    def __init__(self, scale=1.0):
        self._set_parameters(scale=scale)

    def setup(self, particles, ctx):
        self._values = np.full(particles.n, self.scale)

    def compute(self, particles, derivs, ctx):
        pass

    def output_fields(self, particles):
        return {"tracer": self._values}


def test_a_new_modules_fields_reach_snapshots_without_editing_io(tmp_path):
    import swiftsimio

    from sphastro.io import read_snapshot

    assert known_fields()["tracer"].swift_name == "TracerValues"
    base = scenes.shock_tube(n_particles=100, t_end=0.004)
    scene = Scene(base.particles, [base.physics[0], _Tracer(2.5)], base.units, box=base.box,
                  t_end=base.t_end)  # fmt: skip
    snaps = Snapshots(tmp_path, count=1)
    Simulation(scene, progress=False).run(outputs=[snaps])
    with h5py.File(snaps.files[0]) as f:
        assert np.all(f["PartType0/TracerValues"][()] == 2.5)
        assert "PartType0/Densities" in f
    assert np.all(read_snapshot(snaps.files[0]).table["tracer"] == 2.5)
    data = swiftsimio.load(str(snaps.files[0]))
    assert np.all(data.gas.densities > 0)


# --- Outputs ------------------------------------------------------------------------------


def test_the_loop_lands_exactly_on_every_output_time(tmp_path):
    scene = scenes.kepler(total_mass=1 * u.M_sun, semi_major_axis=1 * u.au)
    diag = Diagnostics(tmp_path / "d.ecsv", every=0.1 * u.yr)
    seen = Monitor(lambda s: s.time, times=[0.05, 0.33] * u.yr)
    sim = Simulation(scene, progress=False).run(0.5 * u.yr, outputs=[diag, seen])
    t = QTable.read(tmp_path / "d.ecsv")["time"].to_value(u.yr)
    assert t == pytest.approx(np.arange(6) * 0.1, abs=1e-12)
    assert [v.to_value(u.yr) for v in seen.values] == pytest.approx([0.05, 0.33], abs=1e-12)
    assert sim.time.to_value(u.yr) == pytest.approx(0.5, abs=1e-12)


def test_diagnostics_metadata_are_quantities_with_provenance(tmp_path):
    import sphastro

    scene = scenes.kepler(total_mass=1 * u.M_sun, semi_major_axis=1 * u.au)
    diag = Diagnostics(tmp_path / "d.ecsv", count=3)
    Simulation(scene, progress=False).run(0.1 * u.yr, outputs=[diag])
    t = QTable.read(tmp_path / "d.ecsv")
    run = t.meta["run"]
    assert run["version"] == sphastro.__version__ and run["date"].startswith("20")
    assert run["time"].unit.physical_type == "time"
    assert run["wall_time"].unit == u.s
    assert run["scene_parameters"]["semi_major_axis"] == 1 * u.au
    assert run["module_parameters"]["point_masses"]["eta"] == 0.01
    assert t["total_energy"].unit == u.J
    assert "energy_relative_change" in t.meta


def test_snapshots_never_mix_two_runs(tmp_path):
    scene = scenes.shock_tube(n_particles=100, t_end=0.004)
    Simulation(scene, progress=False).run(outputs=[Snapshots(tmp_path, count=4)])
    assert len(list(tmp_path.glob("snapshot_*.hdf5"))) == 4
    again = scenes.shock_tube(n_particles=100, t_end=0.004)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        Simulation(again, progress=False).run(outputs=[Snapshots(tmp_path, count=2)])
    Simulation(again, progress=False).run(outputs=[Snapshots(tmp_path, count=2, overwrite=True)])
    assert sorted(p.name for p in tmp_path.glob("snapshot_*.hdf5")) == [
        "snapshot_0000.hdf5", "snapshot_0001.hdf5"]  # fmt: skip


def test_bad_output_schedules_are_refused_before_any_work(tmp_path):
    scene = scenes.kepler(total_mass=1 * u.M_sun, semi_major_axis=1 * u.au)
    with pytest.raises(ValueError, match="every: must be > 0"):
        Snapshots(tmp_path, every=0 * u.h)
    with pytest.raises(u.UnitConversionError, match="every"):
        Snapshots(tmp_path, every=1 * u.kg)
    sim = Simulation(scene, progress=False)
    with pytest.raises(ValueError, match="output times in this run"):
        sim.run(1 * u.yr, outputs=[Snapshots(tmp_path / "s", every=1e-20 * u.h)])
    assert sim.steps == 0 and not (tmp_path / "s").exists()
    with pytest.raises(TypeError, match="outputs"):
        sim.run(1 * u.yr, outputs=["snapshots"])
    with pytest.raises(ValueError, match="extent"):
        DensityMaps(extent=-1 * u.au)
    with pytest.raises(TypeError, match="every_wall"):
        Checkpoints(tmp_path / "c.hdf5", every_wall=10)


def test_a_monitor_can_stop_the_run():
    scene = scenes.kepler(total_mass=1 * u.M_sun, semi_major_axis=1 * u.au)

    def stop_at_second(sim):
        if len(mon.values) == 1:
            sim.stop("enough")
        return sim.steps

    mon = Monitor(stop_at_second, every=0.1 * u.yr)
    sim = Simulation(scene, progress=False).run(1 * u.yr, outputs=[mon])
    assert sim.stop_reason == "enough" and len(mon.values) == 2
    assert sim.time.to_value(u.yr) == pytest.approx(0.1)


def test_off_a_terminal_progress_is_logged_every_tenth(caplog):
    scene = scenes.shock_tube(n_particles=100, t_end=0.01)
    with caplog.at_level(logging.INFO, logger="sphastro"):
        Simulation(scene, progress=False).run()
    lines = [r.getMessage() for r in caplog.records if "ETA" in r.getMessage()]
    assert 9 <= len(lines) <= 11
    assert "(100%)" in lines[-1]
