"""Individual (block) time steps: ``Simulation(time_bins=K)``.

Checked against one global step on problems with an exact answer or a conserved
quantity: Sedov's blast (a 10^6 contrast in internal energy, where the steps of the hot
centre and the cold outside differ by more than 2^4 and the time-step limiter must wake
the gas ahead of the shock), Sod's tube (all particles on similar steps), a gas at rest,
and a checkpoint taken between cycles.
"""

import numpy as np
import pytest

import sphastro.timebins as timebins
from sphastro import Simulation, scenes
from sphastro.core.neighbours import neighbour_lists, unpack_lists
from sphastro.physics import Viscosity
from sphastro.reference import sedov
from sphastro.scenes.sedov import sedov as sedov_scene
from sphastro.scenes.sedov import shock_radius
from sphastro.timebins import BlockSteps, _pow2_floor


def test_pow2_floor_is_the_largest_power_of_two_not_above():
    got = _pow2_floor(np.array([0.3, 1.0, 1.99, 2.0, 7.999, 8.0, 1000.0]))
    assert got.tolist() == [1, 1, 1, 2, 4, 8, 512]
    assert got.dtype == np.int64


@pytest.mark.parametrize("bad", [-1, 11, 1.5, True, "3"])
def test_time_bins_must_be_a_small_integer(bad):
    with pytest.raises(ValueError, match="time_bins"):
        Simulation(scenes.shock_tube(n_particles=100), progress=False, time_bins=bad)


def test_a_module_without_individual_steps_is_refused_by_name():
    # The physical-viscosity module computes every row; it cannot run on a subset.
    scene = scenes.shock_tube(n_particles=100)
    scene.physics.append(Viscosity(kinematic=1e-3))
    with pytest.raises(ValueError, match="viscosity"):
        Simulation(scene, progress=False, time_bins=2)


def _sedov(time_bins, t_end=0.05):
    sim = Simulation(sedov_scene(16, t_end=t_end), progress=False, time_bins=time_bins)
    radii = []
    for t in (0.75 * t_end, t_end):
        sim.run(t)
        assert sim.time == t  # cycles land on the requested times
        radii.append(shock_radius(sim.particles) / float(sedov.shock_radius(t)) - 1)
    return sim, radii


@pytest.fixture(scope="module")
def sedov_global():
    return _sedov(0)


def test_sedov_with_individual_steps_matches_the_global_step(sedov_global):
    """Measured (16^3, K = 4): shock radius -1.66% / -1.49% against -1.67% / -1.50%
    with one global step; |dE/E| 2.1e-3 against 2.0e-3."""
    glob, r_glob = sedov_global
    sim, radii = _sedov(4)
    assert np.all(np.isfinite(sim.particles.positions))
    assert np.all(sim.particles.internal_energy > 0)
    for r, rg in zip(radii, r_glob, strict=True):
        # The 5% bound on the radius, and within 0.3% of the global step's.
        assert abs(r) < 0.05 and abs(r - rg) < 3e-3, (radii, r_glob)
    # Energy: the same order as one global step's leapfrog error (2e-3), below 1%.
    assert sim.conservation()["energy_relative_change"] < 1e-2
    assert sim.conservation()["momentum_change"] < 1e-10
    assert sim.bin_underflows == 0
    # Steps of the cold gas are up to 16 times those of the hot centre: each step
    # evaluates a fraction of the particles (measured 28%).
    assert sim.particle_updates < 0.5 * sim.steps * sim.particles.n
    # Every particle step is counted once, by the criterion that set its limit: the
    # blast's rising u sets most (measured 57% hydro/energy, 43% hydro/courant); with one
    # global step, the module that set the step, once per particle.
    assert sum(sim.step_limits.values()) == sim.particle_updates
    assert set(sim.step_limits) == {"hydro/courant", "hydro/energy"}
    assert glob.step_limits == {"hydro": glob.steps * glob.particles.n}


def _kernel_pairs(sim):
    """The pairs (i, j) closer than kappa max(h_i, h_j) now, from a fresh search at the
    current positions (not from the run's lists, whose completeness is what
    test_lists_checked_directly_still_hold_every_pair_of_the_particles_due checks;
    minimum image on periodic axes)."""
    hydro = sim.modules[0]
    x, h, box = sim.particles.positions, sim.particles.smoothing_length, sim.ctx.box
    lo, size = box.search_box(x)
    start, idx = unpack_lists(*neighbour_lists(x, hydro.kappa * h, lo, size, box.periodic))
    rows = np.repeat(np.arange(start.size - 1), np.diff(start))
    return rows, idx


def _limiter_holds(sim, start, planned, end, now):
    """Saitoh & Makino's condition, from the kernel neighbours and the steps as planned
    before the limiter acted: every particle's step is within 4x the shortest among its
    kernel neighbours, or it now ends by the next tick aligned for that step (woken
    up)."""
    rows, idx = _kernel_pairs(sim)
    nb_min = (planned - start).copy()
    np.minimum.at(nb_min, rows, (planned - start)[idx])
    allowed = timebins._pow2_floor(4 * nb_min)
    ok = (end - start <= allowed) | (end <= (now // allowed + 1) * allowed)
    return bool(ok.all())


def _check_limiter(monkeypatch, ratio):
    """Run Sedov with K = 4 and the limiter's ratio set to ``ratio``, checking the
    condition (for ratio 4) after every sub-step; return (all held, wake-ups seen)."""
    monkeypatch.setattr(timebins, "LIMITER_RATIO", ratio)
    original = BlockSteps._limit_and_wake
    seen = {"held": True, "woken": 0}

    def checked(self, sim, start, end, now, active, tick):
        before = end.copy()
        original(self, sim, start, end, now, active, tick)
        seen["woken"] += int(np.count_nonzero((end != before) & ~active))
        seen["held"] &= _limiter_holds(sim, start, before, end, now)

    monkeypatch.setattr(BlockSteps, "_limit_and_wake", checked)
    _sedov(4, t_end=0.02)
    return seen["held"], seen["woken"]


def test_the_limiter_keeps_every_step_within_4x_of_its_neighbours(monkeypatch):
    held, woken = _check_limiter(monkeypatch, 4)
    assert held
    assert woken > 0  # the wake-ups were exercised, not only the caps


def test_the_limiter_check_fails_without_the_limiter(monkeypatch):
    """The check above is not vacuous: with the limiter off, steps more than 4x longer
    than a neighbour's occur in Sedov's blast."""
    held, woken = _check_limiter(monkeypatch, 10**9)
    assert not held and woken == 0


def test_sod_with_individual_steps_keeps_its_accuracy():
    glob = scenes.results_table(
        Simulation(scenes.shock_tube(n_particles=1000), progress=False).run()
    )
    sim = Simulation(scenes.shock_tube(n_particles=1000), progress=False, time_bins=3).run()
    table = scenes.results_table(sim)
    for q in ("L1_density", "L1_velocity", "L1_pressure"):
        # Steps differ by at most ~2x across the tube; the errors are those of the
        # discretisation in space (measured within 3% of the global step's).
        assert table.meta[q] == pytest.approx(glob.meta[q], rel=0.1), q
    assert abs(table.meta["momentum_change"]) < 1e-12
    # Energy: measured 6.2e-5, against 4.1e-7 with one global step. A pair's exchange is
    # integrated on two different steps, so the scheme is no longer time-symmetric and
    # its energy error is far above the leapfrog's; 1e-4 bounds that measured level.
    assert table.meta["energy_relative_change"] < 1e-4


def test_a_uniform_gas_stays_at_rest_with_individual_steps():
    sim = Simulation(scenes.shock_tube(n_particles=200, left=(1.0, 0.0, 1.0),
                                       right=(1.0, 0.0, 1.0)),
                     progress=False, time_bins=3)  # fmt: skip
    sim.run(0.05)
    assert np.abs(sim.particles.velocities).max() < 1e-12


def test_a_checkpoint_between_cycles_resumes_bit_for_bit(tmp_path):
    def scene():
        return sedov_scene(10, t_end=0.02)

    ref = Simulation(scene(), progress=False, time_bins=3).run()
    sim = Simulation(scene(), progress=False, time_bins=3)
    sim.run(max_steps=5)  # stops at the end of the cycle that passes 5 steps
    assert 0 < sim.time < 0.02
    path = sim.save_checkpoint(tmp_path / "ck.pkl")
    back = Simulation.resume(path).run(0.02)
    assert back.time == ref.time
    assert np.array_equal(back.particles.positions, ref.particles.positions)
    assert back.particle_updates == ref.particle_updates
    assert back.step_limits == ref.step_limits


def test_a_nan_time_step_mid_cycle_stops_the_run(monkeypatch):
    """A particle whose limit turns NaN (a blown-up state) must stop the run with a clear
    error, not be given a zero-length step (which would loop for ever)."""
    sim = Simulation(sedov_scene(10, t_end=0.01), progress=False, time_bins=3)
    original = Simulation.particle_timesteps
    calls = {"n": 0}

    def poisoned(self):
        dt = original(self)
        calls["n"] += 1
        if calls["n"] > 2:
            dt[0] = np.nan
        return dt

    monkeypatch.setattr(Simulation, "particle_timesteps", poisoned)
    with pytest.raises(RuntimeError, match="unstable"):
        sim.run()


def test_each_particle_limit_is_the_least_criterion_and_names_the_first_that_gives_it():
    """Simulation.particle_timesteps folds the criteria in one at a time (not a stack of
    them all, for memory): its limits and the criterion counted for each particle must be
    a stack's minimum and first argmin, recomputed here from each criterion on its own;
    a NaN limit wins (the scheduler stops the run on it) and a particle no criterion limits
    is "unlimited"."""
    sim = Simulation(sedov_scene(10, t_end=0.01), progress=False, time_bins=3)
    hydro = sim.modules[0]
    p, derivs, ctx = sim.particles, sim.derivs, sim.ctx
    courant = hydro.timestep_limits(p, derivs, ctx)["hydro/courant"]
    # Ties and special values: particle 1's energy limit equals its Courant limit (the
    # first criterion counts), 2's Courant limit is NaN (its acceleration limit, before
    # it, a number), 3's limits are all inf.
    rates = derivs.rates["internal_energy"]
    rates[1] = hydro.energy_factor * p.internal_energy[1] / courant[1]
    p.fields["v_sig"][2] = np.nan
    rates[3] = 0.0
    p.fields["v_sig"][3] = 0.0
    p.smoothing_length[3] = 1.0
    derivs.acceleration[3] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        limits = {"acceleration": np.full(p.n, np.inf)}
        a = np.sqrt(np.sum(derivs.acceleration**2, axis=1))
        ok = a > 0
        limits["acceleration"][ok] = sim.acceleration_factor * np.sqrt(
            p.smoothing_length[ok] / a[ok])  # fmt: skip
        limits.update(hydro.timestep_limits(p, derivs, ctx))
        stack = np.vstack(list(limits.values()))
        dt = sim.particle_timesteps()
    names, which = sim._limiter
    assert names == (*limits, "unlimited")
    np.testing.assert_array_equal(dt, stack.min(axis=0))  # (NaN where any is NaN)
    expected = np.where(np.isinf(stack.min(axis=0)), len(limits), np.argmin(stack, axis=0))
    np.testing.assert_array_equal(which, expected)
    assert np.isnan(dt[2]) and names[which[2]] == "hydro/courant"
    assert names[which[1]] == "hydro/courant" and names[which[3]] == "unlimited"
    # The criteria differ between particles here, or the test would not tell them apart.
    assert len(set(which.tolist())) >= 3


def test_lists_checked_directly_still_hold_every_pair_of_the_particles_due(
    tiny_planet, monkeypatch
):
    """Lists whose failing particles pass the direct check (Hydrodynamics._failures_checked)
    are kept; checked at every force evaluation of a small collision through contact
    against a fresh search: every pair of a particle due closer than kappa max(h_i, h_j)
    is listed. The lists were kept so on 30 of 125 evaluations (measured); with the
    check replaced by "every list holds", pairs go missing (1004 at 6 evaluations)."""
    import astropy.units as u

    import sphastro.physics.hydro as hydro_mod
    from sphastro.scenes import collision

    scene = collision(tiny_planet, tiny_planet, velocity=2.0, separation=1.2,
                      impact_parameter=0.3)  # fmt: skip
    sim = Simulation(scene, progress=False, time_bins=3)
    seen = {"evaluations": 0, "kept": 0, "missing": 0}
    check = hydro_mod.Hydrodynamics._failures_checked

    def counted(self, *args):
        kept = check(self, *args)
        seen["kept"] += bool(kept)
        return kept

    forces = hydro_mod.forces

    def checked(*args, parallel):
        x, h, start, words, kappa, active = args[0], args[4], args[10], args[11], args[16], args[23]
        n = x.shape[0]
        lo, size = sim.ctx.box.search_box(x)
        want_start, want = unpack_lists(*neighbour_lists(x, kappa * h, lo, size,
                                                         sim.ctx.box.periodic))  # fmt: skip
        have_start, have = unpack_lists(start, words)
        want_rows = np.repeat(np.arange(n), np.diff(want_start))
        have_rows = np.repeat(np.arange(n), np.diff(have_start))
        due = active[want_rows]
        needed = want_rows[due] * n + want[due]
        seen["missing"] += int(np.count_nonzero(~np.isin(needed, have_rows * n + have)))
        seen["evaluations"] += 1
        return forces(*args, parallel=parallel)

    monkeypatch.setattr(hydro_mod, "forces", checked)
    monkeypatch.setattr(hydro_mod.Hydrodynamics, "_failures_checked", counted)
    sim.run(scene.parameters["contact_time"] + 1.0 * u.h)
    assert seen["evaluations"] > 100
    assert seen["missing"] == 0
    assert seen["kept"] > 0
    # The run's counts (its metadata) say the same: every build has one cause, and the
    # evaluations kept by the checks are those counted here.
    hydro = sim.ctx.provider("neighbour_lists")
    stats = sim.metadata()["neighbour_lists"]
    assert stats["kept_by_checks"] == seen["kept"] == hydro.lists_kept_by_checks
    assert stats["builds"] == hydro.list_builds == sum(hydro.list_causes.values())
    assert stats["builds_first"] == 1
    assert stats["builds_bound"] > 0


def test_list_builds_by_cause_without_the_checks(tiny_planet, monkeypatch):
    """With CHECK_FRACTION 0 (the bound alone), no list is kept by a check and no build is
    a check's: every build after the first is the bound's (or a solve's, a re-sort's),
    and a checkpoint's state carries the counts."""

    import sphastro.physics.hydro as hydro_mod
    from sphastro.scenes import collision

    monkeypatch.setattr(hydro_mod, "CHECK_FRACTION", 0.0)
    scene = collision(tiny_planet, tiny_planet, velocity=2.0, separation=1.2,
                      impact_parameter=0.3)  # fmt: skip
    sim = Simulation(scene, progress=False, time_bins=3)
    sim.run(scene.parameters["contact_time"])
    hydro = sim.ctx.provider("neighbour_lists")
    causes = hydro.list_causes
    assert hydro.lists_kept_by_checks == 0 and causes["check"] == 0
    assert causes["bound"] > 0
    assert sum(causes.values()) == hydro.list_builds
    state = hydro.state()
    fresh = type(hydro)(eos=hydro.eos)
    fresh.load_state(state)
    assert fresh.list_causes == causes and fresh.lists_kept_by_checks == 0
