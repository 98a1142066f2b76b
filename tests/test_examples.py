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
