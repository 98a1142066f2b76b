"""Accuracy-versus-cost studies (`sphastro bench`): tables, plots, fitted orders.

The default suite runs each study on a small internal configuration (a few seconds);
the `--quick` command itself (under 2 minutes per study) is behind the `slow` marker.
"""

import numpy as np
import pytest
from astropy.table import QTable

from sphastro.cli import main
from sphastro.studies import collision, gravity, planet, sod, write

PNG = b"\x89PNG\r\n\x1a\n"


def test_sod_study_table_orders_and_pareto_front(tmp_path):
    table = sod.run(sizes=(100, 200), kernels=("cubic",))
    assert len(table) == 4
    assert set(table["switch"]) == {"on", "off"}
    for col in ("L1_density", "L1_velocity", "L1_pressure", "steps", "wall_time"):
        assert col in table.colnames
    # Doubling N lowers the error of every setting: a positive order (Sod's is ~0.85 at
    # large N; 0.3 is far below it and far above a broken fit).
    orders = table.meta["orders"]
    assert set(orders) == {"cubic/on", "cubic/off"}
    assert all(p > 0.3 for p in orders.values()), orders
    # The Pareto front: no row off it is both faster and more accurate than one on it.
    front = table.meta["pareto"]
    t = np.asarray(table["wall_time"].value)
    e = np.asarray(table["L1_density"])
    for i in front:
        assert not np.any((t < t[i]) & (e < e[i]))
    ecsv, png = write(table, sod.plot, tmp_path, "sod")
    assert QTable.read(ecsv).meta["orders"] == orders
    assert png.read_bytes()[:8] == PNG


def test_pareto_front_by_hand():
    t = QTable({"wall_time": [1.0, 2.0, 3.0, 4.0], "L1_density": [0.5, 0.6, 0.2, 0.3]})
    assert sod.pareto_front(t).tolist() == [0, 2]


def test_gravity_study_matches_the_benchmark_columns(tmp_path):
    table = gravity.run(sizes=(500,))
    methods = set(table["method"])
    assert {"ours direct", "ours tree", "rebound basic", "rebound tree"} <= methods
    tree = table[table["method"] == "ours tree"]
    # Smaller opening angle, smaller error (theta 0.3 vs 1.0: >10x at any N).
    assert tree["p99_error"][0] < 0.1 * tree["p99_error"][-1]
    # The reference is our direct sum; rebound's direct sum, an independent code, agrees
    # with it to round-off (measured ~1e-15; a wrong reference or target mapping is O(1)).
    basic = table[table["method"] == "rebound basic"]
    assert basic["max_error"][0] < 1e-12
    _, png = write(table, gravity.plot, tmp_path, "gravity")
    assert png.read_bytes()[:8] == PNG


def test_planet_study_records_drift_and_profile(tmp_path):
    table = planet.run(sizes=(200,), courants=(0.5,), t_dyn=1.0)
    row = table[0]
    assert row["N"] == 200 and row["steps"] > 0
    # One dynamical time of a coarse, relaxed planet: energy to the integrator's error
    # (bound 1e-2) and the profile near its relaxed error.
    assert row["energy_relative_change"] < 1e-2
    assert row["density_error"] < 2 * row["density_error_start"] + 0.02
    _, png = write(table, planet.plot, tmp_path, "planet")
    assert png.read_bytes()[:8] == PNG


def test_collision_study_accounts_for_the_run(tmp_path):
    """The study runs ``sphastro collide`` and reads back its cost and accuracy."""
    table = collision.run(settings=({"n_particles": 400, "t_end": "2 h"},))
    assert len(table) == 1
    r = table[0]
    assert r["n_particles"] == 400 and r["t_end_h"] == pytest.approx(2.0)
    steps, updates = int(r["steps"]), int(r["particle_updates"])
    # Individual time steps: each step updates at least one particle, at most all.
    assert steps <= updates <= 400 * steps
    wall = r["wall_time"].to_value("s")
    assert r["us_per_update"].to_value("us") == pytest.approx(wall / updates * 1e6)
    # The timers are parts of the run: together they cannot exceed its wall time.
    parts = sum(r[collision.timer_column(n)].to_value("s") for n in collision.TIMERS)
    assert 0 < parts <= wall
    # What the run got right, at this coarse N (200 particles a planet), each bound the
    # value measured here plus a margin: the remnant holds nearly all of the 2 M_J
    # (measured 1.94: the loosely bound surface splashes 3% out by 2 h); |dE/E|
    # measured 2.8e-3 (bound 4e-3); the orbit before contact against rebound, 5.3e-4
    # (bound 1e-3, the issue asks 1e-2).
    assert 1.9 < r["bound_mass_mjup"] <= 2.0 + 1e-9
    assert r["energy_relative_change"] < 4e-3
    assert r["precontact_orbit_error"] < 1e-3
    # The step criteria's shares: each particle step is counted once; the Courant
    # condition sets most (measured 92%).
    shares = [r[collision.limit_column(n)] for n in collision.STEP_LIMITS]
    assert sum(shares) == pytest.approx(1.0) and shares[0] > 0.8
    _, png = write(table, collision.plot, tmp_path, "collision")
    assert png.read_bytes()[:8] == PNG


@pytest.mark.slow
@pytest.mark.parametrize("study", ["sod", "gravity", "planet", "collision"])
def test_bench_quick_command_writes_table_and_plot(study, tmp_path):
    """`sphastro bench STUDY --quick` (slow: up to 2 minutes each)."""
    assert main(["bench", study, "--quick", "--output", str(tmp_path)]) == 0
    assert len(QTable.read(tmp_path / f"{study}.ecsv")) > 0
    assert (tmp_path / f"{study}.png").read_bytes()[:8] == PNG


def test_bench_refuses_an_unknown_study(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "hydro"])
    assert "invalid choice" in capsys.readouterr().err
