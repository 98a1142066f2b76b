"""Hard cases: strong shocks, near-vacuum, collapse, vacuum surfaces, close encounters,
extreme neighbour numbers, isolated particles and far-flung debris.

Each case checks that the state stays physical (finite, positive density and internal
energy), a conservation bound and an error bound against its reference. The measured
numbers are listed in docs/hard_cases.rst; timings there and here are on a shared
two-core machine and noisy, so wall-time bounds are loose ratios.
"""

import astropy.units as u
import numpy as np
import pytest

from sphastro import (
    Hydrodynamics,
    IdealGas,
    Particles,
    PointMasses,
    Scene,
    Simulation,
    UnitSystem,
    scenes,
)
from sphastro.reference import riemann, sedov
from sphastro.scenes import collision
from sphastro.scenes.evrard import EVRARD_INITIAL_ENERGY, evrard
from sphastro.scenes.planets import density_error
from sphastro.scenes.sedov import sedov as sedov_scene
from sphastro.scenes.sedov import shock_radius


def assert_physical(sim):
    """Finite positions, velocities and energies; positive density and u (gas only)."""
    p = sim.particles
    assert np.all(np.isfinite(p.positions)) and np.all(np.isfinite(p.velocities))
    if "density" in p.fields:
        rho = p.fields["density"]
        assert np.all(np.isfinite(rho)) and np.all(rho > 0)
        assert np.all(np.isfinite(p.internal_energy)) and np.all(p.internal_energy > 0)
    assert all(np.isfinite(v) for v in sim.energy().values())


# --- Toro's five Riemann problems -------------------------------------------------------

TORO = {
    # name: (left, right, t_end, L1 bounds (density, velocity, pressure) at N = 400,
    # relative to the largest density, speed and pressure of the problem; measured
    # values in docs/hard_cases.rst, the bounds 2-3x those)
    "test1_sod": ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.25, (0.01, 0.006, 0.007)),
    "test2_123": ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.15, (0.01, 0.005, 0.007)),
    "test3_blast_left": ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 0.012, (0.07, 0.007, 0.007)),
    "test4_blast_right": ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 0.035, (0.07, 0.008, 0.008)),
    "test5_collision": (
        (5.99924, 19.5975, 460.894),
        (5.99242, -6.19633, 46.0950),
        0.035,
        (0.03, 0.003, 0.015),
    ),
}


def _toro(name, n):
    left, right, t_end, _ = TORO[name]
    sim = Simulation(
        scenes.shock_tube(left, right, n_particles=n, t_end=t_end), progress=False
    ).run()
    return sim, scenes.results_table(sim)


def _scales(left, right):
    exact = riemann.solve(left, right, 1.4)
    smin, smax = exact.wave_speeds()
    return {
        "density": max(left[0], right[0]),
        "velocity": max(abs(left[1]), abs(right[1]), abs(smin), abs(smax)),
        "pressure": max(left[2], right[2]),
    }


@pytest.mark.parametrize("name", list(TORO))
def test_toro_problems_stay_physical_and_close_to_the_exact_solution(name):
    """Toro (2009) Table 4.1, incl. the 123 problem (two rarefactions leaving near-vacuum,
    p* = 0.0019) and the left blast (pressure ratio 1e5). The L1 bounds (relative to the
    problem's scales) are 2-3x the measured values at N = 400 (docs/hard_cases.rst):
    the strong shocks are smeared over a few h, but an unstable or wrong run exceeds them
    by orders of magnitude."""
    left, right, _, bounds = TORO[name]
    sim, table = _toro(name, 400)
    assert_physical(sim)
    cons = sim.conservation()
    # The periodic domain has no boundary: energy to the leapfrog's error (measured
    # 5.4e-5 on test 2, the worst; 3e-7 to 2e-5 on the others), momentum to round-off.
    assert cons["energy_relative_change"] < 1e-4
    assert cons["momentum_relative_change"] < 1e-12
    scale = _scales(left, right)
    for q, bound in zip(("density", "velocity", "pressure"), bounds, strict=True):
        assert table.meta[f"L1_{q}"] / scale[q] < bound, (q, table.meta[f"L1_{q}"])


def test_the_123_problem_reaches_near_vacuum_without_negative_energy():
    """In the 123 problem the centre empties to rho* = 0.0219 (exact); SPH must follow
    it down without u or rho going negative. The smeared minimum sits above the exact
    value (the kernel averages over the rarefaction walls); 3x is the bound at N = 400
    (measured 0.034, 1.5x)."""
    sim, table = _toro("test2_123", 400)
    rho = np.asarray(table["density"])
    x = np.asarray(table["x"])
    # Few particles are left near the centre (that is the vacuum): take those within 0.2.
    centre = np.abs(x) < 0.2
    exact_min = float(scenes.exact_solution(sim.scene).sample(np.zeros(1), sim.time, 0.0)[0][0])
    assert exact_min == pytest.approx(0.02185, rel=1e-2)
    assert rho[centre].min() < 3 * exact_min, rho[centre].min()
    assert np.all(sim.particles.internal_energy > 0)


@pytest.mark.parametrize("name", list(TORO))
def test_toro_problems_converge_coarsely(name):
    """Twice the particles (200 -> 400): L1(density) falls by 0.54-0.58 (measured, the
    five problems), about first order; bound 0.7 (the largest measured ratio + 20%). A
    scheme that stopped converging (a broken switch, too few neighbours) stays near 1."""
    errs = [_toro(name, n)[1].meta["L1_density"] for n in (200, 400)]
    assert errs[1] < 0.7 * errs[0], errs


@pytest.mark.slow
@pytest.mark.parametrize("name", list(TORO))
def test_toro_problems_converge(name):
    """Four times the particles: L1(density) falls (slow)."""
    errs = [_toro(name, n)[1].meta["L1_density"] for n in (400, 1600)]
    assert errs[1] < 0.7 * errs[0], errs


# --- Sedov-Taylor blast --------------------------------------------------------------------


def test_sedov_xi0_is_the_textbook_value():
    # Sedov (1959) / Kamm & Timmes (2007): 1.1517 for gamma = 5/3, 1.0328 for 1.4
    # (four figures quoted).
    assert sedov.xi0(5 / 3) == pytest.approx(1.1517, abs=2e-4)
    assert sedov.xi0(1.4) == pytest.approx(1.0328, abs=2e-4)
    s = sedov.solve(5 / 3)
    # Behind the shock the density drops to vacuum at the centre and the pressure levels
    # off (the classic profile shapes).
    assert s.G[-1] < 1e-10 and s.G[0] == pytest.approx(4.0)
    assert s.P[-1] == pytest.approx(0.3 * s.P[0], rel=0.5)


def _sedov(n_side, t_end=0.05):
    sim = Simulation(sedov_scene(n_side, t_end=t_end), progress=False)
    radii = []
    for t in (0.75 * t_end, t_end):
        sim.run(t)
        assert_physical(sim)
        radii.append((t, shock_radius(sim.particles), float(sedov.shock_radius(t))))
    return sim, radii


@pytest.mark.parametrize("n_side", [16, pytest.param(32, marks=pytest.mark.slow)])
def test_sedov_blast_follows_the_self_similar_shock_radius(n_side):
    """E = 1 put into ~60 particles of a cold uniform lattice (internal-energy contrast
    1e6). At t = 0.0375 and 0.05 (R = 0.31, 0.35) the density peak is within 5% of
    R = xi0 (E t^2/rho)^(1/5) (the issue's bound; measured -1.7%, -1.5% at 16^3, -2.5%,
    -2.9% at 24^3: the smoothed peak trails the front by a fraction of h). Earlier, while R
    is under twice the deposit radius (0.14), the finite start shows: +6% at t = 0.025.
    No time-step limiter is needed beyond what the global step gives: every particle
    takes the same step, so Saitoh & Makino's condition (a particle's step within a
    factor ~4 of its neighbours') holds at every step."""
    sim, radii = _sedov(n_side)
    for _t, r_sph, r_exact in radii:
        assert abs(r_sph / r_exact - 1) < 0.05, radii
    # Energy: the leapfrog error of a few dozen steps of a violent start (measured 2e-3).
    assert sim.conservation()["energy_relative_change"] < 1e-2
    assert sim.conservation()["momentum_change"] < 1e-10


def test_the_global_step_satisfies_the_saitoh_makino_condition():
    """The limiter's condition, dt_i <= 4 dt_j for neighbours i, j, is trivially true
    with one step for all; check that the step taken is the minimum over particles of
    the hydro limit, which is what makes it so (the hot blast particles set it)."""
    sim = Simulation(sedov_scene(12, t_end=0.01), progress=False)
    hydro = sim.modules[0]
    p = sim.particles
    dt = sim.timestep()
    # Each particle's own Courant step: C h / v_sig.
    own = hydro.courant * p.smoothing_length / p.fields["v_sig"]
    assert dt <= own.min() * (1 + 1e-12)
    # The cold ambient particles alone would allow steps > 100x longer: a scheme with
    # individual steps would need the limiter here.
    # Beyond a kernel support (0.2) of the blast region (0.18) the gas is cold.
    far = np.linalg.norm(p.positions, axis=1) > 0.4
    assert own[far].min() > 100 * dt


# --- Evrard collapse -------------------------------------------------------------------


def _evrard(n, t_end):
    sim = Simulation(evrard(n, t_end=t_end), progress=False)
    e0 = sim.energy()["total"]
    worst = 0.0
    rho_max = 0.0
    for t in np.arange(0.1, t_end + 1e-9, 0.1):
        sim.run(t)
        assert_physical(sim)
        worst = max(worst, abs(sim.energy()["total"] - e0) / abs(e0))
        rho_max = max(rho_max, float(sim.particles.fields["density"].max()))
    return sim, e0, worst, rho_max


@pytest.mark.parametrize("n, t_end", [(1000, 1.2), pytest.param(4000, 2.0, marks=pytest.mark.slow)])
def test_evrard_collapse_conserves_energy_through_the_bounce(n, t_end):
    """Evrard (1988): G = M = R = 1, rho ~ 1/r, u = 0.05, gamma 5/3. The discrete start
    is within 2% of the continuous E(0) = -0.617 (softening at 0.02 and the lattice's
    coarse centre raise W by 1.2% at N = 1000). Through maximum compression (t ~ 0.9-1.1,
    central density up ~30x) the total energy stays within the issue's 1% of its start
    (measured 3.1e-4 at N = 1000; E(0) = -0.6080). At N = 1000 the bound is 2x the
    measured value: the run is deterministic, and the issue's 1% would pass a tree with
    30x the error. The slow N = 4000 run keeps the 1% until it is measured."""
    sim, e0, worst, rho_max = _evrard(n, t_end)
    assert e0 == pytest.approx(EVRARD_INITIAL_ENERGY, rel=0.02)
    assert worst < (6e-4 if n == 1000 else 0.01)
    # The collapse really happened: a bounce heats the gas well above its start.
    assert rho_max > 20 * sim.particles.fields["density"].min()
    assert sim.energy()["internal"] > 10 * 0.05
    # Tree forces are not exactly antisymmetric (p99 force error ~1e-3 at theta = 0.5):
    # momentum is kept to that order relative to sum m|v| (measured 1e-4).
    assert sim.conservation()["momentum_relative_change"] < 1e-3


# --- A planet's vacuum surface ---------------------------------------------------------


def test_a_planet_surface_holds_against_vacuum(tiny_planet):
    """An equilibrium run of 3 dynamical times: no particle is flung out (all stay
    inside 1.5 R and bound), the profile keeps its Lane-Emden error, energy is kept."""
    sim = Simulation(
        tiny_planet.scene(t_end=3.0 * tiny_planet.dynamical_time), progress=False
    ).run()
    assert_physical(sim)
    p = sim.particles
    r = np.linalg.norm(p.positions - p.positions.mean(0), axis=1)
    # The outermost particles sit at 0.84 R (the last shell of the stretched lattice) and
    # stay there (measured r_max 0.84 after 3 t_dyn); 1.5 R would be one on its way out.
    assert r.max() < 1.5
    phi = sim.modules[1].output_fields(p)["potential"]
    v = p.velocities - (p.masses[:, None] * p.velocities).sum(0) / p.masses.sum()
    specific = 0.5 * np.sum(v**2, axis=1) + phi
    assert np.all(specific < 0)
    # Density error against Lane-Emden stays near its relaxed value (factor 1.5).
    assert density_error(p, tiny_planet.profile) < 1.5 * tiny_planet.density_error()
    # Measured 1.2e-4 over 3 t_dyn; bound 1e-3.
    assert sim.conservation()["energy_relative_change"] < 1e-3


# --- Close encounters -----------------------------------------------------------------


def test_a_close_kepler_pericentre_keeps_energy():
    """e = 0.99: the pericentre is 1/199 of the apocentre and the speed there 14x the
    mean. The adaptive step (eta = 0.01 of the two-body time scale) follows it; the
    energy error of the variable-step KDK is bounded (measured 3.1e-3 over 3 orbits, the
    same after each: a pericentre kick, not a drift) and does not grow secularly."""
    sc = scenes.kepler(0.99, mass_ratio=1.0)
    sim = Simulation(sc, progress=False)
    period = sc.parameters["period"]
    errs = []
    for k in (1, 2, 3):
        sim.run(k * period)
        assert_physical(sim)
        errs.append(sim.conservation()["energy_relative_change"])
    assert max(errs) < 1e-2
    assert errs[-1] < 1.5 * errs[0] + 1e-6


def test_softened_particles_pass_through_each_other():
    """Two Plummer-softened masses (eps = 0.1) fall head-on from rest at separation 2 and
    pass through each other at r = 0, where the softened force stays finite. The step is
    eta = 0.003 of the softened two-body time sqrt((r^2 + eps^2)^(3/2) / (G M)), which
    shrinks through the passage; the energy error of the encounter is bounded (measured
    8.9e-5; 9.8e-4 with the default eta = 0.01; bound 1e-3).

    (SelfGravity's collisionless limit sqrt(eps/|a|) alone does not suffice here: at the
    centre of a softened mass |a| -> 0 while the particles cross it at their highest
    speed, and the same passage loses 20% of the energy; gas has its Courant limit.)"""
    x = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    grav = PointMasses(1.0, softening=0.1, eta=0.003)
    sim = Simulation(
        Scene(Particles(x, np.zeros_like(x), masses=0.5), [grav], UnitSystem.dimensionless()),
        progress=False,
    )
    # Free fall to the centre takes pi/2 sqrt(d^3 / (2 G M)) = pi: run through it and out.
    crossed, worst = 0, 0.0
    side = -1.0
    for t in np.arange(0.1, 4.5 + 1e-9, 0.1):
        sim.run(t)
        assert_physical(sim)
        s = np.sign(sim.particles.positions[0, 0])
        crossed += s != side
        side = s
        worst = max(worst, sim.conservation()["energy_relative_change"])
    assert crossed >= 1  # through the centre
    assert worst < 1e-3, worst


# --- Extreme neighbour numbers and an isolated particle --------------------------------


def _box(n_side=12, eta=None, extra=None, periodic=True, seed=1):
    """Uniform gas on a lattice with 1% random velocities, and its hydro module."""
    from sphastro.scenes.boxes import lattice_gas

    scene = lattice_gas(n_side, eta=eta, extra=extra, periodic=periodic, seed=seed)
    return Simulation(scene, progress=False), scene.physics[0]


@pytest.mark.parametrize("eta, lo, hi", [(0.8, 20, 60), (2.0, 400, 800)])
def test_extreme_neighbour_numbers_run(eta, lo, hi):
    """eta = 0.8 (about 17 neighbours in the kernel, 33 in the list with its skin:
    below where SPH is accurate) and eta = 2.0 (about 270 in the kernel, 619 listed:
    beyond where it is economical; the box is just over two search radii wide) both run,
    keep the uniform density and conserve energy. What they cost per neighbour pair is
    measured by ``benchmarks/neighbours.py``, not here (a timed test is noise)."""
    sim, hydro = _box(eta=eta)
    nb = hydro.neighbour_count
    assert lo <= np.median(nb) <= hi
    sim.run(sim.time + 0.05)
    assert_physical(sim)
    rho = sim.particles.fields["density"]
    # A lattice is an SPH equilibrium at any eta; its density sum is biased at low eta
    # (the kernel is under-sampled): 6% high at eta = 0.8, 0.3% at 2.0.
    assert np.abs(rho - 1).max() < 0.1  # measured 6.4% at eta = 0.8 (a few neighbours)
    assert sim.conservation()["energy_relative_change"] < 1e-4


def test_an_isolated_far_particle_gets_a_large_h_without_slowing_the_run():
    """One particle 20 box lengths from a cube of 12^3 (open boundaries): its h grows to
    reach the cube (about 10x the box; measured h = 11.2 against 0.10 for the cube). The
    neighbour search must not size its cells by it (a grid spanning the empty space cell
    by cell, or cells so large the cube falls into a few): the cells stay those of the
    cube alone, and the lists grow only by the far particle's pairs (it sees the whole
    cube; each cube particle gets it as one more neighbour). Its cost in time is measured
    by ``benchmarks/neighbours.py`` (1.0x the cube alone)."""
    from sphastro.core.neighbours import choose_cell_size

    base, base_hydro = _box(periodic=False)
    sim, hydro = _box(periodic=False, extra=np.array([[20.5, 0.5, 0.5]]))
    h = sim.particles.smoothing_length
    far = sim.particles.ids == 12**3  # the particles were Morton-sorted: find it by id
    assert h[far][0] > 5.0  # it found neighbours across the gap
    assert h[far][0] > 50 * np.median(h[~far])
    cube = 12**3
    lengths = hydro.neighbour_count
    base_lengths = base_hydro.neighbour_count
    assert lengths.sum() <= base_lengths.sum() + 2 * cube + 1
    cells = [choose_cell_size(m._r_build, np.ones(3))[0] for m in (hydro, base_hydro)]
    assert cells[0] == pytest.approx(cells[1], rel=0.01)
    sim.run(sim.time + 0.01)
    assert_physical(sim)


def test_h_max_caps_the_far_particle_and_keeps_the_rest():
    """SWIFT's h_max: the far particle of the test above keeps h = h_max = 2 (instead of
    11), with no neighbour but itself in reach. Its density is then the self term
    m W(0, h_max), its grad-h term Omega = 1 (h is a constant), and the cube, beyond its
    reach, is exactly as without it; energy stays conserved."""
    from sphastro.core.kernels import KERNEL_NORM, kernel_shape

    def run(h_max, extra):
        g = (np.arange(12) + 0.5) / 12
        x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
        v = 0.01 * np.random.default_rng(1).standard_normal(x.shape)
        if extra:
            x, v = np.vstack([x, [[20.5, 0.5, 0.5]]]), np.vstack([v, [[0.0, 0.0, 0.0]]])
        p = Particles(x, v, masses=1.0 / 12**3, internal_energy=1.0)
        hydro = Hydrodynamics(IdealGas(5 / 3), h_max=h_max)
        sim = Simulation(Scene(p, [hydro], UnitSystem.dimensionless()), progress=False,
                         sort=False)  # fmt: skip
        return sim.run(0.02), hydro

    sim, hydro = run(2.0, True)
    p = sim.particles
    far = p.ids == 12**3
    assert p.smoothing_length[far][0] == pytest.approx(2.0, rel=1e-6)
    assert p.fields["omega"][far][0] == 1.0
    w0 = KERNEL_NORM[hydro.kid, 2] * kernel_shape(0.0, hydro.kid, 3)[0]
    rho_self = p.masses[far][0] * w0 / p.smoothing_length[far][0] ** 3
    assert p.fields["density"][far][0] == pytest.approx(rho_self, rel=1e-12)
    alone, _ = run(2.0, False)
    # Equal to the h solve's tolerance (1e-6 relative; measured 1e-9 in x): the grids and
    # the first guesses of h differ, so Newton-Raphson stops at slightly other h.
    np.testing.assert_allclose(p.positions[~far], alone.particles.positions, rtol=0, atol=1e-7)
    # Energy: the same leapfrog error as the cube alone (the far particle is inert).
    assert sim.conservation()["energy_relative_change"] < 1.5 * alone.conservation()[
        "energy_relative_change"]  # fmt: skip
    assert hydro.parameters()["h_max"] == 2.0
    with pytest.raises(ValueError, match="h_max"):
        Hydrodynamics(IdealGas(5 / 3), h_max=-1.0)


# --- A grazing collision throwing debris far -------------------------------------------


def test_grazing_collision_debris_does_not_slow_the_tree_or_search(tiny_planet):
    """Two 600-particle Jupiters graze (b = 0.9 of R_t + R_i) at twice the escape speed;
    after contact debris flies out beyond 10 radii (measured 15 R at 6 h). The wall time
    per step is not asserted (a timed test is noise); the work is: the neighbour lists
    late hold at most 1.5x the pairs of early (measured 1.28x: the merging cores are
    denser), where a search that sized its lists by the debris' spread would list far
    more."""
    sc = collision(tiny_planet, tiny_planet, impact_parameter=0.9, velocity=2.0, t_end=6 * u.h)
    sim = Simulation(sc, progress=False)
    hydro = sim.ctx.provider("neighbour_lists")
    early = hydro.neighbour_count.sum()
    sim.run(sc.t_end)
    p = sim.particles
    r = np.linalg.norm(p.positions, axis=1)
    late = hydro.neighbour_count.sum()
    assert_physical(sim)
    assert r.max() > 10.0  # debris far out (in target radii)
    # Energy with kernel softening at h (no grad-h gravity terms): measured 2.7e-3,
    # bound 2%.
    assert sim.conservation()["energy_relative_change"] < 0.02
    assert late < 1.5 * early, (late, early)
    assert np.isfinite(sim.time)
