"""Re-sorting the particles during a run (``Simulation(sort=True)``): the state after a
re-sort is the state the particles would have had in the new order, and the run goes on
as it would have (to round-off)."""

import copy

import numpy as np
import pytest
from tests_helpers import full_and_resumed

import sphastro.simulation as simulation
from sphastro import Simulation
from sphastro.core.neighbours import brute_force_lists, unpack_lists
from sphastro.eos import IdealGas
from sphastro.physics import Hydrodynamics
from sphastro.physics.hydro import SKIN, ArtificialViscosity
from sphastro.scenes.evrard import evrard

#: The hydro arrays a rebuild of the lists sets afresh (at the current positions), which
#: a permutation of the old ones would not reproduce.
REBUILT = {"_x_build", "_r_build", "_h_limit"}
#: Rows, not values per particle: gravity's targets are every row (0..n-1) in any order.
ROWS = {"_targets"}


def collapse(n=300, t_end=0.8, skin=SKIN):
    """Evrard's collapse (hydro and self-gravity), with the Balsara limiter and the
    evolved density, so that every per-particle array the modules keep holds values."""
    scene = evrard(n, t_end=t_end)
    scene.physics[0] = Hydrodynamics(IdealGas(5.0 / 3.0), density_estimate="evolved",
                                     viscosity=ArtificialViscosity(balsara=True),
                                     skin=skin)  # fmt: skip
    return scene


def by_id(sim, a):
    return a[np.argsort(sim.particles.ids)]


def test_reorder_permutes_every_per_particle_array(monkeypatch):
    """After ``Simulation.reorder(order)`` every array a module keeps per particle (found
    by shape, not by the module's own list of them, so that an array added later and
    left out fails here), the derivatives and the particles' fields are the old rows in
    the new order; the hydro module's lists are rebuilt and hold every interacting pair."""
    monkeypatch.setattr(simulation, "RESORT_BUILDS", 10**9)  # no re-sort of its own
    sim = Simulation(collapse(), progress=False, time_bins=2)
    sim.run(0.3)
    n = sim.particles.n
    before = copy.deepcopy(sim)
    order = np.random.default_rng(1).permutation(n)
    sim.reorder(order)
    checked = 0
    for old, new in zip(before.modules, sim.modules, strict=True):
        for name, a in vars(old).items():
            if not (isinstance(a, np.ndarray) and a.ndim and a.shape[0] == n):
                continue
            if name in ROWS:
                np.testing.assert_array_equal(getattr(new, name), np.arange(n))
            elif name not in REBUILT:
                np.testing.assert_array_equal(getattr(new, name), a[order], err_msg=name)
                checked += 1
    assert checked >= 6  # hydro: rho_sum, shear, ones, ids; gravity: acc, pot, eps, ...
    for d_old, d_new in ((before.derivs, sim.derivs), (before._old, sim._old)):
        np.testing.assert_array_equal(d_new.acceleration, d_old.acceleration[order])
        for k in d_old.rates:
            np.testing.assert_array_equal(d_new.rates[k], d_old.rates[k][order], err_msg=k)
    for k, a in before.particles.fields.items():
        np.testing.assert_array_equal(sim.particles.fields[k], a[order], err_msg=k)
    # The new lists: every pair closer than kappa max(h_i, h_j) now, in the new rows.
    hydro = sim.modules[0]
    p = sim.particles
    start, index = unpack_lists(*hydro.neighbour_lists)
    box = sim.scene.box
    need = brute_force_lists(p.positions, hydro.kappa * p.smoothing_length, box.size,
                             box.periodic)  # fmt: skip
    assert sum(r.size for r in need) > 10 * n
    for i in range(n):
        assert np.isin(need[i], index[start[i] : start[i + 1]]).all(), i


@pytest.mark.parametrize("skin", [0.3, 0.15])
def test_resorted_run_goes_on_as_the_unsorted_one(monkeypatch, skin):
    """The collapse re-sorted after every list build ends where the one never re-sorted
    ends, particle by particle, to round-off (measured: 3e-16 of the largest value with
    skin 0.3, 6e-16 with 0.15; the bound leaves 100x for other machines' summation
    orders, and a re-sort that leaves the derivatives in the old order is off by 3e-2).
    The re-sort rebuilds the lists, so the two runs' lists differ; with the thin margin
    of 0.15 this caught two faults that made results depend on the lists (3e-5): the
    time-step limiter read every listed particle, margin included, and the h solve could
    stop at its list's limit (tests/test_density_solve.py)."""
    runs = []
    # (After every build: since the lists that fail the Verlet bound are checked directly,
    # the collapse builds them too seldom for three re-sorts every two builds.)
    for every in (10**9, 1):
        monkeypatch.setattr(simulation, "RESORT_BUILDS", every)
        sim = Simulation(collapse(skin=skin), progress=False, time_bins=2).run()
        runs.append(sim)
    plain, resorted = runs
    assert plain.resorts == 0 and resorted.resorts >= 3
    assert resorted.steps == plain.steps
    for name in ("positions", "velocities", "internal_energy", "smoothing_length"):
        a = by_id(plain, getattr(plain.particles, name))
        b = by_id(resorted, getattr(resorted.particles, name))
        assert np.abs(a - b).max() <= 1e-13 * np.abs(a).max(), name


def test_resort_restores_locality(monkeypatch):
    """A run's re-sort puts the particles back in Morton order: neighbours in the lists
    are close in memory again after the order was scrambled (the median distance in
    memory of a particle and its listed neighbours, 3000 particles)."""
    monkeypatch.setattr(simulation, "RESORT_BUILDS", 1)
    sim = Simulation(collapse(n=3000), progress=False, time_bins=2)

    def gap():
        start, index = unpack_lists(*sim.modules[0].neighbour_lists)
        rows = np.repeat(np.arange(start.size - 1), np.diff(start))
        return np.median(np.abs(index.astype(np.int64) - rows))

    sorted_gap = gap()
    sim.reorder(np.random.default_rng(2).permutation(sim.particles.n))
    scrambled = gap()
    assert scrambled > 5 * sorted_gap  # (measured: 873 against 100)
    sim.run(0.05)
    assert sim.resorts >= 1
    assert gap() <= 1.5 * sorted_gap  # (measured: 100 again)


def test_reorder_refuses_what_is_not_a_permutation():
    sim = Simulation(collapse(n=200), progress=False)
    n = sim.particles.n
    for bad in (np.arange(n - 1), np.zeros(n, dtype=int), np.arange(n) + 0.0):
        with pytest.raises(ValueError, match="order: must be a permutation"):
            sim.reorder(bad)


def test_no_resort_without_sorting_or_in_a_resumed_older_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setattr(simulation, "RESORT_BUILDS", 1)
    sim = Simulation(collapse(n=200), progress=False, sort=False).run(0.1)
    assert not sim.resort and sim.resorts == 0
    # A checkpoint keeps the setting and the count.
    sim = Simulation(collapse(n=200), progress=False).run(0.1)
    assert sim.resorts >= 1
    path = sim.save_checkpoint(tmp_path / "c.hdf5")
    back = Simulation.resume(path)
    assert back.resort and back.resorts == sim.resorts


def test_a_run_that_resorts_resumes_bit_for_bit(tmp_path, monkeypatch):
    """Checkpoints between re-sorts: the resumed run re-sorts at the same steps and ends
    on the same bits as the uninterrupted one."""
    monkeypatch.setattr(simulation, "RESORT_BUILDS", 2)
    full, resumed, (_, resorts_at) = full_and_resumed(
        lambda: Simulation(collapse(n=200), progress=False, time_bins=2), tmp_path,
        every_steps=8, stop=30)  # fmt: skip
    assert 0 < resorts_at < full.resorts
    assert (resumed.steps, resumed.resorts) == (full.steps, full.resorts)
    for name in ("positions", "velocities", "internal_energy", "smoothing_length", "ids"):
        assert np.array_equal(getattr(resumed.particles, name), getattr(full.particles, name))


def test_results_do_not_depend_on_the_lists_margin(monkeypatch):
    """The collapse with skin 0.3 and with skin 0.15 ends in the same state to
    round-off: the lists decide which pairs are searched, never what the sums give
    (measured: 3e-16 of the largest value; the bound leaves 100x for other machines'
    summation orders). With 0.15 one particle's root lay beyond its list at one step:
    the h solve then ran again from where its first try stopped, and the others' solves
    ran again from their converged h, which left the runs 3.6e-9 apart."""
    monkeypatch.setattr(simulation, "RESORT_BUILDS", 10**9)
    ends = [Simulation(collapse(skin=skin), progress=False, time_bins=2).run()
            for skin in (0.3, 0.15)]  # fmt: skip
    first, other = ends
    assert other.steps == first.steps
    for name in ("positions", "velocities", "internal_energy", "smoothing_length"):
        a = by_id(first, getattr(first.particles, name))
        b = by_id(other, getattr(other.particles, name))
        assert np.abs(a - b).max() <= 1e-13 * np.abs(a).max(), name
