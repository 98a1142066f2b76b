"""Checkpoint and restart: a run killed with SIGKILL and resumed ends bit-for-bit where an
uninterrupted run ends."""

import os
import pickle
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from astropy.table import QTable

from sphastro import Simulation, scenes
from sphastro.io.checkpoint import read_checkpoint
from sphastro.outputs import Checkpoints
from sphastro.scenes.evrard import evrard

# A 1D shock tube: hydro with Verlet lists, an evolving viscosity switch and clipped last
# steps, i.e. every piece of state a restart could lose. t = 0.06 is ~200 steps.
N, T_END, EVERY = 200, 0.06, 20
SCENE = f"scenes.shock_tube(n_particles={N})"

CHILD = f"""
import sys
from sphastro import Simulation, scenes
from sphastro.outputs import Checkpoints
from sphastro.scenes.evrard import evrard
sim = Simulation({SCENE}, progress=False)
sim.run({T_END}, outputs=[Checkpoints(sys.argv[1], every_steps={EVERY})])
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


def wait_for_second_checkpoint(proc, path, timeout=900.0) -> int:
    """Poll until the checkpoint has been rewritten once (so the run went on past a
    checkpoint); return the step count it holds. The timeout only guards against a hang:
    a slow machine, or a kernel the child still has to compile, must not fail the test
    (CI's 2-core machine once needed more than 120 s)."""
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
                return read_checkpoint(path).steps
        time.sleep(0.002)
    pytest.fail("no checkpoint appeared")


@pytest.mark.skipif(os.name != "posix", reason="SIGKILL")
def test_killed_run_resumes_bit_for_bit(tmp_path):
    # The uninterrupted run first: it compiles (and caches) every kernel the child needs,
    # so the child starts from a warm Numba cache even on a clean clone.
    reference = Simulation(eval(SCENE), progress=False).run(T_END)

    path = tmp_path / "run.hdf5"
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
    assert sim.steps == reference.steps
    assert_identical(sim, reference)


def test_checkpointing_does_not_change_the_run(tmp_path):
    scene = scenes.shock_tube(n_particles=100)
    plain = Simulation(scenes.shock_tube(n_particles=100), progress=False).run(0.02)
    with_checkpoints = Simulation(scene, progress=False).run(
        0.02, outputs=[Checkpoints(tmp_path / "c.hdf5", every_steps=3)]
    )
    assert_identical(plain, with_checkpoints)
    assert with_checkpoints.timers.calls["checkpoint"] >= 2


def test_resume_from_checkpoint_in_process(tmp_path):
    """A saved state resumed (in the same process) and run on matches the original."""
    sim = Simulation(scenes.kepler(), progress=False)
    sim.run(max_steps=30)
    sim.save_checkpoint(tmp_path / "k.hdf5")
    sim.run(2.0)
    again = Simulation.resume(tmp_path / "k.hdf5").run(2.0)
    assert_identical(sim, again)


def test_individual_steps_and_outputs_resume_bit_for_bit(tmp_path):
    """A self-gravitating run with individual time steps, checkpointed between cycles
    with snapshots and diagnostics in flight, resumes to the same particles and rows."""
    from sphastro.outputs import Diagnostics, Snapshots

    def run(directory, stop=None):
        sim = Simulation(evrard(200, t_end=0.8), progress=False, time_bins=2)
        outputs = [Diagnostics(directory / "d.ecsv", every=0.1),
                   Snapshots(directory, every=0.4),
                   Checkpoints(directory / "c.hdf5", every_steps=8)]  # fmt: skip
        return sim.run(outputs=outputs, max_steps=stop), outputs

    full, full_out = run(tmp_path / "a")
    (tmp_path / "b").mkdir()
    part, _ = run(tmp_path / "b", stop=20)
    assert 0 < part.steps < full.steps
    resumed = Simulation.resume(tmp_path / "b" / "c.hdf5")
    assert 0 < resumed.steps < part.steps  # the last checkpoint before the stop
    resumed._run["max_steps"] = None  # carry on to the end this time
    resumed.run()
    assert_identical(resumed, full)
    a = QTable.read(tmp_path / "a" / "d.ecsv")
    b = QTable.read(tmp_path / "b" / "d.ecsv")
    for col in a.colnames:
        if col != "wall_time":
            assert np.array_equal(a[col], b[col]), col
    assert sorted(p.name for p in (tmp_path / "b").glob("snapshot_*")) == [
        f"snapshot_{k:04d}.hdf5" for k in range(3)
    ]


def test_a_moved_run_directory_resumes_there(tmp_path):
    """Output paths are stored relative to the checkpoint: a copied run directory resumes
    into the copy and never writes into the original."""
    from sphastro.outputs import Diagnostics, Snapshots

    run = tmp_path / "run"
    sim = Simulation(scenes.shock_tube(n_particles=100), progress=False)
    sim.run(0.02, outputs=[Snapshots(run, every=0.01), Diagnostics(run / "d.ecsv", every=0.005),
                           Checkpoints(run / "c.hdf5", every_steps=10)], max_steps=25)  # fmt: skip
    copy = tmp_path / "copy"
    shutil.copytree(run, copy)
    shutil.rmtree(run)
    resumed = Simulation.resume(copy / "c.hdf5")
    resumed._run["max_steps"] = None
    resumed.run()
    assert not run.exists()
    assert (copy / "snapshot_0002.hdf5").exists()
    assert len(QTable.read(copy / "d.ecsv")) == 5


def test_bad_checkpoint_arguments(tmp_path):
    with pytest.raises(ValueError, match="every_steps"):
        Checkpoints(tmp_path / "c.hdf5", every_steps=0)
    with pytest.raises(TypeError, match="every_wall"):
        Checkpoints(tmp_path / "c.hdf5", every_wall=5.0)
    sim = Simulation(scenes.kepler(), progress=False)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        sim.run(1.0, outputs=[Checkpoints(tmp_path / "no" / "c.hdf5", every_steps=5)])


def test_missing_or_corrupt_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such checkpoint"):
        Simulation.resume(tmp_path / "missing.hdf5")
    good = tmp_path / "good.hdf5"
    Simulation(scenes.kepler(), progress=False).save_checkpoint(good)
    truncated = tmp_path / "truncated.hdf5"
    truncated.write_bytes(good.read_bytes()[:2000])
    with pytest.raises(ValueError, match="corrupt or truncated"):
        Simulation.resume(truncated)
    garbage = tmp_path / "garbage.hdf5"
    garbage.write_bytes(b"not a checkpoint at all")
    with pytest.raises(ValueError, match="not a sphastro checkpoint"):
        Simulation.resume(garbage)
    other = tmp_path / "other.hdf5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something else"
    with pytest.raises(ValueError, match="not a sphastro checkpoint"):
        Simulation.resume(other)
    old = tmp_path / "old.hdf5"
    shutil.copy(good, old)
    with h5py.File(old, "a") as f:
        f.attrs["format_version"] = 1
    with pytest.raises(ValueError, match="format 1"):
        Simulation.resume(old)
    incomplete = tmp_path / "incomplete.hdf5"
    shutil.copy(good, incomplete)
    with h5py.File(incomplete, "a") as f:
        del f["particles"]
    with pytest.raises(ValueError, match="incomplete checkpoint"):
        Simulation.resume(incomplete)


class _Payload:
    """Unpickling this runs code: it creates a file."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_pickle_is_refused_and_nothing_in_it_runs(tmp_path):
    """Checkpoints are data: a pickle (the old format, or a crafted file) is refused
    before anything in it is read, so the code it carries never runs."""
    marker = tmp_path / "pwned"
    evil = tmp_path / "checkpoint.hdf5"
    evil.write_bytes(pickle.dumps(_Payload(marker)))
    pickle.loads(evil.read_bytes())  # the payload works when unpickled...
    assert marker.exists()
    marker.unlink()
    with pytest.raises(ValueError, match="not a sphastro checkpoint"):
        Simulation.resume(evil)
    assert not marker.exists()  # ...and sphastro never unpickled it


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
    from sphastro.cli import main

    argv = ["collide", "--target", str(tiny_planet), "--t-end", "90 min",
            "--snapshot-every", "45 min", "--no-plot"]  # fmt: skip
    # The uninterrupted run first: it compiles (and caches) what the child needs.
    fresh = tmp_path / "fresh"
    assert main([*argv, "--output", str(fresh)]) == 0
    killed = tmp_path / "killed"
    # --checkpoint-every 0: a checkpoint at every output time (81 of them here).
    cmd = [sys.executable, "-m", "sphastro.cli", *argv, "--checkpoint-every", "0 s"]
    proc = subprocess.Popen([*cmd, "--output", str(killed)], stdout=subprocess.DEVNULL)
    try:
        wait_for_second_checkpoint(proc, killed / "checkpoint.hdf5")
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    # The diagnostics table is rewritten (atomically) at every row: a killed run leaves a
    # readable table of the rows so far.
    partial = QTable.read(killed / "diagnostics.ecsv")
    assert 0 < len(partial) < 81
    checkpoint = killed / "checkpoint.hdf5"
    state = read_checkpoint(checkpoint)
    assert 0 < state.t < state._run["t_end"]

    assert main(["resume", str(killed)]) == 0
    assert not checkpoint.exists()  # the run is complete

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
        if col != "wall_time":
            assert np.array_equal(da[col], db[col], equal_nan=True), col


def test_resume_without_a_checkpoint_is_a_clear_error(tmp_path):
    from sphastro.cli import main

    with pytest.raises(SystemExit, match="no such checkpoint"):
        main(["resume", str(tmp_path)])
    (tmp_path / "checkpoint.hdf5").write_bytes(b"\x80\x05garbage")
    with pytest.raises(SystemExit, match="not a sphastro checkpoint"):
        main(["resume", str(tmp_path)])


def test_resume_collision_calls_on_resume_first_and_keeps_what_it_records(tmp_path, tiny_planet):
    """``resume_collision(..., on_resume=f)`` calls ``f`` once with the simulation as the
    checkpoint left it, before any step, and what ``f`` records in the scene's
    parameters is in the checkpoints written after it (what benchmarks/impact.py counts
    its pieces with)."""
    import astropy.units as u

    from sphastro.runs import CHECKPOINT_NAME, collision_outputs, resume_collision
    from sphastro.scenes import Planet, collision

    body = Planet.read(tiny_planet)
    scene = collision(body, body, velocity=2.0, separation=1.2, t_end=0.5 * u.h)
    outputs = collision_outputs(scene, output=tmp_path, n_maps=0, diagnostics_every=0.05 * u.h,
                                checkpoint_every=0 * u.s)  # fmt: skip
    stopped = Simulation(scene, progress=False, time_bins=2).run(outputs=outputs, max_steps=4)
    calls = []

    def on_resume(sim):
        calls.append(sim.steps)
        sim._run["max_steps"] = None  # carry on to the end this time
        sim.scene.parameters["pieces"] = 2

    path = tmp_path / CHECKPOINT_NAME
    last = read_checkpoint(path).steps  # (checkpoints come between cycles of steps)
    assert 0 < last <= stopped.steps
    run = resume_collision(path, progress=False, on_resume=on_resume)
    assert calls == [last]
    assert run.simulation.steps > stopped.steps
    assert run.simulation.t == pytest.approx(float(scene.t_end_code))
    assert read_checkpoint(path).scene.parameters["pieces"] == 2
