"""Ensembles on dask.distributed (sphastro.ensemble.sweep, sphastro sweep): a local cluster,
a scheduler with two workers started here on 127.0.0.1, a worker killed mid-sweep, a
member that fails on its own, and a resumed sweep."""

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import astropy.units as u
import numpy as np
import pytest
from astropy.table import QTable

from sphastro.cli import main
from sphastro.ensemble import SWEEP_TABLE, sweep, sweep_members

#: Tiny collisions: two planets of 600 particles (the conftest planet's resolution).
FIXED = {"n_particles": 1200, "tolerance": 0.08}
GRID = {"impact_parameter": [0.0, 0.5], "velocity": [1.0, 1.5]}


def test_members_are_the_grid_product_in_order():
    members = sweep_members(GRID, FIXED)
    assert [(m["impact_parameter"], m["velocity"]) for m in members] == [
        (0.0, 1.0), (0.0, 1.5), (0.5, 1.0), (0.5, 1.5)]  # fmt: skip
    assert all(m["n_particles"] == 1200 for m in members)


@pytest.mark.parametrize(
    ("grid", "fixed", "message"),
    [
        ({}, None, "non-empty"),
        ({"impact_parameter": []}, None, "no values"),
        ({"spin": [0.1]}, None, "unknown parameter 'spin'"),
        ({"velocity": [1.0, -2.0]}, None, r"grid\['velocity'\]\[1\]"),
        ({"separation": [2.0, 3 * u.s]}, None, r"grid\['separation'\]\[1\]"),
        ({"velocity": [1.0]}, {"velocity": 2.0}, "also in the grid"),
        ({"velocity": [1.0]}, {"n_particles": 1.5}, r"fixed\['n_particles'\]"),
    ],
)
def test_a_bad_grid_is_refused_before_any_work(tmp_path, grid, fixed, message):
    out = tmp_path / "sweep"
    with pytest.raises((ValueError, TypeError, u.UnitsError), match=message):
        sweep("collision", grid, out, fixed=fixed, t_end=0.1 * u.h)
    assert not out.exists()


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "sweep"
    table = sweep("collision", GRID, out, fixed=FIXED, t_end=0.5 * u.h,
                  checkpoint_every=1 * u.s)  # fmt: skip
    return out, table


def test_sweep_on_a_local_cluster_gathers_one_row_per_member(local_sweep):
    out, table = local_sweep
    assert len(table) == 4 and list(table["status"]) == ["ok"] * 4
    stored = QTable.read(out / SWEEP_TABLE)
    assert list(stored["member"]) == [f"member_{k:04d}" for k in range(4)]
    np.testing.assert_array_equal(stored["velocity"], [1.0, 1.5, 1.0, 1.5])
    # Before contact (0.9 h at v = v_esc) each planet is its own remnant: the largest
    # bound one holds one planet and the other is unbound from it.
    total = stored["bound_mass"] + stored["escaped_mass"]
    np.testing.assert_allclose(total.to_value(u.M_jup), 2.0, rtol=1e-12)
    np.testing.assert_allclose(stored["bound_mass"].to_value(u.M_jup), 1.0, rtol=1e-12)
    assert np.all(stored["disk_mass"].to_value(u.M_jup) == 0)
    # measured 2e-5 to 8e-5 over 0.5 h at 1200 particles; 1e-3 fails for a broken run
    assert np.all(stored["energy_relative_change"] < 1e-3)
    assert np.all(stored["steps"] > 10) and np.all(stored["wall_time"] > 0 * u.s)
    for k in range(4):
        member = out / f"member_{k:04d}"
        assert (member / "diagnostics.ecsv").is_file()
        assert not (member / "checkpoint.hdf5").exists()  # a finished member drops it
    # the planets were relaxed once: mass ratio 1, one (mass, N)
    assert len(list((out / "planets").glob("planet_*.hdf5"))) == 1


def test_rerun_resumes_and_does_no_finished_member_again(local_sweep):
    out, table = local_sweep
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("member_*/result.ecsv")}

    class NoCluster:  # nothing left to run: the sweep must not reach a cluster
        def submit(self, *args, **kwargs):
            raise AssertionError("a finished member was submitted again")

    again = sweep("collision", GRID, out, fixed=FIXED, t_end=0.5 * u.h, client=NoCluster())
    assert {p: p.stat().st_mtime_ns for p in out.glob("member_*/result.ecsv")} == stamps
    np.testing.assert_array_equal(again["steps"], table["steps"])
    with pytest.raises(ValueError, match="holds a different sweep"):
        sweep("collision", {"velocity": [2.0]}, out, fixed=FIXED, t_end=0.5 * u.h)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """A scheduler and two single-threaded workers (no nanny: killing one is losing
    it), started as separate processes on 127.0.0.1, as on a real cluster."""
    tmp = tmp_path_factory.mktemp("cluster")
    scheduler_file = tmp / "scheduler.json"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                               "127.0.0.1", "--port", str(_free_port()), "--no-dashboard",
                               "--scheduler-file", str(scheduler_file)], **quiet)]  # fmt: skip
    deadline = time.time() + 60
    while not scheduler_file.is_file() and time.time() < deadline:
        time.sleep(0.2)
    for _ in range(2):
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file",
             str(scheduler_file),
             "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1", "--no-dashboard"],
            **quiet))  # fmt: skip
    from distributed import Client

    with Client(scheduler_file=str(scheduler_file), timeout=60) as client:
        client.wait_for_workers(2, timeout=60)
    yield scheduler_file, procs
    for p in procs:
        p.kill()
        p.wait()


def test_cli_sweep_on_a_scheduler_records_a_failing_member_and_runs_the_others(
    cluster, tmp_path, capsys
):
    scheduler_file, _ = cluster
    out = tmp_path / "sweep"
    code = main(["sweep", "--impact-parameter", "0.2,1.5", "--velocity", "1", "--n-particles",
                 "1200", "--tolerance", "0.08", "--t-end", "0.2 h", "--scheduler",
                 str(scheduler_file), "--output", str(out), "-q"])  # fmt: skip
    assert code == 1  # a member failed
    table = QTable.read(out / SWEEP_TABLE)
    assert list(table["status"]) == ["ok", "failed"]
    assert "impact_parameter" in table["error"][1]
    assert "member_0001: failed" in capsys.readouterr().out
    definition = json.loads((out / "sweep.json").read_text())
    assert len(definition["members"]) == 2


def test_a_worker_killed_mid_sweep_loses_no_member(cluster, tmp_path):
    scheduler_file, procs = cluster
    out = tmp_path / "sweep"
    result = {}

    def run():
        result["table"] = sweep("collision", GRID, out, fixed=FIXED, t_end=2 * u.h,
                                client=str(scheduler_file), checkpoint_every=0 * u.s)  # fmt: skip

    thread = threading.Thread(target=run)
    thread.start()
    # Both workers run a member once two members have a checkpoint (a member drops its
    # checkpoint when it ends): then one worker is killed mid-member.
    deadline = time.time() + 300
    while len(list(out.glob("member_*/checkpoint.hdf5"))) < 2 and time.time() < deadline:
        time.sleep(0.05)
    assert time.time() < deadline, "the members never checkpointed"
    os.kill(procs[1].pid, signal.SIGKILL)
    thread.join(timeout=600)
    assert not thread.is_alive()
    table = result["table"]
    assert len(table) == 4 and list(table["status"]) == ["ok"] * 4
    # the killed worker's member was run again by the other one, from its checkpoint
    assert np.count_nonzero(table["resumed"]) >= 1
    stored = QTable.read(out / SWEEP_TABLE)
    assert list(stored["status"]) == ["ok"] * 4
    assert all(Path(out / m / "result.ecsv").is_file() for m in stored["member"])


def test_any_builder_of_a_scene_can_be_swept(tmp_path):
    from sphastro.scenes import shock_tube

    out = tmp_path / "sod"
    table = sweep(shock_tube, {"n_particles": [200, 400]}, out, t_end=0.05, workers=1)
    assert list(table["status"]) == ["ok", "ok"]
    # the periodic tube conserves energy exactly; measured |dE/E| 3.8e-6 (N = 200) and
    # 2.3e-6 (400) to t = 0.05: 1e-5 fails for a broken run
    assert np.all(table["energy_relative_change"] < 1e-5)
    assert table["steps"][1] > table["steps"][0]  # twice the resolution, shorter steps
    definition = json.loads((out / "sweep.json").read_text())
    assert definition["builder"] == "sphastro.scenes.sod.shock_tube"


def test_memory_of_the_members_side_by_side_is_checked_before_any_work(tmp_path):
    from sphastro.budget import BYTES_PER_PARTICLE, FIXED_BYTES, available_memory

    out = tmp_path / "sweep"
    # a member that fits this machine's memory once (75% of it), but not twice side by side
    n = int(0.75 * (available_memory() - FIXED_BYTES) / BYTES_PER_PARTICLE["hydro_3d"])
    with pytest.raises(MemoryError, match="2 members side by side"):
        sweep("collision", {"velocity": [1.0, 1.5]}, out, fixed={"n_particles": n},
              t_end=1 * u.h, workers=2)  # fmt: skip
    assert not out.exists()
