"""Scenes as YAML files: the examples run (at small N) and bad files fail before work."""

import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from sphastro.cli import main
from sphastro.io import read_snapshot
from sphastro.physics.base import MODULES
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


def write(tmp_path, text: str, name: str = "s.yml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_sod_scene_file_runs_and_echoes_itself(tmp_path):
    path = small("sod.yml", tmp_path, **{"initial_conditions.n_particles": 100, "t_end": 0.02,
                                         "output.snapshot_every": 0.01,
                                         "output.diagnostics_every": 0.005})  # fmt: skip
    out = tmp_path / "out"
    assert main(["run", str(path), "--output", str(out)]) == 0
    names = sorted(p.name for p in out.glob("snapshot_*.hdf5"))
    assert names == ["snapshot_0000.hdf5", "snapshot_0001.hdf5", "snapshot_0002.hdf5"]
    snap = read_snapshot(out / names[-1])
    assert snap.time == pytest.approx(0.02)
    assert snap.parameters["scene_parameters:scene_file:yaml"] == path.read_text()
    # Only the listed physics ran.
    assert snap.parameters["physics"] == "['hydro']"
    from astropy.table import QTable

    assert len(QTable.read(out / "diagnostics.ecsv")) == 5  # 0, 0.005, ..., 0.02
    # No earlier output is replaced without --overwrite.
    with pytest.raises(SystemExit, match="--overwrite"):
        main(["run", str(path), "--output", str(out)])
    assert main(["run", str(path), "--output", str(out), "--overwrite"]) == 0


def test_snapshot_at_t_end_off_the_interval(tmp_path):
    changes = {"initial_conditions.n_particles": 100, "output.snapshot_every": 0.01}
    path = small("sod.yml", tmp_path, t_end=0.025, **changes)
    out = tmp_path / "out"
    assert main(["--quiet", "run", str(path), "--output", str(out)]) == 0
    times = [read_snapshot(p).time for p in sorted(out.glob("snapshot_*.hdf5"))]
    assert times == pytest.approx([0, 0.01, 0.02, 0.025])


def test_example_scene_files_are_valid():
    for name in ("sod.yml", "jupiter.yml"):
        sf = read_scene_file(EXAMPLES / name)
        assert sf.physics is not None
    sf = read_scene_file(EXAMPLES / "jupiter.yml")
    assert sf.arguments["radius"].unit == "R_jup" and sf.t_end.to_value("h") == 5
    assert list(sf.physics) == ["hydro", "self_gravity"]
    assert sf.physics["hydro"]["eos"].gamma == 2.0


def test_jupiter_scene_file_runs(tmp_path):
    path = small("jupiter.yml", tmp_path, t_end="20 min", **{
        "initial_conditions.n_particles": 400, "initial_conditions.tolerance": 0.1,
        "output.snapshot_every": "10 min"})  # fmt: skip
    out = tmp_path / "jup"
    assert main(["run", str(path), "--output", str(out)]) == 0
    snap = read_snapshot(out / "snapshot_0002.hdf5")
    assert snap.time.to_value("min") == pytest.approx(20)
    assert snap.parameters["physics"] == "['hydro', 'self_gravity']"
    assert np.isfinite(snap.table["density"]).all()
    assert (out / "diagnostics.ecsv").is_file()


def test_snapshot_as_initial_conditions(tmp_path):
    changes = {"initial_conditions.n_particles": 100, "output.snapshot_every": None}
    first = small("sod.yml", tmp_path, t_end=0.01, **changes)
    main(["run", str(first), "--output", str(tmp_path / "a")])
    again = write(tmp_path, "initial_conditions:\n  snapshot: a/snapshot_0001.hdf5\n"
                  "physics:\n  hydro: {eos: 1.4}\nt_end: 0.02\n", "again.yml")  # fmt: skip
    # (the snapshot path is relative to the scene file) The run goes on from the
    # snapshot's time, 0.01, not from 0.
    assert main(["run", str(again), "--output", str(tmp_path / "b")]) == 0
    assert read_snapshot(tmp_path / "b" / "snapshot_0000.hdf5").time == pytest.approx(0.01)
    assert read_snapshot(tmp_path / "b" / "snapshot_0001.hdf5").time == pytest.approx(0.02)
    early = write(tmp_path, "initial_conditions:\n  snapshot: a/snapshot_0001.hdf5\n"
                  "physics:\n  hydro: {eos: 1.4}\nt_end: 0.005\n", "early.yml")  # fmt: skip
    with pytest.raises(SystemExit, match="t_end: .* before the scene's start time"):
        main(["run", str(early), "--output", str(tmp_path / "c")])


def test_module_parameters_not_given_are_the_builders(tmp_path):
    """The builder's hydro has kernel quintic, courant 0.3 and gamma 5/3: a file that
    gives only the courant factor keeps the rest."""
    path = write(tmp_path, "initial_conditions: {builder: shock_tube, n_particles: 50, "
                 "kernel: quintic, courant: 0.3, gamma: 1.6667}\n"
                 "physics: {hydro: {eta: 1.3}}\n")  # fmt: skip
    scene = read_scene_file(path).build()
    (hydro,) = scene.physics
    assert hydro.kernel == "quintic" and hydro.courant == 0.3 and hydro.eta == 1.3
    assert hydro.eos.gamma == pytest.approx(1.6667)


def test_a_module_parameter_with_a_wrong_unit_names_its_key(tmp_path):
    path = write(tmp_path, "initial_conditions: {builder: planet, n_particles: 100}\n"
                 "physics: {hydro: {eos: 2}, self_gravity: {softening: 1 kg}}\n"
                 "t_end: 1 h\n")  # fmt: skip
    with pytest.raises(SceneFileError, match=r"s\.yml: physics\.self_gravity\.softening: "
                       r"expected a length"):  # fmt: skip
        read_scene_file(path)


def test_a_plain_number_needs_a_unit_in_a_scene_with_units(tmp_path):
    base = "initial_conditions: {builder: planet, n_particles: 100}\n"
    path = write(tmp_path, base + "physics: {hydro: {eos: 2}, self_gravity: "
                 "{softening: 0.05}}\n")  # fmt: skip
    with pytest.raises(SceneFileError, match=r"physics\.self_gravity\.softening: a plain "
                       r"number .* a unit is needed, e.g. '0.05 R_jup'"):  # fmt: skip
        read_scene_file(path)
    with pytest.raises(SceneFileError, match="t_end: a plain number .* a unit is needed"):
        read_scene_file(write(tmp_path, base + "t_end: 5\n"))
    with pytest.raises(SceneFileError, match="output.snapshot_every: a plain number"):
        read_scene_file(write(tmp_path, base + "t_end: 5 h\noutput: {snapshot_every: 1}\n"))


def test_an_unknown_module_lists_the_registry(tmp_path):
    path = write(tmp_path, "initial_conditions: {builder: shock_tube}\nphysics: {gravity: {}}\n")
    with pytest.raises(SceneFileError, match="physics.gravity: unknown physics module") as exc:
        read_scene_file(path)
    for name in MODULES:
        assert name in str(exc.value)


def test_an_alias_bomb_is_refused_at_once(tmp_path):
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for k in range(1, 12):  # 9^12 nodes if expanded
        prev, cur = chr(ord("a") + k - 1), chr(ord("a") + k)
        lines.append(f"{cur}: &{cur} [" + ",".join([f"*{prev}"] * 9) + "]")
    path = write(tmp_path, "\n".join(lines) + "\n")
    t0 = time.perf_counter()
    with pytest.raises(SceneFileError, match="more than 10000 YAML nodes"):
        read_scene_file(path)
    assert time.perf_counter() - t0 < 2.0
    big = write(tmp_path, "name: x\n" + "#" * 1_100_000 + "\n", "big.yml")
    with pytest.raises(SceneFileError, match="a scene file is at most"):
        read_scene_file(big)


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
        "initial_conditions: {builder: shock_tube}\nphysics: {hydro: {courant: 2}}\n",
        r"physics.hydro.courant: must be <= 1",
    ),
    (
        "initial_conditions: {builder: shock_tube}\nphysics: {hydro: {kernel: gauss}}\n",
        r"physics.hydro.kernel: unknown 'gauss'",
    ),
    (
        "initial_conditions: {builder: planet, radius: 0.5 M_jup}\n",
        "initial_conditions.radius: expected a length",
    ),
    (
        "initial_conditions: {builder: collision, target: {mass: 2 km}}\n",
        "initial_conditions.target.mass: expected a mass",
    ),
    ("initial_conditions: {builder: collision}\n", "initial_conditions.target: needed"),
    ("initial_conditions: {builder: planet}\nt_end: 3 furlongs\n", "t_end: expected a time"),
    ("initial_conditions: {builder: planet}\nt_end: 3 km\n", "t_end: expected a time"),
    ("initial_conditions: {builder: shock_tube}\nt_end: -1\n", "t_end: must be > 0"),
    ("initial_conditions: {builder: shock_tube}\noutput: {every: 1}\n", "output.every: unknown"),
    ("initial_conditions: {snapshot: missing.hdf5}\n", "initial_conditions.snapshot"),
    ("initial_conditions: {}\n", "either 'builder'"),
    ("initial_condition: {builder: shock_tube}\n", "initial_condition: unknown key"),
    ("just text\n", "expected a mapping"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_scene_files_fail_before_any_work(text, message, tmp_path):
    path = write(tmp_path, text, "bad.yml")
    with pytest.raises(SceneFileError, match=message):
        read_scene_file(path)
    with pytest.raises(SystemExit, match="sphastro run: error: .*bad.yml"):
        main(["run", str(path), "--output", str(tmp_path / "never")])
    assert not (tmp_path / "never").exists()


def test_errors_when_the_scene_is_built_name_the_key(tmp_path):
    # A dimensionless scene: a Quantity for t_end is refused when the scene is made.
    path = write(tmp_path, "initial_conditions: {builder: shock_tube, n_particles: 50}\n"
                 "t_end: 1 s\n", "bad.yml")  # fmt: skip
    with pytest.raises(SceneFileError, match=r"bad\.yml: t_end: .*dimensionless"):
        read_scene_file(path).build()


def test_missing_scene_file(tmp_path):
    with pytest.raises(SystemExit, match="no such scene file"):
        main(["run", str(tmp_path / "nope.yml")])
