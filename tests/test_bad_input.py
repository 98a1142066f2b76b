"""Bad input, one test per row of docs/bad_input.rst: each gets a clear error naming the
problem, before any work, and no earlier output is lost."""

import os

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
