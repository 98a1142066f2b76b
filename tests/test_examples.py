"""The examples run as a user would run them, and say what they promise."""

import re
import runpy
from pathlib import Path

import matplotlib.image as mpimg

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _number(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, (pattern, text)
    return float(match.group(1))


def _image(path: Path):
    """The PNG as an array: a figure of the expected size that is not blank."""
    image = mpimg.imread(path)
    assert image.shape[0] > 300 and image.shape[1] > 300, image.shape
    assert image[..., :3].std() > 0.05  # lines and text on the white background
    return image


def test_sod_example_runs_and_says_what_it_promises(tmp_path, monkeypatch, capsys):
    """N = 500 (the example's own): measured L1 4.12e-3 / 8.26e-3 / 3.75e-3 and
    |dE/E| 3.0e-7; bounds those + 10% (the run is deterministic) and 1e-6."""
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(EXAMPLES / "sod_shock_tube.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "physics in the scene: ['hydro']" in out
    for q, measured in (("density", 4.12e-3), ("velocity", 8.26e-3), ("pressure", 3.75e-3)):
        assert _number(rf"L1\({q}\) = (\S+)", out) < 1.1 * measured, q
    assert _number(r"\|dE/E\| = (\S+)", out) < 1e-6
    _image(tmp_path / "sod_example.png")


def test_gas_giant_collision_example_runs_and_writes_its_plots(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SPHASTRO_EXAMPLE_N", "500")  # 2 x 500 particles: a quick run
    runpy.run_path(str(EXAMPLES / "gas_giant_collision.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "physics in the scene: ['hydro', 'self_gravity']" in out
    # 2 x 500 particles, head-on at v_esc: measured |dE/E| 1.9e-2 (coarse planets),
    # remnant 1.944 M_jup (a merger, 2.8% thrown out), orbit vs rebound 0.04% before
    # contact. Bounds: 3e-2, a remnant in [1.85, 2.0] M_jup, 0.2%.
    assert _number(r"max \|dE/E\| = (\S+)", out) < 3e-2
    assert 1.85 < _number(r"largest bound remnant at the end: (\S+) jupiterMass", out) <= 2.0
    assert _number(r"pre-contact separation vs rebound: (\S+)%", out) < 0.2
    for name in ("collision_maps.png", "collision_energy.png"):
        _image(tmp_path / name)


def test_layered_planet_example_runs_and_says_what_it_promises(tmp_path, monkeypatch, capsys):
    """2000 particles (the example's floor): measured RMS density error 0.39% relaxed and
    0.30-0.4% after 2 t_dyn, |dE/E| ~1e-5 (as tests/test_layered_planets.py at 5 t_dyn);
    bounds 1% and 1e-4."""
    import pytest

    pytest.importorskip("woma", reason="the example needs WoMa (pip install '.[planets]')")
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(EXAMPLES / "layered_planet.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "Til_iron" in out and "Til_granite" in out
    assert _number(r"relaxed: RMS density error (\S+)%", out) < 1.0
    assert _number(r"after .*?: RMS density error (\S+)%", out) < 1.0
    assert _number(r"\|dE/E\| = (\S+)", out) < 1e-4
    _image(tmp_path / "layered_planet.png")
