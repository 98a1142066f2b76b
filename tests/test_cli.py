"""The `sphastro sod` command: outputs, printed errors, and bad input."""

import os
import stat

import numpy as np
import pytest
from astropy.table import QTable

from sphastro.cli import main


def test_sod_command_writes_table_and_plot(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["sod", "--n-particles", "200", "--output", str(out)]) == 0
    printed = capsys.readouterr().out
    for word in ("density", "velocity", "pressure", "wall time"):
        assert word in printed
    table = QTable.read(out / "sod.ecsv")
    assert table.meta["N"] == 200 and table.meta["kernel"] == "cubic"
    assert np.isclose(table.meta["time"], 0.2)
    # The printed L1 error is the one stored in the table.
    assert f"{table.meta['L1_density']:.4e}" in printed
    png = (out / "sod.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    # Files are readable by others like any file the user writes (not mkstemp's 0600).
    assert (out / "sod.ecsv").stat().st_mode & stat.S_IRGRP
    # Nothing half-written is left behind.
    assert sorted(p.name for p in out.iterdir()) == ["sod.ecsv", "sod.png"]


def test_toro_states_and_options_reach_the_scene(tmp_path):
    out = tmp_path / "t3"
    main(["sod", "--left", "1,0,1000", "--right", "1,0,0.01", "--t-end", "0.012",
          "--n-particles", "200", "--kernel", "quintic", "--gamma", "1.4",
          "--output", str(out), "--no-plot"])  # fmt: skip
    table = QTable.read(out / "sod.ecsv")
    params = table.meta["run"]["scene_parameters"]
    assert params["left"] == [1.0, 0.0, 1000.0] and params["right"] == [1.0, 0.0, 0.01]
    assert table.meta["kernel"] == "quintic"
    assert not (out / "sod.png").exists()
    assert np.all(table["density"] > 0) and np.all(table["internal_energy"] > 0)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sod", "--left", "1,0"], "RHO,V,P"),
        (["sod", "--left=-1,0,1"], "left density"),  # a leading minus needs "="
        (["sod", "--kernel", "gaussian"], "unknown kernel"),
        (["sod", "--n-particles", "0"], "n_particles"),
    ],
)
def test_bad_arguments_fail_before_any_work(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--output", str(tmp_path / "never")])
    text = str(exc.value) + capsys.readouterr().err
    assert message in text
    assert not (tmp_path / "never").exists()


@pytest.mark.skipif(os.name != "posix", reason="uses a file where a directory should be")
def test_unwritable_output_is_reported(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(SystemExit, match="--output"):
        main(["sod", "--n-particles", "100", "--output", str(blocker / "sub")])


# --- planet and collide -------------------------------------------------------------------


@pytest.fixture(scope="module")
def planet_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("planet")
    # 400 particles: coarse (density error ~7%), quick; the CLI path is what is tested.
    assert main(["planet", "--n-particles", "400", "--tolerance", "0.1", "--output", str(out)]) == 0
    return out


def test_planet_command_writes_snapshot_table_and_plot(planet_dir):
    import astropy.units as u

    from sphastro.io import read_snapshot

    snap = read_snapshot(planet_dir / "planet.hdf5")
    assert len(snap.table) == 400
    assert snap.table["mass"].sum().to_value(u.M_jup) == pytest.approx(1.0)
    assert "density" in snap.table.colnames
    table = QTable.read(planet_dir / "relaxation.ecsv")
    assert table["density_error"][-1] < 0.1
    assert (planet_dir / "profile.png").read_bytes()[:4] == b"\x89PNG"


def test_planet_command_keeps_earlier_output_without_overwrite(planet_dir, capsys):
    before = (planet_dir / "planet.hdf5").read_bytes()
    with pytest.raises(SystemExit) as exc:
        main(["planet", "--n-particles", "400", "--output", str(planet_dir)])
    assert "--overwrite" in str(exc.value)
    assert (planet_dir / "planet.hdf5").read_bytes() == before


def test_collide_command_from_a_planet_snapshot(planet_dir, tmp_path, capsys):
    out = tmp_path / "col"
    argv = ["collide", "--target", str(planet_dir / "planet.hdf5"), "--impact-parameter",
            "0.5", "--t-end", "90 min", "--snapshot-every", "0.75",
            "--output", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "pre-contact orbit vs rebound" in printed and "|dE/E|" in printed
    d = QTable.read(out / "diagnostics.ecsv")
    assert d["time"][-1].to_value("h") == pytest.approx(1.5)
    assert d.meta["energy_relative_change"] < 0.01
    # Snapshots at 0, 0.75 and 1.5 h, and both figures.
    assert sorted(p.name for p in out.glob("snapshot_*.hdf5")) == [
        "snapshot_0000.hdf5", "snapshot_0001.hdf5", "snapshot_0002.hdf5"]  # fmt: skip
    assert (out / "maps.png").stat().st_size > 10_000
    assert (out / "energy.png").stat().st_size > 10_000
    # A second run into the same folder refuses before any work.
    with pytest.raises(SystemExit, match="--overwrite"):
        main(argv)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["planet", "--n-particles", "10"], "--n-particles"),
        (["planet", "--mass", "1 km"], "mass"),
        (["planet", "--polytropic-index", "5"], "--polytropic-index"),
        (["planet", "--kernel", "gaussian"], "unknown kernel"),
        (["collide", "--mass-ratio", "2"], "--mass-ratio"),
        (["collide", "--t-end", "3 kg"], "time"),
        (["collide", "--velocity", "3 kg"], "velocity"),
        (["collide", "--time-bins", "11"], "--time-bins"),
        (["collide", "--time-bins", "-1"], "--time-bins"),
    ],
)
def test_bad_planet_and_collide_arguments_fail_before_any_work(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--output", str(tmp_path / "never")])
    text = str(exc.value) + capsys.readouterr().err
    assert message in text
    assert not (tmp_path / "never").exists()
