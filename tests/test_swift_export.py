"""The SWIFT export (sphastro.io.export_swift), SWIFT's runs read back (read_swift_run,
sphastro analyse), and, where a SWIFT binary is given in SWIFT_BIN, a real SWIFT run of an
exported collision against sphastro's own run and rebound's orbit."""

import json
import os
import subprocess

import astropy.units as u
import h5py
import numpy as np
import pytest
import yaml

from sphastro import Particles
from sphastro.analysis import analyse_snapshots, find_snapshots
from sphastro.cli import main
from sphastro.io import export_swift, read_swift_run, swift_configuration
from sphastro.io.swift import EXPORT_FILE, KERNEL_GAMMA, SWIFT_THETA_CR_MAX
from sphastro.physics import PointMasses
from sphastro.runs import reference_orbit, run_collision
from sphastro.scenes import collision, shock_tube

SWIFT_BIN = os.environ.get("SWIFT_BIN")


@pytest.fixture
def scene(tiny_planet):
    """A fresh scene per test: a Simulation advances its scene's particles in place."""
    return collision(tiny_planet, tiny_planet, impact_parameter=0.5, t_end=30 * u.min)


def test_initial_conditions_have_swift_names_units_and_the_box_shift(scene, tmp_path):
    e = export_swift(scene, tmp_path, snapshot_every=10 * u.min)
    p = scene.particles
    with h5py.File(e.initial_conditions, "r") as f:
        gas = f["PartType0"]
        assert set(gas) == {"Coordinates", "Velocities", "Masses", "InternalEnergy",
                            "SmoothingLength", "ParticleIDs", "MaterialIDs"}  # fmt: skip
        x = gas["Coordinates"][()]
        box = f["Header"].attrs["BoxSize"]
        # every particle inside SWIFT's [0, L), and the shift is the one recorded
        assert np.all((x >= 0) & (x < box))
        np.testing.assert_allclose(x - e.shift, p.positions, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(gas["ParticleIDs"][()], p.ids + 1)  # SWIFT's ids > 0
        np.testing.assert_array_equal(gas["MaterialIDs"][()], 0)  # ideal gas
        gamma_k = KERNEL_GAMMA["cubic"][1][2]
        np.testing.assert_allclose(gas["SmoothingLength"][()],
                                   p.smoothing_length * 2.0 / gamma_k, rtol=1e-12)  # fmt: skip
        cgs = f["Units"].attrs["Unit length in cgs (U_L)"][0]
        assert cgs == pytest.approx(u.R_jup.to(u.cm), rel=1e-12)
    meta = json.loads((tmp_path / EXPORT_FILE).read_text())
    assert meta["parameters"]["n_target"] == p.n // 2
    assert meta["id_offset"] == 1


def test_swiftsimio_reads_the_initial_conditions_with_units(scene, tmp_path):
    swiftsimio = pytest.importorskip("swiftsimio")
    e = export_swift(scene, tmp_path)
    data = swiftsimio.load(str(e.initial_conditions))
    x = data.gas.coordinates.to_physical().to_value("cm")
    expected = (scene.particles.positions + e.shift) * u.R_jup.to(u.cm)
    # swiftsimio rounds the unit to 5 figures in its own base units (see io.snapshots)
    np.testing.assert_allclose(x, expected, rtol=1e-4)
    m = data.gas.masses.to_physical().to_value("g")
    np.testing.assert_allclose(m, scene.particles.masses * u.M_jup.to(u.g), rtol=1e-4)


def test_parameter_file_converts_the_criteria_to_swift_conventions(scene, tmp_path):
    e = export_swift(scene, tmp_path, snapshot_every=10 * u.min)
    par = yaml.safe_load(e.parameter_file.read_text())
    hydro = scene.physics[0]
    gamma_k = KERNEL_GAMMA["cubic"][1][2]
    # same neighbours: eta_S = kappa eta / gamma_K; same step: C_S = C / (2 kappa)
    assert par["SPH"]["resolution_eta"] == pytest.approx(2.0 * hydro.eta_for(3) / gamma_k)
    assert par["SPH"]["CFL_condition"] == pytest.approx(hydro.courant / 4.0)
    assert par["TimeIntegration"]["time_end"] == pytest.approx(scene.code_time(30 * u.min, "t"))
    assert par["Snapshots"]["delta_time"] == pytest.approx(scene.code_time(10 * u.min, "t"))
    assert par["InternalUnitSystem"]["UnitLength_in_cgs"] == pytest.approx(u.R_jup.to(u.cm))
    assert par["EoS"] == {"planetary_use_idg_def": 1}
    # One Plummer-equivalent length for all gas: kappa min(median h, eps_max) / 2.8; the
    # collision's default fixed softening lies below the median h, so it is the cap.
    eps_max = scene.physics[1].max_softening
    assert eps_max < np.median(scene.particles.smoothing_length)
    eps = 2.0 * eps_max / 2.8
    assert par["Gravity"]["max_physical_baryon_softening"] == pytest.approx(eps)
    # SWIFT stops at start-up on theta_cr >= 1: the collision's default largest angle, 1.0
    # (force_accuracy), is written as SWIFT's own 0.5.
    assert scene.physics[1].opening_angle >= 1.0
    assert par["Gravity"]["theta_cr"] == SWIFT_THETA_CR_MAX < 1.0
    assert "--with-adiabatic-index=2" in e.configure
    assert e.command[:3] == ["swift", "--hydro", "--self-gravity"]
    assert "./configure --with-hydro=planetary" in e.configure_file.read_text()


def test_periodic_one_dimensional_scene_starts_at_zero(tmp_path):
    sod = shock_tube(n_particles=200, t_end=0.1)
    e = export_swift(sod, tmp_path)
    with h5py.File(e.initial_conditions, "r") as f:
        x = f["PartType0"]["Coordinates"][()]
        assert f["Header"].attrs["Dimension"][0] == 1
        np.testing.assert_allclose(f["Header"].attrs["BoxSize"][0], sod.box.size[0])
    assert x[:, 0].min() >= 0 and x[:, 0].max() < sod.box.size[0]
    assert np.all(x[:, 1:] == 0)
    assert "--with-hydro-dimension=1" in e.configure
    assert "--with-adiabatic-index=7/5" in e.configure
    par = yaml.safe_load(e.parameter_file.read_text())
    assert par["InitialConditions"]["periodic"] == 1
    assert "Gravity" not in par and e.command[:2] == ["swift", "--hydro"]


def test_scenes_swift_cannot_run_are_refused_before_writing(scene, tiny_planet, tmp_path):
    bad = collision(tiny_planet, tiny_planet, t_end=1 * u.h)
    bad.physics.append(PointMasses())
    with pytest.raises(ValueError, match="point_masses.*no SWIFT counterpart"):
        export_swift(bad, tmp_path / "a")
    with pytest.raises(ValueError, match="gamma in"):
        export_swift(shock_tube(n_particles=100, gamma=1.3, t_end=0.1), tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    export_swift(scene, tmp_path / "c")
    with pytest.raises(FileExistsError, match="overwrite"):
        export_swift(scene, tmp_path / "c")


def test_configuration_names_the_kernel_and_its_width(scene):
    config = swift_configuration(scene)
    assert "--with-kernel=cubic-spline" in config["configure"]
    assert config["kernel_gamma"] == pytest.approx(1.825742)


def test_run_export_swift_writes_a_one_dimensional_export(tmp_path, capsys):
    from pathlib import Path

    scene_file = Path(__file__).parents[1] / "examples" / "scenes" / "sod.yml"
    out = tmp_path / "sod"
    assert main(["run", str(scene_file), "--export-swift", str(out), "-q"]) == 0
    assert "--with-hydro-dimension=1" in (out / "configure.txt").read_text()
    assert "swift --hydro --threads=1" in capsys.readouterr().out
    par = yaml.safe_load((out / f"{json.loads((out / EXPORT_FILE).read_text())['scene']}.yml")
                         .read_text())  # fmt: skip
    assert par["InitialConditions"]["periodic"] == 1


def test_collide_export_swift_writes_the_export_and_runs_nothing(tiny_planet, tmp_path, capsys):
    path = tmp_path / "planet.hdf5"
    tiny_planet.write(path)
    out = tmp_path / "export"
    code = main(["collide", "--target", str(path), "--t-end", "1 h", "--snapshot-every",
                 "20 min", "--export-swift", str(out), "-q"])  # fmt: skip
    assert code == 0
    assert sorted(f.name for f in out.iterdir()) == sorted(
        ["collision.hdf5", "collision.yml", "configure.txt", EXPORT_FILE])  # fmt: skip
    assert "swift --hydro --self-gravity" in capsys.readouterr().out
    assert not (tmp_path / "collision_output").exists()


def _fake_swift_run(export, scene, times):
    """SWIFT's output layout without SWIFT: snapshots written by sphastro's writer at
    the export's shift and id offset, as SWIFT would name and place them (the real run
    is test_real_swift_run_matches_sphastro_and_rebound)."""
    from sphastro.io import write_snapshot
    from sphastro.simulation import Simulation

    (export.directory / "snapshots").mkdir()
    sim = Simulation(scene, progress=False)
    for k, t in enumerate(times):
        sim.run(t)
        q = sim.particles
        fields = {"potential": sim.ctx.provider("potential").output_fields(q)["potential"]}
        h_swift = q.smoothing_length * 2.0 / KERNEL_GAMMA["cubic"][1][2]
        p = Particles(q.positions + export.shift, q.velocities, q.masses, q.internal_energy,
                      h_swift, q.ids + 1)  # fmt: skip
        path = export.directory / "snapshots" / f"{scene.name}_{k:04d}.hdf5"
        write_snapshot(path, p, scene.units, time=sim.t, fields=fields)
        gamma = np.array([KERNEL_GAMMA["cubic"][1][2]], dtype=np.float32)
        with h5py.File(path, "a") as f:  # what SWIFT says of its kernel
            scheme = f.create_group("HydroScheme").attrs
            scheme["Kernel function"] = np.bytes_(b"Cubic spline (M4)")
            scheme["Kernel gamma"] = gamma
    return sim


def test_read_back_undoes_the_shift_and_analyse_writes_the_diagnostics(scene, tmp_path):
    e = export_swift(scene, tmp_path, snapshot_every=10 * u.min)
    given = Particles(
        scene.particles.positions.copy(),
        scene.particles.velocities,
        scene.particles.masses,
        scene.particles.internal_energy,
        scene.particles.smoothing_length.copy(),
        scene.particles.ids.copy(),
    )
    separation = float(scene.parameters["initial_separation"].to_value(u.R_jup))
    _fake_swift_run(e, scene, [0 * u.min, 10 * u.min])
    snaps = read_swift_run(tmp_path)
    assert len(snaps) == 2
    first = snaps[0].to_particles()
    a, b = np.argsort(first.ids), np.argsort(given.ids)
    np.testing.assert_array_equal(first.ids[a], given.ids[b])
    np.testing.assert_allclose(first.positions[a], given.positions[b], rtol=0, atol=1e-12)
    # back in sphastro's convention; SWIFT writes kernel_gamma as float32
    np.testing.assert_allclose(first.smoothing_length[a], given.smoothing_length[b], rtol=1e-6)
    assert main(["analyse", str(tmp_path), "-q"]) == 0
    from astropy.table import QTable

    d = QTable.read(tmp_path / "diagnostics.ecsv")
    assert len(d) == 2 and (tmp_path / "energy.png").is_file() and (tmp_path / "maps.png").is_file()
    assert d["separation"][0].to_value(u.R_jup) == pytest.approx(separation, rel=1e-12)


@pytest.mark.skipif(
    not SWIFT_BIN,
    reason="needs a SWIFT binary in SWIFT_BIN (planetary "
    "hydro and EOS, cubic spline, gamma 2: shared/tools/build-swift)",
)
def test_real_swift_run_matches_sphastro_and_rebound(scene, tmp_path):
    e = export_swift(scene, tmp_path / "swift", snapshot_every=10 * u.min)
    h0 = scene.particles.smoothing_length[np.argsort(scene.particles.ids)]
    subprocess.run([SWIFT_BIN, *e.command[1:]], cwd=e.directory, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=600)  # fmt: skip
    snaps = find_snapshots(e.directory)
    # SWIFT solves for its own h from the ICs' guess; read back in sphastro's convention
    # it is sphastro's h (measured: median ratio 1.000 at t = 0; SWIFT's raw h would be
    # 1.8257 / 2 = 0.91 of it)
    first = snaps[0].to_particles()
    ratio = np.median(first.smoothing_length[np.argsort(first.ids)] / h0)
    assert ratio == pytest.approx(1.0, abs=0.03)
    theirs = analyse_snapshots(snaps, n_maps=0).diagnostics
    run = run_collision(scene, output=tmp_path / "ours", snapshot_every=10 * u.min,
                        progress=False, n_maps=0)  # fmt: skip
    ours = analyse_snapshots(find_snapshots(tmp_path / "ours"), n_maps=0).diagnostics
    assert len(theirs) == len(ours) == 4
    times = scene.units.to_code(ours["time"], "time", "t")
    ref = reference_orbit(scene, np.asarray(times))
    sep = theirs["separation"].to_value(u.R_jup)
    # Before contact (0.89 h) both planets follow the two-body orbit up to tides: SWIFT
    # was measured within 2.2e-5 of rebound at 10-30 min (sphastro within 3.2e-5); 1e-3
    # allows for SWIFT's other softening and force accuracy, and fails for a wrong unit,
    # shift, velocity or id split (a 1% error in the velocities moves it by 3e-3).
    np.testing.assert_allclose(sep, ref, rtol=1e-3)
    # The potential energies differ by the softening (SWIFT: one length for all gas):
    # measured 0.06% at t = 0; 1% fails for a wrong mass or length unit or a lost particle.
    np.testing.assert_allclose(theirs["potential_energy"][0].to_value(u.J),
                               ours["potential_energy"][0].to_value(u.J), rtol=1e-2)  # fmt: skip
    # Measured |dE/E| of SWIFT's run over 30 min, from its snapshots: 4.6e-3 (1200
    # particles; sphastro's 2e-5); 2e-2 fails for a wrong energy unit or read-back.
    assert theirs.meta["energy_relative_change"] < 2e-2
    assert run.simulation.steps > 0


def _material_box(tables: bool):
    """The two-material box (Tillotson iron and granite at 150 GPa), or the same box
    with ANEOS iron and forsterite (ids 401 and 400), its h solved."""
    from sphastro import Simulation
    from sphastro.eos import Materials, Tabulated
    from sphastro.scenes.contact import two_material_box

    eos = None
    if tables:
        pytest.importorskip("woma", reason="the ANEOS tables come with WoMa")
        from sphastro import UnitSystem

        units = UnitSystem(1 * u.m, 1 * u.kg, 1 * u.s)
        eos = Materials([Tabulated("ANEOS_iron", units=units),
                         Tabulated("ANEOS_forsterite", units=units)])  # fmt: skip
    scene, _, _ = two_material_box(eos=eos)
    if tables:
        ids = scene.particles.fields["material_id"]
        ids[:] = np.where(ids == 100, 401, 400)
    Simulation(scene, progress=False)  # solves h, which the ICs need
    return scene


@pytest.mark.parametrize("tables", [False, True])
def test_materials_export_names_each_material_and_its_table(tables, tmp_path):
    scene = _material_box(tables)
    e = export_swift(scene, tmp_path, t_end=2e-5 * u.s, snapshot_every=1e-5 * u.s)
    par = yaml.safe_load((tmp_path / "two_material_box.yml").read_text())
    names = ("ANEOS_iron", "ANEOS_forsterite") if tables else ("Til_iron", "Til_granite")
    for name in names:
        assert par["EoS"][f"planetary_use_{name}"] == 1
        table = par["EoS"].get(f"planetary_{name}_table_file")
        assert (table is not None) == tables
        if tables:
            assert os.path.isfile(table)
    with h5py.File(tmp_path / "two_material_box.hdf5") as f:
        ids = f["PartType0/MaterialIDs"][:]
        pids = f["PartType0/ParticleIDs"][:] - 1  # SWIFT's ids are sphastro's + 1
    p = scene.particles
    by_id = dict(zip(p.ids.tolist(), p.fields["material_id"].tolist(), strict=True))
    np.testing.assert_array_equal(ids, [by_id[i] for i in pids.tolist()])
    assert "--with-equation-of-state=planetary" in e.configure


def test_condensed_matter_needs_units_to_export(tmp_path):
    from sphastro import Box, Scene, UnitSystem
    from sphastro.eos import Tillotson
    from sphastro.physics import Hydrodynamics

    x = np.random.default_rng(0).uniform(0, 1, (200, 3))
    p = Particles(x, np.zeros_like(x), np.ones(200), np.ones(200), np.full(200, 0.2))
    scene = Scene(p, [Hydrodynamics(Tillotson("granite"))], UnitSystem.dimensionless(),
                  box=Box.periodic_box([0, 0, 0], [1, 1, 1]))  # fmt: skip
    with pytest.raises(ValueError, match="dimensionless scene cannot be exported"):
        export_swift(scene, tmp_path / "x", t_end=1.0)
    assert not (tmp_path / "x").exists()


@pytest.mark.skipif(not SWIFT_BIN, reason="needs a SWIFT binary in SWIFT_BIN (planetary "
                    "hydro and EOS: shared/tools/build-swift)")  # fmt: skip
@pytest.mark.parametrize("tables", [False, True])
def test_real_swift_evaluates_the_materials_as_sphastro(tables, tmp_path):
    """SWIFT runs the exported box (Tillotson, or the ANEOS tables from WoMa's files) and
    its snapshots' pressures are sphastro's EOS at SWIFT's own densities and energies:
    measured to 5e-6 (SWIFT's float32), ANEOS and Tillotson alike, at t = 0 and after
    16 steps; bound 1e-4 (a wrong material id, table, unit or interpolation is off by
    far more)."""
    from sphastro.eos import Materials, Tabulated, Tillotson

    scene = _material_box(tables)
    e = export_swift(scene, tmp_path, t_end=2e-5 * u.s, snapshot_every=1e-5 * u.s)
    subprocess.run([SWIFT_BIN, *e.command[1:]], cwd=e.directory, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)  # fmt: skip
    snaps = sorted((tmp_path / "snapshots").glob("two_material_box_*.hdf5"))
    assert len(snaps) >= 3  # t = 0, 1e-5 s, 2e-5 s (and SWIFT's final one)
    members = ([Tabulated("ANEOS_iron"), Tabulated("ANEOS_forsterite")] if tables
               else [Tillotson("iron"), Tillotson("granite")])  # fmt: skip
    eos = Materials(members)
    for path in (snaps[0], snaps[-1]):
        with h5py.File(path) as f:  # the export's units are m, kg, s: SI as stored
            g = f["PartType0"]
            rho, e_, ids = (g[k][:].astype(float) for k in ("Densities", "InternalEnergies",
                                                              "MaterialIDs"))  # fmt: skip
            pressure = g["Pressures"][:].astype(float)
        ours = eos.pressure(rho, e_, ids.astype(np.int64))
        np.testing.assert_allclose(pressure, ours, rtol=1e-4)


def test_an_evolved_density_is_not_exported(tmp_path):
    """SWIFT's planetary scheme sums the density: a scene that evolves it is refused,
    before anything is written."""
    from sphastro.scenes.contact import two_material_box

    scene, _, _ = two_material_box(4, density_estimate="evolved")
    with pytest.raises(ValueError, match="density_estimate='evolved' has no counterpart"):
        export_swift(scene, tmp_path / "x", t_end=1e-5 * u.s)
    assert not (tmp_path / "x").exists()
