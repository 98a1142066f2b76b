"""HDF5 snapshots in SWIFT's layout: exact round trips, swiftsimio reads them, clear errors."""

import re

import astropy.units as u
import h5py
import numpy as np
import pytest

from sphastro import Box, Particles, UnitSystem
from sphastro.io import snapshots
from sphastro.io.snapshots import read_snapshot, write_snapshot

swiftsimio = pytest.importorskip("swiftsimio")

JUPITER = UnitSystem(1 * u.R_jup, 1 * u.M_jup)
# Code units that swiftsimio represents exactly: it rounds each base unit to 5 significant
# figures in the nearest of its own units (km, kg, yr here are exactly 1 of them).
ROUND = UnitSystem(1 * u.km, 1 * u.kg, 1 * u.yr)

# The core columns and the physical type each carries (what from_code is asked for).
PHYSICAL = {
    "position": "length",
    "velocity": "velocity",
    "mass": "mass",
    "internal_energy": "specific energy",
    "smoothing_length": "length",
    "density": "density",
    "pressure": "pressure",
    "potential": "specific energy",
}


def random_particles(n=64, dim=3, seed=0, **fields):
    """Particles with every core array and the default fields, from random numbers."""
    rng = np.random.default_rng(seed)
    return Particles(
        positions=rng.uniform(-1.0, 2.0, (n, dim)),
        velocities=rng.normal(size=(n, dim)),
        masses=rng.uniform(0.5, 1.5, n),
        internal_energy=rng.uniform(0.1, 2.0, n),
        smoothing_length=rng.uniform(0.05, 0.2, n),
        ids=rng.permutation(n).astype(np.int64) + 1000,
        fields={
            "density": rng.uniform(1.0, 3.0, n),
            "pressure": rng.uniform(0.1, 1.0, n),
            "potential": -rng.uniform(0.5, 1.0, n),
            **fields,
        },
    )


def assert_same_particles(a: Particles, b: Particles):
    """Every array equal bit for bit, with the same dtype."""
    for name in ("positions", "velocities", "masses", "internal_energy", "smoothing_length"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        np.testing.assert_array_equal(x, y, err_msg=name, strict=True)
    np.testing.assert_array_equal(a.ids, b.ids, strict=True)
    assert a.fields.keys() == b.fields.keys()
    for k in a.fields:
        np.testing.assert_array_equal(a.fields[k], b.fields[k], err_msg=k, strict=True)


def test_round_trip_is_bit_for_bit(tmp_path):
    p = random_particles()
    box = Box.periodic_box([-1.0, -1.0, -1.0], [3.0, 3.0, 3.0])
    params = {"Hydro": {"eta": 1.2, "kernel": "cubic"}, "run_name": "round trip", "n": 64}
    path = write_snapshot(tmp_path / "snap.hdf5", p, JUPITER, time=2.5, box=box, parameters=params)

    snap = read_snapshot(path)
    assert_same_particles(snap.to_particles(), p)
    assert snap.dim == 3
    assert snap.time.unit == JUPITER.time and snap.time.value == 2.5
    np.testing.assert_array_equal(snap.box.lo, box.lo)
    np.testing.assert_array_equal(snap.box.size, box.size)
    np.testing.assert_array_equal(snap.box.periodic, box.periodic)
    # SWIFT's Parameters: flat "Section:key" names, string values.
    assert snap.parameters == {
        "Hydro:eta": "1.2",
        "Hydro:kernel": "cubic",
        "run_name": "round trip",
        "n": "64",
    }
    for name in ("length", "mass", "time"):
        assert getattr(snap.units, name) == getattr(JUPITER, name)


def test_columns_carry_the_units_from_code_gives(tmp_path):
    p = random_particles()
    snap = read_snapshot(write_snapshot(tmp_path / "snap.hdf5", p, JUPITER))
    arrays = {
        "position": p.positions,
        "velocity": p.velocities,
        "mass": p.masses,
        "internal_energy": p.internal_energy,
        "smoothing_length": p.smoothing_length,
        **p.fields,
    }
    for name, physical in PHYSICAL.items():
        expected = JUPITER.from_code(arrays[name], physical)
        column = snap.table[name]
        assert isinstance(column, u.Quantity), name
        # The units go through cgs and back (factors of 100 and 1000): equal to rounding.
        assert (1 * column.unit).to_value(expected.unit) == pytest.approx(1.0, rel=1e-15)
        np.testing.assert_array_equal(column.value, expected.value)
    np.testing.assert_array_equal(snap.table["id"], p.ids)


def swift_and_ours(snap_units: UnitSystem, p: Particles, gas):
    """Pairs (swiftsimio array in cgs, our Quantity in cgs) for each core dataset."""
    ours = {
        "coordinates": snap_units.from_code(p.positions, "length"),
        "velocities": snap_units.from_code(p.velocities, "velocity"),
        "masses": snap_units.from_code(p.masses, "mass"),
        "internal_energies": snap_units.from_code(p.internal_energy, "specific energy"),
        "smoothing_lengths": snap_units.from_code(p.smoothing_length, "length"),
        "densities": snap_units.from_code(p.fields["density"], "density"),
        "pressures": snap_units.from_code(p.fields["pressure"], "pressure"),
    }
    for name, q in ours.items():
        yield name, getattr(gas, name).in_cgs().to_value(), q.cgs.value


def test_swiftsimio_reads_exact_physical_values(tmp_path):
    p = random_particles()
    path = write_snapshot(tmp_path / "snap.hdf5", p, ROUND, time=3.0)
    data = swiftsimio.load(str(path))
    for name, theirs, ours in swift_and_ours(ROUND, p, data.gas):
        # Units that swiftsimio holds exactly: only the float products differ.
        np.testing.assert_allclose(theirs, ours, rtol=1e-12, err_msg=name)
    np.testing.assert_array_equal(np.asarray(data.gas.particle_ids), p.ids)
    assert data.metadata.time.to_value("yr") == pytest.approx(3.0, rel=1e-12)
    assert int(data.metadata.dimension) == 3
    assert data.metadata.n_gas == p.n


def test_swiftsimio_reads_jupiter_units(tmp_path):
    p = random_particles()
    data = swiftsimio.load(str(write_snapshot(tmp_path / "snap.hdf5", p, JUPITER)))
    # The stored numbers are ours bit for bit ...
    np.testing.assert_array_equal(data.gas.coordinates.to_value(), p.positions)
    np.testing.assert_array_equal(data.gas.densities.to_value(), p.fields["density"])
    np.testing.assert_array_equal(np.asarray(data.gas.particle_ids), p.ids)
    # ... but swiftsimio rounds the Jupiter units to 5 figures in its own units (1 R_jup
    # -> 11.221 R_earth: 4.1e-5 off), so densities (L^-3) are off by up to 1.3e-4.
    for name, theirs, ours in swift_and_ours(JUPITER, p, data.gas):
        np.testing.assert_allclose(theirs, ours, rtol=2e-4, err_msg=name)


def test_swiftsimio_tools_accept_the_box(tmp_path):
    """swiftsimio combines coordinates with its comoving BoxSize (e.g. in projections):
    the datasets must be marked comoving, as SWIFT's are, or it refuses."""
    from swiftsimio.visualisation.projection import project_gas

    rng = np.random.default_rng(1)
    n = 200
    p = Particles(
        rng.uniform(0, 1, (n, 3)),
        np.zeros((n, 3)),
        np.full(n, 1.0 / n),
        smoothing_length=np.full(n, 0.2),
    )
    path = write_snapshot(
        tmp_path / "snap.hdf5", p, ROUND, box=Box.periodic_box([0, 0, 0], [1, 1, 1])
    )
    data = swiftsimio.load(str(path))
    image = project_gas(data, resolution=16)
    assert np.all(np.isfinite(image.to_value())) and image.to_value().sum() > 0
    assert (data.gas.coordinates / data.metadata.boxsize).to_value().max() < 1


def test_dataset_attributes_follow_swift(tmp_path):
    p = random_particles()
    path = write_snapshot(tmp_path / "snap.hdf5", p, JUPITER)
    with h5py.File(path, "r") as f:
        header = f["Header"].attrs
        assert list(header["NumPart_ThisFile"]) == [p.n, 0, 0, 0, 0, 0, 0]
        assert list(header["NumPart_Total_HighWord"]) == [0] * 7
        assert header["Dimension"][0] == 3 and header["Scale-factor"][0] == 1.0
        assert f["Cosmology"].attrs["Cosmological run"][0] == 0
        assert set(f["Units"].attrs) == set(f["InternalCodeUnits"].attrs)
        assert f["Units"].attrs["Unit length in cgs (U_L)"][0] == pytest.approx(7.1492e9)
        rho = f["PartType0/Densities"].attrs
        assert [rho[f"U_{k} exponent"][0] for k in "MLtIT"] == [1, -3, 0, 0, 0]
        factor = (1 * JUPITER.unit_of("density")).to_value(u.g / u.cm**3)
        cgs = rho["Conversion factor to CGS (not including cosmological corrections)"][0]
        assert cgs == pytest.approx(factor, rel=1e-14)
        assert rho["Expression for physical CGS units"] == b"a^-3  U_M U_L^-3  [ g cm^-3 ]"
        assert f["PartType0/ParticleIDs"].attrs["Expression for physical CGS units"] == b"[ - ] "


def test_one_dimensional_positions_are_padded(tmp_path):
    p = random_particles(n=20, dim=1)
    path = write_snapshot(tmp_path / "snap.hdf5", p, JUPITER)
    with h5py.File(path, "r") as f:
        x = f["PartType0/Coordinates"][()]
        assert x.shape == (20, 3) and f["Header"].attrs["Dimension"][0] == 1
        np.testing.assert_array_equal(x[:, 0], p.positions[:, 0])
        assert not x[:, 1:].any()
        # An open box: BoxSize is the particles' extent, 1 on the axes 1D does not have.
        extent = p.positions.max() - p.positions.min()
        np.testing.assert_array_equal(f["Header"].attrs["BoxSize"], [extent, 1.0, 1.0])
    snap = read_snapshot(path)
    assert snap.dim == 1 and snap.table["position"].shape == (20, 1)
    assert_same_particles(snap.to_particles(), p)
    assert swiftsimio.load(str(path)).gas.coordinates.shape == (20, 3)


def test_dimensionless_units_round_trip(tmp_path):
    p = random_particles(n=10, dim=2)
    units = UnitSystem.dimensionless()
    path = write_snapshot(tmp_path / "snap.hdf5", p, units, time=0.25)
    with h5py.File(path, "r") as f:
        assert all(v[0] == 1.0 for v in f["Units"].attrs.values())
    snap = read_snapshot(path)
    assert snap.units.is_dimensionless and snap.time == 0.25
    assert not isinstance(snap.table["density"], u.Quantity)
    assert_same_particles(snap.to_particles(), p)


def test_default_and_explicit_fields(tmp_path):
    p = random_particles(sound_speed=np.ones(64), v_sig=np.ones(64))
    path = write_snapshot(tmp_path / "default.hdf5", p, JUPITER)
    with h5py.File(path, "r") as f:
        assert {"Densities", "Pressures", "Potentials"} <= set(f["PartType0"])
        assert "SoundSpeeds" not in f["PartType0"]
    path = write_snapshot(
        tmp_path / "explicit.hdf5", p, JUPITER, fields={"sound_speed": p.fields["sound_speed"]}
    )
    assert set(read_snapshot(path).to_particles().fields) == {"sound_speed"}


def test_unknown_field_is_refused_before_writing(tmp_path):
    p = random_particles(entropy=np.ones(64))
    with pytest.raises(ValueError, match="'entropy'"):
        write_snapshot(tmp_path / "snap.hdf5", p, JUPITER, fields={"entropy": np.ones(64)})
    assert list(tmp_path.iterdir()) == []


def test_overwrite_false_protects_an_existing_file(tmp_path):
    path = tmp_path / "snap.hdf5"
    write_snapshot(path, random_particles(seed=1), JUPITER)
    before = path.read_bytes()
    with pytest.raises(FileExistsError, match=re.escape(str(path))):
        write_snapshot(path, random_particles(seed=2), JUPITER, overwrite=False)
    assert path.read_bytes() == before


def test_missing_file_names_the_path(tmp_path):
    path = tmp_path / "nowhere.hdf5"
    with pytest.raises(FileNotFoundError, match=re.escape(str(path))):
        read_snapshot(path)


def test_corrupt_file_gives_a_clear_error(tmp_path):
    path = tmp_path / "garbage.hdf5"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(ValueError, match=re.escape(str(path)) + ".*not an HDF5 file"):
        read_snapshot(path)


def test_truncated_file_gives_a_clear_error(tmp_path):
    path = write_snapshot(tmp_path / "snap.hdf5", random_particles(n=2000), JUPITER)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # an HDF5 signature, half the data
    with pytest.raises(ValueError, match=re.escape(str(path))):
        read_snapshot(path)


@pytest.mark.parametrize(
    "remove, missing", [("PartType0", "group PartType0"), ("PartType0/Masses", "Masses")]
)
def test_incomplete_snapshot_names_what_is_missing(tmp_path, remove, missing):
    path = write_snapshot(tmp_path / "snap.hdf5", random_particles(), JUPITER)
    with h5py.File(path, "a") as f:
        del f[remove]
    with pytest.raises(ValueError, match=re.escape(str(path)) + ".*" + missing):
        read_snapshot(path)


def test_interrupted_write_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "snap.hdf5"
    old = random_particles(seed=1)
    write_snapshot(path, old, JUPITER)
    before = path.read_bytes()

    real = snapshots._write_particles

    def crash_midway(group, columns, factors):
        # Write the first datasets for real, then fail as a full disk or a kill would.
        real(group, dict(list(columns.items())[:2]), factors)
        raise OSError("disk full")

    monkeypatch.setattr(snapshots, "_write_particles", crash_midway)
    with pytest.raises(OSError, match="disk full"):
        write_snapshot(path, random_particles(seed=2), JUPITER)
    assert [q.name for q in tmp_path.iterdir()] == ["snap.hdf5"]  # no temporary left
    assert path.read_bytes() == before
    assert_same_particles(read_snapshot(path).to_particles(), old)
