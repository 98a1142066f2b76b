"""Bad input, one test per row of docs/bad_input.rst: each gets a clear error naming the
problem, before any work, and no earlier output is lost."""

import os
import platform
import re
import sys

import astropy.units as u
import numpy as np
import pytest

from sphastro import Hydrodynamics, IdealGas, Particles, Scene, Simulation, UnitSystem, scenes
from sphastro.cli import main
from sphastro.io import read_snapshot

# Rows that other test files already cover (see docs/bad_input.rst):
#   unknown physics name, malformed YAML, bad units in a scene file -> test_scene_files.py
#   corrupt/missing checkpoint -> test_checkpoint.py; bad CLI options -> test_cli.py
#   missing/corrupt snapshot in detail -> test_snapshots.py


def gas(x, **kw) -> Scene:
    x = np.asarray(x, dtype=float).reshape(len(x), -1)
    p = Particles(x, np.zeros_like(x), kw.pop("masses", 1.0), internal_energy=1.0)
    return Scene(p, [Hydrodynamics(IdealGas(1.4))], UnitSystem.dimensionless(), t_end=0.01)


def test_wrong_units():
    with pytest.raises(u.UnitConversionError, match="radius: expected a length"):
        scenes.planet(radius=1 * u.kg, n_particles=200)
    with pytest.raises(u.UnitTypeError, match="expected an astropy Quantity of length"):
        UnitSystem(1 * u.m, 1 * u.kg).to_code(3.0, "length", "radius")


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_or_inf(bad):
    with pytest.raises(ValueError, match="positions: 1 value.s. are NaN or infinite"):
        Particles([[0.0], [bad]], [[0.0], [0.0]], 1.0)


def test_negative_mass():
    with pytest.raises(ValueError, match="masses: 1 value.s. are zero or negative"):
        Particles([[0.0], [1.0]], [[0.0], [0.0]], [1.0, -1.0])


def test_zero_or_one_particle():
    with pytest.raises(ValueError, match="positions: zero particles"):
        Particles(np.zeros((0, 3)), np.zeros((0, 3)), 1.0)
    with pytest.raises(ValueError, match="hydrodynamics needs at least two particles"):
        Simulation(gas([[0.0]]))


def test_overlapping_particles():
    x = np.linspace(0.0, 1.0, 50)
    x[11] = x[10]
    with pytest.raises(ValueError, match="positions: 2 particles share a position"):
        Simulation(gas(x[:, None], masses=0.02))


def test_unknown_kernel():
    with pytest.raises(ValueError, match="kernel: unknown 'gauss'; choose one of"):
        Hydrodynamics(IdealGas(1.4), kernel="gauss")


def test_unknown_physics_name(tmp_path):
    path = tmp_path / "s.yml"
    path.write_text("initial_conditions: {builder: shock_tube}\nphysics: {gravity: {}}\n")
    with pytest.raises(SystemExit, match="physics.gravity: unknown physics module"):
        main(["run", str(path)])


def test_malformed_yaml(tmp_path):
    path = tmp_path / "s.yml"
    path.write_text("physics: {hydro: [\n")
    with pytest.raises(SystemExit, match="malformed YAML"):
        main(["run", str(path)])


def test_missing_or_corrupt_snapshot(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such snapshot"):
        read_snapshot(tmp_path / "none.hdf5")
    bad = tmp_path / "bad.hdf5"
    bad.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    with pytest.raises(ValueError, match="not an HDF5 file|corrupt"):
        read_snapshot(bad)
    with pytest.raises(SystemExit, match="--target"):
        main(["collide", "--target", str(bad), "--output", str(tmp_path / "out")])


@pytest.mark.skipif(os.name != "posix", reason="uses a file where a directory should be")
def test_output_directory_that_cannot_be_written(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(SystemExit, match="--output .*: cannot write there"):
        main(["sod", "--n-particles", "100", "--output", str(blocker / "sub")])


def test_existing_output_without_overwrite(tmp_path):
    out = tmp_path / "sod"
    argv = ["sod", "--n-particles", "100", "--t-end", "0.01", "--no-plot", "--output", str(out)]
    assert main(argv) == 0
    before = (out / "sod.ecsv").read_bytes()
    with pytest.raises(SystemExit, match="sod.ecsv exist.s.; pass --overwrite"):
        main(argv)
    assert (out / "sod.ecsv").read_bytes() == before
    assert main([*argv, "--overwrite"]) == 0


@pytest.mark.parametrize(
    "x, m, eps, cause",
    [
        ([[0, 0, 0], [0, 0, 0], [1, 0, 0]] * u.au, [1, 1, 1] * u.M_sun, 0 * u.au,
         "same position with zero softening"),
        ([[0, 0, 0], [1e-200, 0, 0]] * u.au, [1, 1] * u.M_sun, 0 * u.au, "underflows"),
        ([[0, 0, 0], [1e-150, 0, 0]] * u.m, [1e150, 1e150] * u.kg, 0 * u.m, "overflows"),
    ],
)  # fmt: skip
def test_gravity_never_returns_nan_silently(x, m, eps, cause):
    """Coincident particles without softening, separations that underflow and results
    that overflow float64 raise, naming the cause (they returned NaN/inf)."""
    from sphastro import gravity

    with pytest.raises(FloatingPointError, match=cause):
        gravity.accelerations(x, m, softening=eps, method="direct")


def test_gravity_opening_angle_must_be_a_number():
    from sphastro import gravity

    with pytest.raises(TypeError, match="opening_angle: expected a number"):
        gravity.accelerations([[0, 0, 0], [1, 0, 0]] * u.m, [1, 1] * u.kg,
                              softening=0 * u.m, opening_angle="0.5")  # fmt: skip


def test_particle_ids_are_unique_integers():
    with pytest.raises(ValueError, match=r"ids: 1 id\(s\) appear more than once \(e.g. 7\)"):
        Particles(np.eye(3), np.zeros((3, 3)), masses=1.0, ids=[7, 7, 8])
    with pytest.raises(TypeError, match="ids: expected integers"):
        Particles(np.eye(3), np.zeros((3, 3)), masses=1.0, ids=[0.5, 1.5, 2.5])


def test_a_collapsing_time_step_stops_the_run_naming_the_particle():
    """A pressure jump of 10^12 with artificial viscosity and conductivity off: the
    particles at the contact collapse (h shrinks a thousandfold) and the step with them.
    Without the floor the run went on for 10^5 steps without advancing; now it stops
    (measured: after 39 steps, at t = 5.8e-6 of 0.2) naming the particle and criterion."""
    from sphastro import ArtificialViscosity

    off = ArtificialViscosity(alpha_max=0, alpha_min=0, conductivity=0, switch="none")
    scene = scenes.shock_tube(n_particles=400, left=(1, 0, 1e6), right=(1, 0, 1e-6),
                              viscosity=off)  # fmt: skip
    sim = Simulation(scene, progress=False)
    with pytest.raises(RuntimeError, match=r"time step collapsed .* particle id \d+ is "
                       r"limited by the hydro criterion"):  # fmt: skip
        sim.run()
    assert sim.steps < 200


# -- memory and size estimated up front --------------------------------------------------
def test_memory_estimate_refuses_a_run_that_cannot_fit():
    """10^10 particles (or a huge shock-tube t_end, whose periodic domain grows with it)
    are refused before anything is allocated, with the estimate and what is available
    (without the check: numpy's "Unable to allocate 10.8 TiB", or the kernel's OOM
    killer after minutes of swapping)."""
    from sphastro.budget import check_memory

    with pytest.raises(MemoryError, match=r"n_particles and t_end .*particles would need "
                       r"about .* TB of memory .* is available; use fewer particles or a "
                       r"shorter t_end"):  # fmt: skip
        scenes.shock_tube(n_particles=10**10)
    with pytest.raises(MemoryError, match=r"5\.92e\+303 particles"):
        scenes.shock_tube(t_end=1e300)
    with pytest.raises(MemoryError, match="n_particles: 10,000,000,000 particles"):
        scenes.planet(n_particles=10**10)
    with pytest.raises(MemoryError, match=r"layers, cross_section and t_end"):
        scenes.shock_tube_3d(t_end=1e6)
    # The bound itself: 10^5 3D particles fit in 1 GB, 10^6 do not (1.07 kB each).
    check_memory(100_000, "hydro_3d", "n", available=1e9)
    with pytest.raises(MemoryError, match="n: 1,000,000 particles would need about 1.32 GB"):
        check_memory(1_000_000, "hydro_3d", "n", available=1e9)


def test_memory_figures_cover_the_measured_cost():
    """The budget's bytes per particle are the slopes measured by benchmarks/memory.py
    (docs/data/bench_memory.ecsv) and, in 3D, benchmarks/scaling.py's collision
    (docs/data/bench_scaling.ecsv) with a margin: never below them (a run the estimate
    lets through must fit), and within 2x (so it refuses nothing that would fit)."""
    from astropy.table import Table

    from sphastro.budget import BYTES_PER_PARTICLE

    data_dir = os.path.join(os.path.dirname(__file__), "..", "docs", "data")
    data = Table.read(os.path.join(data_dir, "bench_memory.ecsv"))
    measured = {row["case"]: row["bytes_per_particle"] for row in data}
    # The collision's slope between the sizes of benchmarks/scaling.py (3D as well).
    scaling = Table.read(os.path.join(data_dir, "bench_scaling.ecsv"))
    slopes = np.asarray(scaling["bytes_per_particle_slope"])
    measured["planet"] = max(measured["planet"], float(np.nanmax(slopes)))
    for kind, case in (("hydro_1d", "sod"), ("hydro_3d", "planet")):
        assert measured[case] <= BYTES_PER_PARTICLE[kind] <= 2 * measured[case], kind


_FREED = r"""
import numpy as np
from sphastro.budget import MMAP_THRESHOLD, return_freed_memory

def resident():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024

assert return_freed_memory()
assert MMAP_THRESHOLD < 8 << 20
big = np.ones(2 << 20)  # 16 MB, touched
del big
for _ in range(3):
    before = resident()
    a = np.ones(1 << 20)  # 8 MB, touched
    held = resident()
    del a
    after = resident()
    assert held - before > 7 << 20, (before, held)  # (its pages were touched)
    # Half a megabyte of slack for what else the interpreter allocates between the
    # readings; the array's 8 MB must go.
    assert after - before < 1 << 19, (before, held, after)
"""


@pytest.mark.skipif(
    not (sys.platform.startswith("linux") and platform.libc_ver()[0] == "glibc"),
    reason="return_freed_memory sets glibc's malloc only",
)
def test_freed_arrays_go_back_to_the_system():
    """After :func:`sphastro.budget.return_freed_memory` (which every Simulation calls),
    an 8 MB array freed after a 16 MB one leaves no resident memory behind. Under
    glibc's default the 16 MB array's release raises the mmap threshold past 8 MB, so the
    second comes from the heap and stays resident when freed (the creep of a long run's
    memory). In a fresh interpreter: malloc serves any request from free heap chunks
    first, whatever the threshold, and a test process has such chunks from its history.
    """
    import subprocess

    out = subprocess.run([sys.executable, "-c", _FREED], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    # A malloc setting of the user's own is left alone.
    for env in (
        {"MALLOC_MMAP_THRESHOLD_": "65536"},
        {"GLIBC_TUNABLES": "glibc.malloc.trim_threshold=0"},
    ):
        check = "from sphastro.budget import return_freed_memory as r; assert r() is False"
        out = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True,
                             env={**os.environ, **env})  # fmt: skip
        assert out.returncode == 0, (env, out.stderr[-2000:])


@pytest.mark.parametrize(
    "argv",
    [
        ["sod", "--n-particles", "1e10"],
        ["sod", "--t-end", "1e300"],
        ["planet", "--n-particles", "1e10"],
        ["collide", "--n-particles", "1e10"],
    ],
)
def test_cli_refuses_what_cannot_fit_before_any_work(tmp_path, argv, capsys):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--output", str(out)])
    assert exc.value.code == 2
    assert "particles would need about" in capsys.readouterr().err
    assert not out.exists()


def test_yaml_snapshot_interval_too_small(tmp_path):
    path = tmp_path / "s.yml"
    path.write_text("initial_conditions: {builder: shock_tube, n_particles: 100}\n"
                    "output: {snapshot_every: 1e-300}\n")  # fmt: skip
    with pytest.raises(SystemExit, match=r"output.snapshot_every: 2e\+299 snapshots \(more "
                       r"than 100000\)"):  # fmt: skip
        main(["run", str(path), "--output", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("gamma", "abc", "initial_conditions.gamma: expected a number, got 'abc'"),
        ("n_particles", "lots", "initial_conditions.n_particles: expected an integer"),
    ],
)
def test_yaml_bad_values_name_the_key(tmp_path, key, value, message):
    path = tmp_path / "s.yml"
    path.write_text(f"initial_conditions: {{builder: shock_tube, {key}: {value}}}\n")
    with pytest.raises(SystemExit, match=message):
        main(["run", str(path), "--output", str(tmp_path / "out")])
    assert not (tmp_path / "out").exists()


# -- builders check their Python arguments by the declarations, first ---------------------
@pytest.mark.parametrize(
    "build, error, message",
    [
        (lambda: scenes.shock_tube(t_end=0.2 * u.s), u.UnitConversionError,
         "shock_tube: t_end: expected a plain number .*got the Quantity 0.2 s"),
        (lambda: scenes.planet(mass=[1, 2] * u.M_jup), ValueError,
         r"planet: mass: expected one value, got shape \(2,\)"),
        (lambda: scenes.kepler(timestep=1 * u.m), u.UnitConversionError,
         "kepler: timestep: expected a time Quantity"),
        (lambda: scenes.planet(n_particles=200, damping_time=-1), ValueError,
         "planet: damping_time: must be > 0"),
    ],
)  # fmt: skip
def test_builders_name_a_bad_argument(build, error, message):
    with pytest.raises(error, match=message):
        build()


def test_an_empty_half_of_the_tube_is_refused_and_an_unresolved_one_has_no_l1():
    """A density ratio of 10^12 gives the right state 10^-9 equal-mass particles: it is
    not there at all (the run failed in the h solve). A ratio of 300 at N = 1000 gives it
    3, fewer than one kernel holds: the run is valid but the L1 errors over the tube are
    not (volume-weighted, they hid pressures 4x off in the near-vacuum): NaN, with why."""
    from sphastro.scenes import results_table

    with pytest.raises(ValueError, match=r"right: the right state \(density 1e-12\) gets "
                       r"1e-09 particles .*raise n_particles to at least 1e\+12"):  # fmt: skip
        scenes.shock_tube(right=(1e-12, 0, 1e-12))
    sim = Simulation(scenes.shock_tube(right=(0.003, 0, 0.003), t_end=0.02), progress=False)
    sim.run()
    meta = results_table(sim).meta
    assert np.isnan(meta["L1_density"]) and np.isnan(meta["L1_pressure"])
    assert "the right state is sampled by 3 particles" in meta["L1_undefined"]
    sod = Simulation(scenes.shock_tube(n_particles=200, t_end=0.02), progress=False)
    sod.run()
    assert results_table(sod).meta["L1_undefined"] == ""


# -- collide: every option checked before the planets are relaxed ------------------------
@pytest.mark.parametrize(
    "option, message",
    [
        (["--separation", "0.5 R_jup"], "separation: the planets overlap"),
        (["--impact-parameter", "5 R_jup"], r"impact_parameter: must lie in \[0, R_t \+ R_i\]"),
        (["--mass-ratio", "0.0001"], "give the impactor 2, fewer than 100"),
        (["--velocity", "0 km/s"], "--velocity: must be > 0"),
        (["--opening-angle", "0"], "--opening-angle: must be > 0"),
        (["--t-end", "nan h"], "--t-end: must be finite"),
        (["--snapshot-every", "0 h"], "--snapshot-every: must be > 0"),
        (["--snapshot-every", "1e-20 h"], r"--snapshot-every: 2e\+21 snapshots to --t-end"),
    ],
)
def test_collide_checks_every_option_before_relaxing(tmp_path, monkeypatch, capsys, option,
                                                     message):  # fmt: skip
    import sphastro.cli.collide as collide

    def relax(*args, **kwargs):
        raise AssertionError("the planets were relaxed before the options were checked")

    monkeypatch.setattr(collide, "build_planet", relax)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["collide", *option, "--output", str(out)])
    assert exc.value.code == 2
    assert re.search(message, capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize("damage", ["string_masses", "duplicate_positions"])
def test_collide_target_with_bad_data(tmp_path, tiny_planet, damage):
    import h5py

    path = tmp_path / "planet.hdf5"
    tiny_planet.write(path)
    with h5py.File(path, "r+") as f:
        if damage == "string_masses":
            n = f["PartType0/Masses"].shape[0]
            del f["PartType0/Masses"]
            f["PartType0/Masses"] = np.array([b"abc"] * n)
            message = "dataset PartType0/Masses holds |S3 values, not numbers"
        else:
            f["PartType0/Coordinates"][5] = f["PartType0/Coordinates"][6]
            message = "positions: 2 particles share a position"
    out = tmp_path / "out"
    with pytest.raises(SystemExit, match=re.escape(f"--target {path}: ") + ".*" +
                       re.escape(message)):  # fmt: skip
        main(["collide", "--target", str(path), "--output", str(out)])
    assert not out.exists()


def test_a_checkpoint_missing_any_part_is_a_clear_error(tmp_path):
    """Every group, dataset and attribute of a checkpoint removed in turn: the resume
    either works (an optional part) or raises ValueError naming the file, never a bare
    KeyError or a traceback from deep inside."""
    import shutil

    import h5py

    from sphastro.outputs import Checkpoints, Diagnostics

    good = tmp_path / "good.hdf5"
    sim = Simulation(scenes.shock_tube(n_particles=100, t_end=0.02), progress=False)
    sim.run(outputs=[Diagnostics(tmp_path / "d.ecsv", count=4),
                     Checkpoints(good, every_steps=10)], max_steps=25)  # fmt: skip
    parts = []
    with h5py.File(good, "r") as f:
        f.visit(lambda name: parts.append((name, None)))
        f.visititems(lambda name, obj: parts.extend((name, a) for a in obj.attrs))
        parts.extend(("", a) for a in f.attrs)
    assert len(parts) > 50
    for k, (name, attr) in enumerate(parts):
        broken = tmp_path / f"broken{k}.hdf5"
        shutil.copy(good, broken)
        with h5py.File(broken, "a") as f:
            if attr is None:
                if name not in f:  # inside a group removed already? (visit lists both)
                    continue
                del f[name]
            else:
                del (f[name] if name else f).attrs[attr]
        try:
            Simulation.resume(broken)
        except ValueError as exc:
            assert str(broken) in str(exc), (name, attr, exc)
        broken.unlink()


# -- physics edge cases that raised ZeroDivisionError or misreported --------------------
def test_point_masses_at_one_position_without_softening():
    from sphastro import PointMasses

    us = UnitSystem(1 * u.au, 1 * u.M_sun)
    p = Particles.from_quantities(us, positions=[[1, 0, 0], [0, 0, 0], [0, 0, 0]] * u.au,
                                  velocities=np.zeros((3, 3)) * u.km / u.s,
                                  masses=[1, 1, 1] * u.M_sun)  # fmt: skip
    scene = Scene(p, [PointMasses(softening=0 * u.au)], us, t_end=1 * u.yr)
    with pytest.raises(FloatingPointError, match=r"point_masses: non-finite acceleration "
                       r".*particle ids \[1, 2\] sit at the same position with zero "
                       r"softening"):  # fmt: skip
        Simulation(scene, progress=False)


def test_two_hydro_particles_far_apart():
    """In 1D two particles 10^6 apart see each other and run; in 3D no h can hold the
    ~58 neighbours a kernel wants: named (it was a ZeroDivisionError), and with h capped
    the run goes on."""
    one_d = Particles([[0.0], [1e6]], [[0.0], [0.0]], 1.0, internal_energy=1.0)
    sim = Simulation(Scene(one_d, [Hydrodynamics(IdealGas(1.4))], UnitSystem.dimensionless(),
                           t_end=0.01), progress=False)  # fmt: skip
    sim.run()
    assert sim.time == 0.01
    x = np.array([[0.0, 0, 0], [1e6, 0, 0]])

    def three_d(**kw):
        p = Particles(x, np.zeros((2, 3)), 1.0, internal_energy=1.0)
        return Scene(p, [Hydrodynamics(IdealGas(1.4), **kw)], UnitSystem.dimensionless(),
                     t_end=0.01)  # fmt: skip

    with pytest.raises(ValueError, match=r"particles: 2 are too few for SPH in 3D: no "
                       r"smoothing length .* \(a kernel holds about 58 at eta = 1.2\); use "
                       r"at least 6, or cap h"):  # fmt: skip
        Simulation(three_d(), progress=False)
    capped = Simulation(three_d(h_max=1e7), progress=False)
    capped.run()
    assert np.all(capped.particles.smoothing_length == 1e7)


def test_one_self_gravitating_particle_moves_freely():
    """Nothing limits its step (no force, no sound speed): it moves in a straight line
    to the end time (this read "time step is inf ... the run is unstable")."""
    from sphastro import SelfGravity

    us = UnitSystem(1 * u.au, 1 * u.M_sun)
    p = Particles.from_quantities(us, positions=[[0, 0, 0]] * u.au,
                                  velocities=[[1, 0, 0]] * u.au / u.yr,
                                  masses=[1] * u.M_sun)  # fmt: skip
    sim = Simulation(Scene(p, [SelfGravity(softening=0.1 * u.au)], us, t_end=2 * u.yr),
                     progress=False)  # fmt: skip
    sim.run()
    assert sim.steps == 1
    x = us.from_code(sim.particles.positions, "length")
    assert np.allclose(x.to_value(u.au), [[2, 0, 0]], rtol=1e-12)


# -- resume cleans what a kill mid-write left ---------------------------------------------
def test_resume_removes_temporaries_of_interrupted_writes(tmp_path):
    from sphastro.outputs import Checkpoints, Snapshots

    ckpt = tmp_path / "checkpoint.hdf5"
    snaps = tmp_path / "snaps"
    sim = Simulation(scenes.shock_tube(n_particles=100, t_end=0.02), progress=False)
    sim.run(outputs=[Snapshots(snaps, count=3), Checkpoints(ckpt, every_steps=5)],
            max_steps=12)  # fmt: skip
    # What atomic_path leaves when the process is killed mid-write, and a user's file.
    stale = [snaps / ".snapshot_0002.hdf5.sphastro-abcd1234.tmp",
             tmp_path / ".checkpoint.hdf5.sphastro-zz9_x0y1.tmp"]  # fmt: skip
    for path in stale:
        path.write_bytes(b"half a file")
    mine = snaps / ".notes.tmp"
    mine.write_text("not sphastro's")
    resumed = Simulation.resume(ckpt)
    assert not any(path.exists() for path in stale)
    assert mine.exists()
    resumed.run()  # to the interrupted run's own target: its 12 steps
    assert resumed.steps == 12
    assert sorted(p.name for p in snaps.iterdir()) == [".notes.tmp", *(f"snapshot_{k:04d}.hdf5"
                                                                  for k in range(2))]  # fmt: skip


# -- diagnostics that are undefined say so ----------------------------------------------
def test_contact_time_matches_rebound_and_fast_contact_leaves_the_orbit_check_undefined(
    tiny_planet,
):
    """The two-body orbit reaches R_t + R_i at the analytic contact time (rebound, IAS15,
    within 1e-6 of it on either side); a collision whose contact comes before the first
    diagnostics row has no pre-contact rows, and the orbit check is None (it reported a
    51% "error" from post-contact rows labelled pre-contact)."""
    from sphastro.runs import contact_time, reference_orbit, run_collision
    from sphastro.scenes import collision

    scene = collision(tiny_planet, tiny_planet, velocity=2.0, separation=1.2,
                      impact_parameter=0.3)  # fmt: skip
    r_c = scene.units.to_code(scene.parameters["contact_distance"], "length", "")
    t_c = contact_time(scene)
    before, after = reference_orbit(scene, np.array([t_c * (1 - 1e-6), t_c * (1 + 1e-6)]))
    assert before > r_c and np.isnan(after)
    from sphastro.reference.rebound_gravity import simulation

    par, units = scene.parameters, scene.units
    x_rel = units.to_code(par["initial_relative_position"], "length", "")
    v_rel = units.to_code(par["initial_relative_velocity"], "velocity", "")
    mt = float(units.to_code(par["mass_target"], "mass", ""))
    mi = float(units.to_code(par["mass_impactor"], "mass", ""))
    f = np.array([-mi / (mt + mi), mt / (mt + mi)])
    rb, _, _ = simulation(f[:, None] * x_rel, np.array([mt, mi]), softening=0.0, G=units.G,
                          velocities=f[:, None] * v_rel)  # fmt: skip
    rb.integrator = "ias15"
    for t, side in ((t_c * (1 - 1e-6), 1), (t_c * (1 + 1e-6), -1)):
        rb.integrate(t, exact_finish_time=1)
        a, b = rb.particles[0], rb.particles[1]
        r = np.sqrt((b.x - a.x) ** 2 + (b.y - a.y) ** 2 + (b.z - a.z) ** 2)
        assert side * (r - r_c) > 0
    t_end = 2 * t_c * scene.units.time
    run = run_collision(scene, t_end=t_end, diagnostics_every=t_end, n_maps=0,
                        progress=False)  # fmt: skip
    meta = run.diagnostics.meta
    assert meta["precontact_rows"] == 1 and meta["max_precontact_separation_error"] is None
