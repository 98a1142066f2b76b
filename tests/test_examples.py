"""The examples run as a user would run them, and say what they promise."""

import runpy
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_sod_example_runs_and_writes_its_plot(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(EXAMPLES / "sod_shock_tube.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "physics in the scene: ['hydro']" in out
    assert "L1(density)" in out
    assert (tmp_path / "sod_example.png").stat().st_size > 10_000


def test_gas_giant_collision_example_runs_and_writes_its_plots(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SPHASTRO_EXAMPLE_N", "500")  # 2 x 500 particles: a quick run
    runpy.run_path(str(EXAMPLES / "gas_giant_collision.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "physics in the scene: ['hydro', 'self_gravity']" in out
    assert "pre-contact separation vs rebound" in out
    for name in ("collision_maps.png", "collision_energy.png"):
        assert (tmp_path / name).stat().st_size > 10_000
