"""Scenes as YAML files: the examples run (at small N) and bad files fail before work."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from sphastro.cli import main
from sphastro.io import read_snapshot
from sphastro.scenes.files import SceneFileError, read_scene_file

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "scenes"


def small(name: str, tmp_path, **changes) -> Path:
    """An example scene file with some keys changed (for a quick run), in tmp_path."""
    doc = yaml.safe_load((EXAMPLES / name).read_text())
    for key, value in changes.items():
        section, _, sub = key.partition(".")
        if sub:
            doc[section][sub] = value
        else:
            doc[section] = value
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_sod_scene_file_runs_and_echoes_itself(tmp_path):
    path = small("sod.yml", tmp_path, **{"initial_conditions.n_particles": 100, "t_end": 0.02,
                                         "output.snapshot_every": 0.01})  # fmt: skip
    out = tmp_path / "out"
    assert main(["run", str(path), "--output", str(out)]) == 0
    names = sorted(p.name for p in out.glob("snapshot_*.hdf5"))
    assert names == ["snapshot_0000.hdf5", "snapshot_0001.hdf5", "snapshot_0002.hdf5"]
    snap = read_snapshot(out / names[-1])
    assert snap.time == pytest.approx(0.02)
    assert snap.parameters["SceneFile:yaml"] == path.read_text()
    # Only the listed physics ran.
    assert snap.parameters["Run:physics"] == "['hydro']"
    # No earlier output is replaced without --overwrite.
    with pytest.raises(SystemExit, match="--overwrite"):
        main(["run", str(path), "--output", str(out)])
    assert main(["run", str(path), "--output", str(out), "--overwrite"]) == 0


def test_example_scene_files_are_valid():
    for name in ("sod.yml", "jupiter.yml"):
        sf = read_scene_file(EXAMPLES / name)
        assert sf.physics is not None
    sf = read_scene_file(EXAMPLES / "jupiter.yml")
    assert sf.arguments["radius"].unit == "R_jup" and sf.t_end.to_value("h") == 5
    assert list(sf.physics) == ["hydro", "self_gravity"]


def test_jupiter_scene_file_runs(tmp_path):
    path = small("jupiter.yml", tmp_path, t_end="20 min", **{
        "initial_conditions.n_particles": 400, "initial_conditions.tolerance": 0.1,
        "output.snapshot_every": "10 min"})  # fmt: skip
    out = tmp_path / "jup"
    assert main(["run", str(path), "--output", str(out)]) == 0
    snap = read_snapshot(out / "snapshot_0002.hdf5")
    assert snap.time.to_value("min") == pytest.approx(20)
    assert snap.parameters["Run:physics"] == "['hydro', 'self_gravity']"
    assert np.isfinite(snap.table["density"]).all()


def test_snapshot_as_initial_conditions(tmp_path):
    changes = {"initial_conditions.n_particles": 100, "output.snapshot_every": None}
    first = small("sod.yml", tmp_path, t_end=0.01, **changes)
    main(["run", str(first), "--output", str(tmp_path / "a")])
    again = tmp_path / "again.yml"
    again.write_text(
        "initial_conditions:\n  snapshot: a/snapshot_0001.hdf5\n"
        "physics:\n  hydro: {gamma: 1.4}\nt_end: 0.01\n"
    )
    # (the snapshot path is relative to the scene file)
    assert main(["run", str(again), "--output", str(tmp_path / "b")]) == 0
    assert read_snapshot(tmp_path / "b" / "snapshot_0001.hdf5").time == pytest.approx(0.01)


BAD = [
    ("initial_conditions: [builder: shock_tube\n", "malformed YAML"),
    ("initial_conditions: {builder: sedov_blast}\n", "initial_conditions.builder: unknown builder"),
    (
        "initial_conditions: {builder: shock_tube, n_particle: 10}\n",
        "initial_conditions.n_particle: unknown argument of shock_tube",
    ),
    (
        "initial_conditions: {builder: shock_tube}\nphysics: {hydrodynamics: {}}\n",
        "physics.hydrodynamics: unknown physics module",
    ),
    (
        "initial_conditions: {builder: shock_tube}\nphysics: {hydro: {gama: 1.4}}\n",
        "physics.hydro.gama: unknown parameter",
    ),
    (
        "initial_conditions: {builder: planet, radius: 0.5 M_jup}\n",
        "initial_conditions.radius: expected a length",
    ),
    ("initial_conditions: {builder: planet}\nt_end: 3 furlongs\n", "t_end: bad quantity"),
    ("initial_conditions: {builder: planet}\nt_end: 3 km\n", "t_end: expected a time"),
    ("initial_conditions: {builder: shock_tube}\nt_end: -1\n", "t_end: expected a positive"),
    ("initial_conditions: {snapshot: missing.hdf5}\n", "initial_conditions.snapshot"),
    ("initial_conditions: {}\n", "either 'builder'"),
    ("initial_condition: {builder: shock_tube}\n", "initial_condition: unknown key"),
    ("just text\n", "expected a mapping"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_scene_files_fail_before_any_work(text, message, tmp_path):
    path = tmp_path / "bad.yml"
    path.write_text(text)
    with pytest.raises(SceneFileError, match=message):
        read_scene_file(path)
    with pytest.raises(SystemExit, match="sphastro run: error: .*bad.yml"):
        main(["run", str(path), "--output", str(tmp_path / "never")])
    assert not (tmp_path / "never").exists()


def test_missing_scene_file(tmp_path):
    with pytest.raises(SystemExit, match="no such scene file"):
        main(["run", str(tmp_path / "nope.yml")])
