"""Sod's shock tube and Toro's Riemann problems against the exact solution."""

import numpy as np
import pytest

from sphastro import Simulation, scenes
from sphastro.scenes.sod import L1_HALF_WIDTH


@pytest.fixture(scope="module")
def sod_1000():
    sim = Simulation(scenes.shock_tube(n_particles=1000), progress=False).run()
    return sim, scenes.results_table(sim)


def test_sod_at_n1000_meets_the_l1_targets(sod_1000):
    """Issue 2's targets at N = 1000, t = 0.2 (SWIFT SPHENIX gets 2.31e-3 / 7.6e-3 /
    2.55e-3 on the same measure). Measured: 2.18e-3 / 4.07e-3 / 1.86e-3."""
    _, table = sod_1000
    assert table.meta["L1_density"] <= 2.3e-3
    assert table.meta["L1_velocity"] <= 6e-3
    assert table.meta["L1_pressure"] <= 2.5e-3


def test_sod_conserves_energy_and_momentum(sod_1000):
    sim, table = sod_1000
    # The periodic domain has no boundary forces: momentum is conserved to round-off
    # (sum of ~1500 terms of order 1e-3, so ~1e-16).
    assert abs(table.meta["momentum_change"]) < 1e-13
    # Energy: the spatial terms are exactly antisymmetric; the KDK leapfrog with variable
    # steps and velocity-dependent viscosity leaves a second-order error (measured 4.1e-7;
    # bound 2.5x that, the run is deterministic; a viscous force doubled without its
    # heating fails it, checked by that mutation).
    assert table.meta["energy_relative_change"] < 1e-6
    assert np.isclose(sim.time, 0.2, rtol=1e-12)


def test_the_table_has_the_documented_columns_and_meta(sod_1000):
    _, table = sod_1000
    columns = ["x", "density", "velocity", "pressure", "internal_energy", "smoothing_length"]
    columns += ["exact_density", "exact_velocity", "exact_pressure"]
    for col in columns:
        assert col in table.colnames
    for key in ("time", "gamma", "N", "kernel", "L1_density", "L1_velocity", "L1_pressure",
                "wall_time", "steps"):  # fmt: skip
        assert key in table.meta
    # The profile is sorted and the domain extends beyond the tube.
    assert np.all(np.diff(table["x"]) > 0)
    assert table["x"].min() < -0.5 and table["x"].max() > 0.5
    # N counts the particles in the tube (to the lattice rounding at the two ends).
    assert abs(np.count_nonzero(np.abs(table["x"]) <= 0.5) - 1000) <= 2


def test_the_tube_is_unpolluted_by_the_periodic_image():
    """Between the tube's ends and its own wave fan the gas keeps its initial SPH state:
    nothing from the periodic image's waves has arrived by t_end."""
    sim = Simulation(scenes.shock_tube(n_particles=1000), progress=False)
    p0 = sim.particles.fields["pressure"].copy()
    x0 = sim.particles.positions[:, 0].copy()
    sim.run()
    smin, smax = scenes.exact_solution(sim.scene).wave_speeds()
    # Stay clear of the tube's own fan: its rarefaction head carries a wave train up to
    # ~0.1 ahead at t = 0.2, and the smeared shock's tail is still 3e-6 at 4 kernel
    # supports (support 1e-2 on the right); at 7 supports it is below 1e-8.
    quiet = (np.abs(x0) <= 0.5) & ((x0 < smin * 0.2 - 0.12) | (x0 > smax * 0.2 + 0.07))
    assert np.count_nonzero(quiet & (x0 < 0)) > 100 and np.count_nonzero(quiet & (x0 > 0)) > 3
    # An arriving disturbance is at least 1e-3 of the pressure (the precursor is 2e-2 at
    # its front); 1e-6 is far below that and far above round-off.
    dp = np.abs(sim.particles.fields["pressure"][quiet] / p0[quiet] - 1)
    assert dp.max() < 1e-6, dp.max()
    np.testing.assert_allclose(sim.particles.velocities[quiet, 0], 0.0, atol=1e-6)


def test_density_converges_at_order_above_0_8():
    """L1(density) from N = 250 to 4000 falls at order >= 0.8 (measured 0.85)."""
    ns = np.array([250, 500, 1000, 2000, 4000])
    errs = []
    for n in ns:
        sim = Simulation(scenes.shock_tube(n_particles=int(n)), progress=False).run()
        errs.append(scenes.results_table(sim).meta["L1_density"])
    order = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert order >= 0.8, (order, errs)


# Toro's five Riemann problems are in tests/test_hard_cases.py (L1 of density,
# velocity and pressure against the exact solver, near-vacuum, convergence).


def test_l1_region_is_the_documented_one(sod_1000):
    _, table = sod_1000
    assert table.meta["L1_region"] == f"|x| <= {L1_HALF_WIDTH}"
    # Recompute L1(density) by hand from the columns.
    x = np.asarray(table["x"])
    sel = np.abs(x) <= 0.4
    vol = np.asarray(table["mass"])[sel] / np.asarray(table["density"])[sel]
    err = np.abs(np.asarray(table["density"] - table["exact_density"])[sel])
    assert np.isclose(np.sum(vol * err) / np.sum(vol), table.meta["L1_density"], rtol=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(left=(0.0, 0.0, 1.0)), "left density"),
        (dict(right=(0.125, 0.0, -0.1)), "right pressure"),
        (dict(left=(1.0, np.nan, 1.0)), "left velocity"),
        (dict(n_particles=0), "n_particles"),
        (dict(n_particles=1), "n_particles"),
        (dict(gamma=1.0), "gamma"),
        (dict(diaphragm=0.7), "diaphragm"),
        (dict(t_end=-1.0), "t_end"),
        (dict(kernel="gauss"), "kernel"),
        (dict(left=(1.0, 0.0)), "left"),
    ],
)
def test_bad_shock_tube_input_is_refused_by_name(kwargs, match):
    with pytest.raises(ValueError, match=match):
        scenes.shock_tube(**kwargs)


def _sod_3d(layers, initial="glass"):
    scene = scenes.shock_tube_3d(layers=layers, cross_section=8, initial=initial)
    sim = Simulation(scene, progress=False).run()
    return sim, scenes.results_table(sim)


@pytest.fixture(scope="module")
def sod_3d_glass():
    return _sod_3d(50)


def test_sod_in_3d_on_glass_matches_the_exact_solution(sod_3d_glass):
    """The same equations in 3D (tube along x, periodic in y and z, glass tiles). At 50
    left-state particles per unit length, measured L1 2.3e-2 / 7.1e-2 / 2.0e-2; bounds
    1.5x those. Energy to the integration error, momentum to round-off, and no transverse
    bulk motion (a glass has random transverse forces of order its density scatter)."""
    sim, table = sod_3d_glass
    m = table.meta
    assert m["L1_density"] < 0.035
    assert m["L1_velocity"] < 0.11
    assert m["L1_pressure"] < 0.03
    assert m["energy_relative_change"] < 1e-4
    assert m["momentum_change"] < 1e-12
    v_perp = sim.particles.velocities[:, 1:]
    assert np.abs(v_perp.mean(axis=0)).max() < 1e-10


def test_a_stretched_lattice_biases_3d_sod(sod_3d_glass):
    """Why the glass: on a cubic lattice the rarefaction stretches the layers 2.35x along
    x and the isotropic kernel over-estimates their density; the plateau pressure behind
    the rarefaction comes out 29% high at every resolution (glass: 8% at this coarse
    resolution, falling with resolution)."""
    plateau = {}
    for initial in ("lattice", "glass"):
        table = _sod_3d(50, initial)[1] if initial == "lattice" else sod_3d_glass[1]
        x = np.asarray(table["x"])
        sel = (x > -0.05) & (x < 0.1)
        plateau[initial] = np.asarray(table["pressure"])[sel].mean() / 0.30313 - 1
    assert plateau["lattice"] > 0.2
    assert plateau["glass"] < 0.5 * plateau["lattice"]


def test_sod_in_3d_converges_coarsely(sod_3d_glass):
    """30 -> 50 left-state layers per unit length: L1(density) 2.87e-2 -> 2.31e-2
    (measured, ratio 0.81); bound 0.89 (+10%). The slow test below doubles to 100."""
    coarse = _sod_3d(30)[1].meta["L1_density"]
    assert sod_3d_glass[1].meta["L1_density"] < 0.81 * 1.1 * coarse


@pytest.mark.slow
def test_sod_in_3d_converges():
    """Doubling the resolution lowers L1(density) (slow: about a minute)."""
    errs = [_sod_3d(n)[1].meta["L1_density"] for n in (50, 100)]
    assert errs[1] < 0.75 * errs[0], errs
