"""The `sphastro` command: outputs, messages, the rule for bare numbers, bad input."""

import importlib.util
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from astropy.table import QTable

from sphastro.cli import COMMANDS, build_parser, main

ROOT = Path(__file__).resolve().parents[1]


def test_sod_command_writes_table_and_plot(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["sod", "--n-particles", "200", "--output", str(out)]) == 0
    captured = capsys.readouterr()
    printed = captured.out
    for word in ("density", "velocity", "pressure", "wall time"):
        assert word in printed
    # Information goes to stderr through logging; the results to stdout.
    assert f"wrote {out / 'sod.ecsv'}" in captured.err and "wrote" not in printed
    table = QTable.read(out / "sod.ecsv")
    assert table.meta["N"] == 200 and table.meta["kernel"] == "cubic"
    assert np.isclose(table.meta["time"], 0.2)
    assert table.meta["wall_time_including_setup"].unit == "s"
    # The printed L1 error is the one stored in the table.
    assert f"{table.meta['L1_density']:.4e}" in printed
    png = (out / "sod.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    # Files are readable by others like any file the user writes (not mkstemp's 0600).
    assert (out / "sod.ecsv").stat().st_mode & stat.S_IRGRP
    # Nothing half-written is left behind.
    assert sorted(p.name for p in out.iterdir()) == ["sod.ecsv", "sod.png"]


def test_quiet_silences_information_and_verbose_is_accepted(tmp_path, capsys):
    argv = ["sod", "--n-particles", "100", "--t-end", "0.01", "--no-plot"]
    assert main(["--quiet", *argv, "--output", str(tmp_path / "q")]) == 0
    captured = capsys.readouterr()
    assert "wrote" not in captured.err and "particles in |x|" not in captured.err
    assert "L1 error" in captured.out  # the results the user asked for stay
    # After the command too, and --verbose the other way.
    assert main([*argv, "--quiet", "--output", str(tmp_path / "q2")]) == 0
    assert "wrote" not in capsys.readouterr().err
    assert main(["--verbose", *argv, "--output", str(tmp_path / "v")]) == 0
    assert "wrote" in capsys.readouterr().err


def test_toro_states_and_options_reach_the_scene(tmp_path):
    out = tmp_path / "t3"
    main(["sod", "--left", "1,0,1000", "--right", "1,0,0.01", "--t-end", "0.012",
          "--n-particles", "200", "--kernel", "quintic", "--gamma", "1.4",
          "--output", str(out), "--no-plot"])  # fmt: skip
    table = QTable.read(out / "sod.ecsv")
    params = table.meta["run"]["scene_parameters"]
    assert list(params["left"]) == [1.0, 0.0, 1000.0]
    assert list(params["right"]) == [1.0, 0.0, 0.01]
    assert table.meta["kernel"] == "quintic"
    assert not (out / "sod.png").exists()
    assert np.all(table["density"] > 0) and np.all(table["internal_energy"] > 0)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sod", "--left", "1,0"], "RHO,V,P"),
        (["sod", "--left=-1,0,1"], "left density"),  # a leading minus needs "="
        (["sod", "--kernel", "gauss"], "unknown 'gauss'"),
        (["sod", "--n-particles", "0"], "--n-particles"),
        (["sod", "--diaphragm", "0.7"], "--diaphragm"),
        (["sod", "--t-end", "1 s"], "--t-end"),  # dimensionless: no units
    ],
)
def test_bad_arguments_are_usage_errors_before_any_work(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--output", str(tmp_path / "never")])
    assert exc.value.code == 2  # argparse's usage error, as for every bad option
    err = capsys.readouterr().err
    assert message in err and "usage: sphastro sod" in err
    assert not (tmp_path / "never").exists()


@pytest.mark.skipif(os.name != "posix", reason="uses a file where a directory should be")
def test_unwritable_output_is_reported(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(SystemExit, match="--output"):
        main(["sod", "--n-particles", "100", "--output", str(blocker / "sub")])


def test_help_states_the_rule_for_bare_numbers(capsys):
    with pytest.raises(SystemExit):
        main(["collide", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--t-end T end time: time Quantity, with its unit, e.g. '20 h' (default: 20 h)" in text
    assert "a plain number: a multiple of the mutual escape speed" in text
    assert "a plain number: a fraction of R_t + R_i" in text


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


def test_collide_command_from_a_planet_snapshot(planet_dir, tmp_path, capsys, monkeypatch):
    import gc
    import weakref

    import astropy.units as u

    import sphastro.runs
    from sphastro.scenes import Planet

    # The planet read is let go once the scene holds its copies, before the run starts
    # (kept, its arrays were about 45 bytes a particle of the run's memory peak).
    read, run_collision, planets = Planet.read.__func__, sphastro.runs.run_collision, []

    def read_and_watch(cls, path):
        planet = read(cls, path)
        planets.append(weakref.ref(planet))
        return planet

    def run_once_the_planet_is_gone(*args, **kwargs):
        gc.collect()
        assert len(planets) == 1 and planets[0]() is None, "the planet read is still held"
        return run_collision(*args, **kwargs)

    monkeypatch.setattr(Planet, "read", classmethod(read_and_watch))
    monkeypatch.setattr(sphastro.runs, "run_collision", run_once_the_planet_is_gone)
    # A relative --output (the checkpoint stores paths relative to its directory).
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "col"
    argv = ["collide", "--target", str(planet_dir / "planet.hdf5"), "--impact-parameter",
            "0.5", "--t-end", "90 min", "--snapshot-every", "45 min",
            "--output", "col"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "pre-contact orbit vs rebound" in printed and "|dE/E|" in printed
    d = QTable.read(out / "diagnostics.ecsv")
    assert d["time"][-1].to_value("h") == pytest.approx(1.5)
    assert d.meta["energy_relative_change"] < 0.01
    assert d.meta["max_ejecta_speed"].unit.is_equivalent(u.km / u.s)
    # Snapshots at 0, 0.75 and 1.5 h, both figures, and no checkpoint: the run is complete.
    assert sorted(p.name for p in out.glob("snapshot_*.hdf5")) == [
        "snapshot_0000.hdf5", "snapshot_0001.hdf5", "snapshot_0002.hdf5"]  # fmt: skip
    assert (out / "maps.png").stat().st_size > 10_000
    assert (out / "energy.png").stat().st_size > 10_000
    assert not (out / "checkpoint.hdf5").exists()
    # A second run into the same folder refuses before any work.
    with pytest.raises(SystemExit, match="--overwrite"):
        main(argv)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["planet", "--n-particles", "10"], "--n-particles"),
        (["planet", "--mass", "1 km"], "mass"),
        (["planet", "--mass", "1"], "a unit is needed"),
        (["planet", "--polytropic-index", "5"], "--polytropic-index"),
        (["planet", "--kernel", "gaussian"], "unknown 'gaussian'"),
        (["collide", "--mass-ratio", "2"], "--mass-ratio"),
        (["collide", "--t-end", "3 kg"], "time"),
        (["collide", "--t-end", "5"], "a unit is needed, e.g. '20 h'"),
        (["collide", "--snapshot-every", "0.75"], "a unit is needed"),
        (["collide", "--velocity", "3 kg"], "velocity"),
        (["collide", "--impact-parameter", "1.5"], "--impact-parameter"),
        (["collide", "--time-bins", "11"], "--time-bins"),
        (["collide", "--time-bins", "-1"], "--time-bins"),
        (["collide", "--target", "x.hdf5", "--mass-ratio", "0.5"], "--mass-ratio 1"),
        (["collide", "--opening-angle", "2"], "--opening-angle"),
    ],
)
def test_bad_planet_and_collide_arguments_fail_before_any_work(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--output", str(tmp_path / "never")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_plain_numbers_where_the_declaration_says_what_they_mean():
    """--velocity 1.5 is a multiple of v_esc, --impact-parameter 0.5 a fraction of
    R_t + R_i: accepted without units; a unit is accepted too."""
    import astropy.units as u

    args = build_parser().parse_args(["collide", "--velocity", "1.5", "--impact-parameter",
                                      "0.5", "--separation", "3 R_jup"])  # fmt: skip
    assert args.velocity == 1.5 and args.impact_parameter == 0.5
    assert args.separation == 3 * u.R_jup
    assert args.t_end == 20 * u.h and args.snapshot_every == 5 * u.h  # the defaults


def test_resume_without_a_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(SystemExit, match="no such checkpoint"):
        main(["resume", str(tmp_path)])


# --- the docs are generated from the parser ----------------------------------------------


def _clidoc():
    spec = importlib.util.spec_from_file_location("clidoc", ROOT / "docs" / "_ext" / "clidoc.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_cli_reference_lists_every_command_and_option():
    text = _clidoc().cli_reference()
    parser = build_parser()
    names = [c.__name__.rsplit(".", 1)[-1] for c in COMMANDS]
    assert names == ["sod", "planet", "collide", "impact", "sweep", "resume", "run", "analyse",
                     "bench"]  # fmt: skip
    for name in names:
        assert f"sphastro {name}" in text
    sub = next(a for a in parser._actions if a.dest == "command")
    assert sorted(sub.choices) == sorted(names)
    for command in sub.choices.values():
        for action in command._actions:
            if action.dest == "help":
                continue
            for flag in action.option_strings:
                assert f"``{flag}" in text or f"{flag}``" in text, flag


def test_scene_format_reference_lists_every_builder_and_module():
    from sphastro.physics.base import MODULES
    from sphastro.scenes.registry import BUILDERS

    text = _clidoc().scene_reference()
    for name in [*BUILDERS, *MODULES]:
        assert f"``{name}``" in text, name
    for p in MODULES["hydro"].PARAMETERS:
        assert f"``{p.name}``" in text
