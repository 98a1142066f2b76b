"""Planet collisions: the contact orbit, the scene, diagnostics and the bound remnant."""

import math

import astropy.units as u
import numpy as np
import pytest
from tests_helpers import plummer_sphere

from sphastro import Particles
from sphastro.diagnostics import angular_momentum, bound_remnant
from sphastro.reference.rebound_gravity import simulation
from sphastro.runs import projected_density, run_collision
from sphastro.scenes import collision, escape_velocity
from sphastro.scenes.collision import contact_orbit


def _two_body(x_rel, v_rel):
    return simulation(
        np.array([[0.0, 0, 0], x_rel]),
        np.array([1.0, 1.0]),
        softening=0.0,
        G=1.0,
        velocities=np.array([[0.0, 0, 0], v_rel]),
    )[0]


@pytest.mark.parametrize("b, v", [(0.0, 1.0), (0.5, 1.0), (0.3, 1.5), (0.7, 0.8)])
def test_contact_orbit_reaches_contact_with_the_requested_geometry(b, v):
    # rebound (IAS15) integrates the two point masses from the computed start; when their
    # distance reaches r_c, the relative speed is v_c and the impact parameter |r x v|/v
    # is b.
    mu, r_c = 2.0, 2.0
    v_esc = math.sqrt(2 * mu / r_c)
    x_rel, v_rel = contact_orbit(mu, r_c, b * r_c, v * v_esc, 4.0)
    # Step through time until contact (not beyond: head-on point masses would go on to
    # meet at r = 0, where IAS15 takes ever smaller steps).
    sim = _two_body(x_rel, v_rel)
    sim.integrator = "ias15"
    times = np.arange(0, 10.0, 1e-3)
    d = np.empty(times.size)
    for k, t in enumerate(times):
        sim.integrate(t, exact_finish_time=1)
        p0, p1 = sim.particles[0], sim.particles[1]
        d[k] = math.dist((p0.x, p0.y, p0.z), (p1.x, p1.y, p1.z))
        if d[k] < r_c:
            break
    else:
        raise AssertionError("the orbit never reaches contact")
    # Linear interpolation of d(t) over a step of 1e-3: the crossing time to ~1e-6.
    t_c = times[k - 1] + (d[k - 1] - r_c) / (d[k - 1] - d[k]) * (times[k] - times[k - 1])
    sim = _two_body(x_rel, v_rel)
    sim.integrator = "ias15"
    sim.integrate(t_c, exact_finish_time=1)
    p0, p1 = sim.particles[0], sim.particles[1]
    r = np.array([p1.x - p0.x, p1.y - p0.y, p1.z - p0.z])
    w = np.array([p1.vx - p0.vx, p1.vy - p0.vy, p1.vz - p0.vz])
    # The interpolated crossing is within ~1e-6 of r_c; speed and impact parameter change
    # by O(that) there.
    assert np.linalg.norm(r) == pytest.approx(r_c, rel=1e-5)
    assert np.linalg.norm(w) == pytest.approx(v * v_esc, rel=1e-5)
    assert np.linalg.norm(np.cross(r, w)) / np.linalg.norm(w) == pytest.approx(b * r_c, abs=1e-5)


def test_contact_orbit_refuses_a_start_the_orbit_never_reaches():
    # A slow bound orbit (0.5 v_esc at contact) has its apocentre at 4/3 r_c.
    with pytest.raises(ValueError, match="separation"):
        contact_orbit(2.0, 2.0, 0.0, 0.5 * math.sqrt(2.0), 10.0)


def test_bound_remnant_separates_two_spheres_flying_apart_and_finds_a_merger():
    a = plummer_sphere(2000, seed=1)
    b = plummer_sphere(2000, seed=2)
    x = np.concatenate([a - [10.0, 0, 0], b + [10.0, 0, 0]])
    # Each Plummer sphere (G = M = 1, scale 1) is in virial equilibrium at rest; here they
    # recede at 3 (>> the mutual escape speed sqrt(2 G M_tot / d) = 0.45 at d = 20).
    v = np.zeros_like(x)
    v[:2000, 0], v[2000:, 0] = -1.5, 1.5
    p = Particles(x, v, masses=0.5 / 2000)
    rem = bound_remnant(p, 1.0)
    assert rem.mass == pytest.approx(0.5, abs=0.03)  # one sphere (minus its outskirts)
    # ...and only one: no particle of the other sphere is bound to it.
    assert rem.members[:2000].any() != rem.members[2000:].any()
    # At rest and overlapping, everything is bound: one remnant of the whole mass.
    p2 = Particles(np.concatenate([a, b + [0.1, 0, 0]]), np.zeros((4000, 3)), masses=0.5 / 2000)
    assert bound_remnant(p2, 1.0).mass == pytest.approx(1.0, abs=1e-3)


def test_projected_density_keeps_the_mass_inside_the_image():
    x = plummer_sphere(3000, seed=3)
    p = Particles(x, np.zeros_like(x), masses=1 / 3000, smoothing_length=0.05)
    img = projected_density(p, extent=50.0, pixels=400)
    inside = np.all(np.abs(x[:, :2]) < 49.0, axis=1)
    pixel = 100.0 / 400
    assert img.sum() * pixel**2 == pytest.approx(p.masses[inside].sum(), rel=1e-3)


def test_collision_scene_is_in_the_centre_of_mass_frame_with_only_hydro_and_gravity(tiny_planet):
    sc = collision(tiny_planet, tiny_planet, impact_parameter=0.5, velocity=1.0)
    assert [m.name for m in sc.physics] == ["hydro", "self_gravity"]
    p = sc.particles
    assert p.n == 1200
    assert np.allclose(p.momentum(), 0.0, atol=1e-14)
    assert np.allclose((p.masses[:, None] * p.positions).sum(0), 0.0, atol=1e-14)
    assert sc.parameters["contact_speed"].to_value(u.km / u.s) == pytest.approx(
        escape_velocity(tiny_planet, tiny_planet).to_value(u.km / u.s)
    )
    # Two Jupiters: v_esc = sqrt(2 G (2 M_J) / (2 R_J)) = 59.5 km/s.
    assert sc.parameters["escape_velocity"].to_value(u.km / u.s) == pytest.approx(59.5, abs=0.1)
    # The orbital angular momentum is mu * b * v_c (reduced mass mu = M/2 per M_J).
    L = np.linalg.norm(angular_momentum(p))
    v_c = sc.units.to_code(sc.parameters["contact_speed"], "velocity", "v_c")
    assert L == pytest.approx(0.25 * 1.0 * 2.0 * v_c, rel=1e-9)
    # One fixed softening, 0.4 times the planets' largest h (their surface): below every
    # h of the relaxed polytrope; and Courant 0.7 (see collision's docstring).
    gravity = sc.physics[1]
    h = tiny_planet.particles.smoothing_length
    assert gravity.max_softening == pytest.approx(0.4 * h.max())
    assert gravity.max_softening < h.min()
    assert sc.physics[0].courant == 0.7
    assert collision(tiny_planet, tiny_planet, courant=None).physics[0].courant == 0.5
    assert sc.parameters["max_softening"].to_value(u.R_jup) == pytest.approx(gravity.max_softening)
    assert collision(tiny_planet, tiny_planet, max_softening=None).physics[1].max_softening is None
    capped = collision(tiny_planet, tiny_planet, max_softening=0.5 * u.R_jup).physics[1]
    assert capped.max_softening == pytest.approx(0.5)
    # No smoothing-length cap by default; a multiple of the surface h or a length.
    assert sc.physics[0].h_max is None and sc.parameters["max_smoothing_length"] is None
    hyd = collision(tiny_planet, tiny_planet, max_smoothing_length=3.0).physics[0]
    assert hyd.h_max == pytest.approx(3.0 * h.max())
    hyd = collision(tiny_planet, tiny_planet, max_smoothing_length=2 * u.R_jup).physics[0]
    assert hyd.h_max == pytest.approx(2.0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"impact_parameter": 1.5}, "impact_parameter"),
        ({"separation": 0.9}, "separation"),
        ({"velocity": -1.0}, "velocity"),
        ({"velocity": 3 * u.kg}, "velocity"),
        ({"impact_parameter": float("nan")}, "impact_parameter"),
        ({"max_softening": -1.0}, "max_softening"),
        ({"max_softening": 1 * u.s}, "max_softening"),
        ({"max_smoothing_length": 0.0}, "max_smoothing_length"),
        ({"max_smoothing_length": 1 * u.kg}, "max_smoothing_length"),
    ],
)
def test_collision_rejects_bad_geometry(tiny_planet, kwargs, message):
    with pytest.raises((ValueError, u.UnitsError), match=message):
        collision(tiny_planet, tiny_planet, **kwargs)


def test_the_fixed_softening_conserves_energy_through_contact(tiny_planet, tmp_path):
    """Head-on to 3 h (contact at ~0.8 h), individual steps, Courant 0.7: with the
    default, one fixed softening, |dE/E| measured 3.97e-3 (bound: +25%); with the
    softening at h (capped at twice the surface h, the former default), which changes as
    contact compresses the gas and has no dphi/dh terms in the equations of motion,
    1.63e-2: the bound 1.2e-2 sits between the two, so that softening fails the first."""
    errors = {}
    for eps in (0.4, 2.0):
        sc = collision(tiny_planet, tiny_planet, t_end=3 * u.h, max_softening=eps)
        assert sc.physics[0].courant == 0.7
        run = run_collision(sc, diagnostics_every=sc.t_end / 12, output=tmp_path / str(eps),
                            n_maps=1, time_bins=3, progress=False)  # fmt: skip
        errors[eps] = run.diagnostics.meta["energy_relative_change"]
    assert errors[0.4] < 5e-3, errors
    assert errors[2.0] > 1.2e-2, errors


@pytest.mark.parametrize("time_bins", [0, 3])
def test_short_collision_follows_the_rebound_orbit_and_conserves(tiny_planet, tmp_path,
                                                                 time_bins):  # fmt: skip
    # Oblique set-up, run to past contact (which comes at ~1 h from 4 R_J apart), with
    # one global step and with individual steps (the default of run_collision).
    sc = collision(tiny_planet, tiny_planet, impact_parameter=0.5, velocity=1.0, t_end=2 * u.h)
    run = run_collision(
        sc, diagnostics_every=sc.t_end / 20, snapshot_every=sc.t_end / 2, output=tmp_path,
        n_maps=2, time_bins=time_bins,
    )  # fmt: skip
    d = run.diagnostics
    m = d.meta
    # Before contact, the centres of mass follow the point-mass orbit: the issue asks
    # for 1%; tides on a 600-particle planet are far smaller.
    assert m["precontact_rows"] >= 8
    assert m["max_precontact_separation_error"] < 0.01
    assert m["energy_relative_change"] < 0.01
    assert m["angular_momentum_relative_change"] < 1e-3
    assert d["time"].unit == u.h and d["total_energy"].unit == u.J
    assert d["bound_mass"].unit == u.M_jup
    assert len(run.snapshots) == 3 and all(s.exists() for s in run.snapshots)
    assert len(run.maps) == 2
    timers = m["run"]["timers"]
    assert "self_gravity/tree_walk" in timers and "hydro/forces" in timers
    assert timers["io"]["calls"] == 3  # one per snapshot
    assert m["run"]["time_bins"] == time_bins
    if time_bins:
        # Individual steps evaluate fewer particles than steps x N, and every particle at
        # least once per cycle (many cycles here).
        updates, n = m["run"]["particle_updates"], sc.particles.n
        assert 10 * n < updates < m["run"]["steps"] * n
    else:
        assert m["run"]["particle_updates"] == m["run"]["steps"] * sc.particles.n


def test_time_to_contact_of_a_parabolic_head_on_orbit():
    """Zero energy, head-on: r' = -sqrt(2 mu / r), so t = (2/3)(d0^1.5 - rc^1.5)/sqrt(2 mu)
    exactly; the quadrature gets it to 1e-12. A grazing parabolic orbit (b = r_c, where
    r' = 0 at contact: the integrable end point) takes longer."""

    from sphastro.scenes.collision import time_to_contact

    mu, rc, d0 = 1.0, 2.0, 4.0
    vc = math.sqrt(2 * mu / rc)
    exact = 2 / 3 * (d0**1.5 - rc**1.5) / math.sqrt(2 * mu)
    assert time_to_contact(mu, rc, 0.0, vc, d0) == pytest.approx(exact, rel=1e-12)
    assert time_to_contact(mu, rc, rc, vc, d0) > exact


def test_disk_mass_counts_bound_orbits_whose_periapsis_clears_the_radius():
    from sphastro import Particles
    from sphastro.diagnostics import BoundRemnant, disk_mass

    # A remnant of mass 1 at the origin (G = 1, R = 1) and four test particles at r = 2:
    # circular (periapsis 2: disk), eccentric with periapsis 1.5 (disk), eccentric with
    # periapsis 0.5 (falls back: not disk), and one inside R (not disk).
    def speed(q, r=2.0):  # tangential speed at apoapsis r of an orbit with periapsis q
        return np.sqrt(2.0 * q / (r * (r + q)))

    x = np.array([[2.0, 0, 0], [2.0, 0, 0], [2.0, 0, 0], [0.5, 0, 0]])
    v = np.array([[0, speed(2.0), 0], [0, speed(1.5), 0], [0, speed(0.5), 0], [0, 1.0, 0]])
    p = Particles(x, v, np.array([0.1, 0.2, 0.4, 0.8]), np.ones(4), np.ones(4))
    rem = BoundRemnant(1.0, np.ones(4, dtype=bool), np.zeros(3), np.zeros(3), 1)
    assert disk_mass(p, 1.0, rem, 1.0) == pytest.approx(0.3)
    # a particle that is not bound to the remnant is never disk
    rem.members[0] = False
    assert disk_mass(p, 1.0, rem, 1.0) == pytest.approx(0.2)
