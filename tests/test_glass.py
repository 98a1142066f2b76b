"""Glass initial conditions: uniform density without the layers of a lattice."""

import numpy as np
import pytest

from sphastro.scenes.glass import glass


def test_glass_has_uniform_density_and_no_close_pairs():
    x = glass(512, seed=3)
    assert x.shape == (512, 3)
    assert np.all((x >= 0) & (x < 1))

    # Nearest-neighbour distances in units of the mean spacing: the random start has
    # close pairs (measured: 5th percentile 0.24, minimum 0.07); the glass pushes them
    # apart (5th percentile 0.42, minimum 0.27).
    def nearest(p):
        d = p[:, None, :] - p[None, :, :]
        d -= np.round(d)
        r = np.sqrt((d**2).sum(-1)) + np.eye(len(p))
        return r.min(axis=1) * len(p) ** (1 / 3)

    start = nearest(np.random.default_rng(3).random((512, 3)))
    relaxed = nearest(x)
    assert np.percentile(relaxed, 5) > 0.35 > np.percentile(start, 5)
    assert relaxed.min() > 2 * start.min()
    # No layers: an 8^3 lattice has 8 distinct x values; the glass's are spread out (512
    # values in 1000 bins of width 1e-3 fill ~400 of them; measured 392).
    assert len(np.unique(np.round(x[:, 0], 3))) > 300


def test_glass_is_cached_and_copied():
    a = glass(512, seed=3)
    a[:] = -1
    assert np.all(glass(512, seed=3) >= 0)


def test_bad_glass_arguments():
    with pytest.raises(ValueError, match="dim"):
        glass(512, dim=1)
    with pytest.raises(ValueError, match="n"):
        glass(10)


def test_widened_search_stops_at_half_a_small_periodic_box():
    """512 random particles in the unit box with a small search margin (skin 0.15): h
    grows past the first lists and the widened search (1.5 times the last radius) would
    pass half the box. It stops there (hydro's widening is capped) instead of the search
    refusing the box (which it did for ``shock_tube_3d``'s 512-particle glass tile)."""
    from sphastro import Box, IdealGas, Particles, Scene, Simulation, UnitSystem
    from sphastro.physics import Hydrodynamics

    x = np.random.default_rng(0).random((512, 3))
    particles = Particles(x, np.zeros_like(x), masses=1.0 / 512, internal_energy=1.0)
    box = Box.periodic_box(np.zeros(3), np.ones(3))
    scene = Scene(particles, [Hydrodynamics(IdealGas(5.0 / 3.0), skin=0.15)],
                  UnitSystem.dimensionless(), box=box)  # fmt: skip
    sim = Simulation(scene, progress=False)
    hydro = sim.modules[0]
    assert hydro.list_builds >= 2  # (the widening happened)
    assert np.all(np.isfinite(sim.particles.fields["density"]))
