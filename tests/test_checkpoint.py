"""Checkpoint and restart: a run killed with SIGKILL and resumed ends bit-for-bit where an
uninterrupted run ends."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from sphastro import Simulation, scenes
from sphastro.io.checkpoint import read_checkpoint, write_checkpoint

# A 1D shock tube: hydro with Verlet lists, an evolving viscosity switch and clipped last
# steps, i.e. every piece of state a restart could lose. t = 0.06 is ~200 steps.
N, T_END, EVERY = 200, 0.06, 20
SCENE = f"scenes.shock_tube(n_particles={N})"

CHILD = f"""
import sys
from sphastro import Simulation, scenes
sim = Simulation({SCENE}, progress=False)
sim.run({T_END}, checkpoint=sys.argv[1], checkpoint_every_steps={EVERY})
"""


def particle_arrays(p) -> dict[str, np.ndarray]:
    """Every per-particle array: the particles' own and the fields modules keep on them."""
    out = {
        name: getattr(p, name)
        for name in (
            "positions",
            "velocities",
            "masses",
            "internal_energy",
            "smoothing_length",
            "ids",
        )
    }
    out.update({f"fields.{k}": v for k, v in p.fields.items()})
    return out


def assert_identical(a: Simulation, b: Simulation) -> None:
    assert (a.time, a.steps) == (b.time, b.steps)
    pa, pb = particle_arrays(a.particles), particle_arrays(b.particles)
    assert pa.keys() == pb.keys()
    for name in pa:
        # Bit-for-bit: the restarted run takes exactly the same steps.
        assert np.array_equal(pa[name], pb[name]), name
    for name in a.derivs.rates:
        assert np.array_equal(a.derivs.rates[name], b.derivs.rates[name]), name
    assert np.array_equal(a.derivs.acceleration, b.derivs.acceleration)


def wait_for_second_checkpoint(proc, path, timeout=120.0) -> int:
    """Poll until the checkpoint has been rewritten once (so the run went on past a
    checkpoint); return the step count it holds."""
    first = None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"the run ended (rc {proc.returncode}) before it could be killed")
        if path.exists():
            mtime = path.stat().st_mtime_ns
            if first is None:
                first = mtime
            elif mtime != first:
                return read_checkpoint(path, "simulation")["simulation"].steps
        time.sleep(0.002)
    pytest.fail("no checkpoint appeared")


@pytest.mark.skipif(os.name != "posix", reason="SIGKILL")
def test_killed_run_resumes_bit_for_bit(tmp_path):
    path = tmp_path / "run.pkl"
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path)])
    try:
        steps_at_checkpoint = wait_for_second_checkpoint(proc, path)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert steps_at_checkpoint >= 2 * EVERY

    sim = Simulation.resume(path, progress=False)
    assert sim.steps >= steps_at_checkpoint and sim.time < T_END
    sim.run()  # continues the killed run's run(T_END, ...), checkpoints included
    assert sim.time == T_END

    reference = Simulation(eval(SCENE), progress=False).run(T_END)
    assert sim.steps == reference.steps
    assert_identical(sim, reference)


def test_checkpointing_does_not_change_the_run(tmp_path):
    scene = scenes.shock_tube(n_particles=100)
    plain = Simulation(scenes.shock_tube(n_particles=100), progress=False).run(0.02)
    with_checkpoints = Simulation(scene, progress=False).run(
        0.02, checkpoint=tmp_path / "c.pkl", checkpoint_every_steps=3
    )
    assert_identical(plain, with_checkpoints)
    assert with_checkpoints.timers.calls["checkpoint"] >= 2


def test_resume_from_checkpoint_in_process(tmp_path):
    """A saved state resumed (in the same process) and run on matches the original."""
    sim = Simulation(scenes.kepler(), progress=False)
    sim.run(max_steps=30)
    sim.save_checkpoint(tmp_path / "k.pkl")
    sim.run(2.0)
    again = Simulation.resume(tmp_path / "k.pkl").run(2.0)
    assert_identical(sim, again)


def test_bad_checkpoint_arguments(tmp_path):
    sim = Simulation(scenes.kepler(), progress=False)
    with pytest.raises(ValueError, match="exactly one of"):
        sim.run(1.0, checkpoint=tmp_path / "c.pkl")
    with pytest.raises(ValueError, match="no checkpoint path"):
        sim.run(1.0, checkpoint_every_steps=5)
    with pytest.raises(ValueError, match="checkpoint_every_steps"):
        sim.run(1.0, checkpoint=tmp_path / "c.pkl", checkpoint_every_steps=0)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        sim.run(1.0, checkpoint=tmp_path / "no" / "c.pkl", checkpoint_every_steps=5)


def test_missing_or_corrupt_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        Simulation.resume(tmp_path / "missing.pkl")
    good = tmp_path / "good.pkl"
    Simulation(scenes.kepler(), progress=False).save_checkpoint(good)
    truncated = tmp_path / "truncated.pkl"
    truncated.write_bytes(good.read_bytes()[:200])
    with pytest.raises(ValueError, match="corrupt or not a sphastro checkpoint"):
        Simulation.resume(truncated)
    garbage = tmp_path / "garbage.pkl"
    garbage.write_bytes(b"not a pickle at all")
    with pytest.raises(ValueError, match="corrupt or not a sphastro checkpoint"):
        Simulation.resume(garbage)
    other = tmp_path / "other.pkl"
    write_checkpoint(other, "collision", {})
    with pytest.raises(ValueError, match="expected 'simulation'"):
        Simulation.resume(other)


# --- sphastro collide + sphastro resume ---------------------------------------------------


@pytest.fixture(scope="module")
def tiny_planet(tmp_path_factory):
    from sphastro.cli import main

    out = tmp_path_factory.mktemp("planet")
    # 400 particles, coarse (density error ~7%) and quick: the restart is what is tested.
    argv = ["planet", "--n-particles", "400", "--tolerance", "0.1", "--no-plot"]
    assert main([*argv, "--output", str(out)]) == 0
    return out / "planet.hdf5"


def snapshot_arrays(path) -> dict[str, np.ndarray]:
    import h5py

    with h5py.File(path, "r") as f:
        return {k: f["PartType0"][k][()] for k in f["PartType0"]}


@pytest.mark.skipif(os.name != "posix", reason="SIGKILL")
def test_killed_collide_resumes_to_the_same_outputs(tiny_planet, tmp_path):
    from astropy.table import QTable

    from sphastro.cli import main

    argv = ["collide", "--target", str(tiny_planet), "--t-end", "90 min",
            "--snapshot-every", "0.75", "--no-plot"]  # fmt: skip
    killed = tmp_path / "killed"
    # --checkpoint-every 0: a checkpoint at every output time (81 of them here).
    cmd = [sys.executable, "-m", "sphastro.cli", *argv, "--checkpoint-every", "0 s"]
    proc = subprocess.Popen([*cmd, "--output", str(killed)], stdout=subprocess.DEVNULL)
    checkpoint = killed / "checkpoint.pkl"
    try:
        first = None
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            assert proc.poll() is None, "the run ended before it could be killed"
            if checkpoint.exists():
                mtime = checkpoint.stat().st_mtime_ns
                first = mtime if first is None else first
                if mtime != first:
                    break
            time.sleep(0.002)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (killed / "diagnostics.ecsv").exists()
    state = read_checkpoint(checkpoint, "collision")
    assert 0 < state["loop"]["next"] < len(state["loop"]["times"])

    assert main(["resume", str(killed)]) == 0
    assert not checkpoint.exists()  # the run is complete
    fresh = tmp_path / "fresh"
    assert main([*argv, "--output", str(fresh)]) == 0

    names = sorted(p.name for p in fresh.glob("snapshot_*.hdf5"))
    assert names == sorted(p.name for p in killed.glob("snapshot_*.hdf5")) and len(names) == 3
    for name in names:
        a, b = snapshot_arrays(fresh / name), snapshot_arrays(killed / name)
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), (name, key)
    da, db = QTable.read(fresh / "diagnostics.ecsv"), QTable.read(killed / "diagnostics.ecsv")
    assert da.colnames == db.colnames
    for col in da.colnames:
        assert np.array_equal(da[col], db[col], equal_nan=True), col


def test_resume_without_a_checkpoint_is_a_clear_error(tmp_path):
    from sphastro.cli import main

    with pytest.raises(SystemExit, match="no such checkpoint"):
        main(["resume", str(tmp_path)])
    (tmp_path / "checkpoint.pkl").write_bytes(b"\x80\x05garbage")
    with pytest.raises(SystemExit, match="corrupt or not a sphastro checkpoint"):
        main(["resume", str(tmp_path)])
