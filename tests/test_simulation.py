"""The loop evaluates exactly the scene's physics modules, and records what each cost."""

import astropy.units as u
import numpy as np
import pytest

from sphastro import Damping, Particles, Scene, Simulation, UnitSystem, scenes
from sphastro.physics import Hydrodynamics


def test_a_module_not_in_the_scene_is_never_called(monkeypatch):
    calls = []
    monkeypatch.setattr(Damping, "compute", lambda self, *a: calls.append("damping"))
    sim = Simulation(scenes.shock_tube(n_particles=100, t_end=0.01), progress=False).run()
    assert calls == []
    timers = sim.metadata()["timers"]
    assert "damping" not in timers
    assert timers["hydro"]["calls"] == sim.steps + 1  # one evaluation per step + initial
    assert timers["hydro/neighbour_search"]["calls"] >= 1
    assert sim.metadata()["physics"] == ["hydro"]


def test_a_scene_without_hydro_never_searches_for_neighbours(monkeypatch):
    """Damping alone: no neighbour search, no density; velocities decay as exp(-t/tau)."""
    from sphastro.physics import hydro as hydro_module

    def forbidden(*a, **k):
        raise AssertionError("neighbour search called in a scene without hydrodynamics")

    monkeypatch.setattr(hydro_module, "neighbour_lists", forbidden)
    rng = np.random.default_rng(0)
    x = rng.random((50, 3))
    v = rng.normal(size=(50, 3))
    tau = 0.3
    scene = Scene(
        Particles(x, v.copy(), masses=1.0),
        [Damping(tau)],
        UnitSystem.dimensionless(),
        t_end=1.0,
    )
    sim = Simulation(scene, progress=False).run()
    assert set(sim.metadata()["timers"]) == {"damping", "integration"}
    # The predictor-corrector KDK evaluates velocity-dependent forces at the predicted
    # velocity and reuses them for the next half kick, so on dv/dt = -v/tau its global
    # error is ~0.4 (dt/tau)^2 t/tau: 1.4% at dt = 0.1 tau, t = 3.3 tau. Bound: 2%.
    # (Undamped velocities would be off by a factor e^3.3 = 28.)
    # The simulation may reorder particles (spatial sort); ids keep their identity.
    v_start = v[sim.particles.ids]
    np.testing.assert_allclose(sim.particles.velocities, v_start * np.exp(-1.0 / tau), rtol=2e-2)


def test_module_timers_are_in_the_output_metadata():
    sim = Simulation(scenes.shock_tube(n_particles=100, t_end=0.01), progress=False).run()
    meta = scenes.results_table(sim).meta["run"]
    for name in ("hydro", "hydro/density", "hydro/forces", "hydro/neighbour_search",
                 "integration"):  # fmt: skip
        assert meta["timers"][name]["calls"] > 0
        assert meta["timers"][name]["wall_time"].to_value(u.s) >= 0
    assert meta["module_parameters"]["hydro"]["kernel"] == "cubic"


def test_scene_validation():
    p = Particles(np.zeros((2, 1)) + [[0.0], [1.0]], np.zeros((2, 1)), masses=1.0)
    with pytest.raises(ValueError, match="physics"):
        Scene(p, [], UnitSystem.dimensionless())
    from sphastro import IdealGas

    with pytest.raises(ValueError, match="twice"):
        Scene(p, [Damping(1.0), Damping(2.0)], UnitSystem.dimensionless())
    with pytest.raises(ValueError, match="hydrodynamics needs at least two"):
        Simulation(Scene(Particles([[0.0]], [[0.0]], masses=1.0),
                         [Hydrodynamics(IdealGas(1.4))], UnitSystem.dimensionless()))  # fmt: skip
    with pytest.raises(ValueError, match="timescale"):
        Damping(-1.0)


def test_run_validates_t_end():
    sim = Simulation(scenes.shock_tube(n_particles=50, t_end=0.01), progress=False)
    with pytest.raises(ValueError, match="t_end"):
        sim.run(np.nan)
    with pytest.raises(ValueError, match="t_end"):
        sim.run(-1.0)


def test_uniform_gas_stays_at_rest_in_2d_and_3d():
    """A periodic lattice of uniform gas is an exact equilibrium of the SPH equations in
    any dimension: accelerations vanish to round-off and the density is uniform."""
    from sphastro import Box, IdealGas

    for dim in (2, 3):
        n1 = 12
        g = (np.arange(n1) + 0.5) / n1
        x = np.stack(np.meshgrid(*([g] * dim), indexing="ij"), -1).reshape(-1, dim)
        p = Particles(x, np.zeros_like(x), masses=1.0 / len(x), internal_energy=1.0)
        scene = Scene(p, [Hydrodynamics(IdealGas(5 / 3))], UnitSystem.dimensionless(),
                      box=Box.periodic_box(np.zeros(dim), np.ones(dim)))  # fmt: skip
        sim = Simulation(scene, progress=False)
        rho = sim.particles.fields["density"]
        assert np.allclose(rho, 1.0, rtol=2e-2)  # the SPH sum on a lattice: ~1% of 1
        assert np.ptp(rho) < 1e-10
        assert np.abs(sim.derivs.acceleration).max() < 1e-10


def test_a_cold_numba_cache_is_announced_once(tmp_path, monkeypatch, caplog):
    """With an empty cache directory the first check warns (so that compiling is not
    mistaken for a hang); the second in the same process says nothing."""
    import logging

    from sphastro import _cache as simulation

    monkeypatch.setattr(simulation, "_CHECKED", False)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    with caplog.at_level(logging.WARNING, logger="sphastro"):
        assert simulation.warn_if_cold_cache() is True
        assert simulation.warn_if_cold_cache() is False
    assert sum("compiling the Numba kernels" in r.getMessage() for r in caplog.records) == 1
    (tmp_path / "x.nbi").write_bytes(b"")
    monkeypatch.setattr(simulation, "_CHECKED", False)
    assert simulation.warn_if_cold_cache() is False


def test_a_fresh_install_announces_compilation_on_import(tmp_path):
    """Where a user meets it: a process with an empty Numba cache says so when sphastro
    is imported (some kernels compile at import, so a later check would come too late)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", "import sphastro"], env=env,
                         capture_output=True, text=True, timeout=300, check=True)  # fmt: skip
    assert "compiling the Numba kernels" in out.stderr
    again = subprocess.run([sys.executable, "-c", "import sphastro"], env=env,
                           capture_output=True, text=True, timeout=300, check=True)  # fmt: skip
    assert "compiling" not in again.stderr
