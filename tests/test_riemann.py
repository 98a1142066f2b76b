"""Tests for the exact Riemann solver in `sphastro.reference.riemann`."""

import math
from decimal import Decimal

import numpy as np
import pytest

from sphastro.reference.riemann import RiemannSolution, sample, solve

GAMMA = 1.4

# Toro (2009), Table 4.1 initial data and Table 4.2 exact star states (gamma = 1.4).
# Table values are strings so that the number of printed digits is known.
TORO_TESTS = {
    1: ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), ("0.30313", "0.92745", "0.42632", "0.26557")),
    2: ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), ("0.00189", "0.00000", "0.02185", "0.02185")),
    3: ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), ("460.894", "19.5975", "0.57506", "5.99924")),
    4: ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), ("46.0950", "-6.19633", "5.99242", "0.57511")),
    5: (
        (5.99924, 19.5975, 460.894),
        (5.99242, -6.19633, 46.0950),
        ("1691.64", "8.68975", "14.2823", "31.0426"),
    ),
}

# Problems for the self-consistency checks: Toro's five tests plus a few with another gamma.
PROBLEMS = [(left, right, GAMMA) for left, right, _ in TORO_TESTS.values()] + [
    ((1.0, 0.75, 1.0), (0.125, 0.0, 0.1), 5.0 / 3.0),  # shock, contact, rarefaction
    ((0.5, 1.0, 2.0), (2.0, -1.0, 0.5), 5.0 / 3.0),  # two shocks
    ((1.0, -1.0, 1.0), (2.0, 0.5, 3.0), 1.2),  # two rarefactions
    ((1.0, -3.0, 0.4), (1.0, 3.0, 0.4), GAMMA),  # nearly vacuum, p_star tiny
]
PROBLEM_IDS = [f"toro{k}" for k in TORO_TESTS] + ["sod53", "twoshock53", "tworaref12", "nearvac"]

VACUUM = ((1.0, -5.0, 0.4), (1.0, 5.0, 0.4))


def sound_speed(rho, p, gamma):
    return math.sqrt(gamma * p / rho)


@pytest.mark.parametrize("number", sorted(TORO_TESTS))
def test_toro_table_4_2(number):
    left, right, table = TORO_TESTS[number]
    sol = solve(left, right, GAMMA)
    assert not sol.vacuum
    computed = (sol.p_star, sol.u_star, sol.rho_star_left, sol.rho_star_right)
    for name, value, printed in zip(("p*", "u*", "rho*L", "rho*R"), computed, table, strict=True):
        expected = float(printed)
        # The issue asks for 1e-5 relative agreement, but Table 4.2 is printed with only 5-6
        # significant digits (e.g. p* = 0.00189 in test 2 carries 3): an entry is also accepted
        # if it agrees to within half a unit in its last printed digit, the table's own
        # rounding.
        half_ulp = 0.5 * 10.0 ** Decimal(printed).as_tuple().exponent
        err = abs(value - expected)
        assert err <= 1e-5 * abs(expected) or err <= half_ulp, (number, name, value, printed)


@pytest.mark.parametrize(("left", "right", "gamma"), PROBLEMS, ids=PROBLEM_IDS)
def test_rankine_hugoniot_across_shocks(left, right, gamma):
    sol = solve(left, right, gamma)
    s_min, s_max = sol.wave_speeds()
    t = 0.7
    shocks = []
    if sol.p_star > left[2]:  # left shock: pre-shock state left of s_min
        shocks.append((s_min, s_min - 0.5, 0.5 * (s_min + sol.u_star)))
    if sol.p_star > right[2]:
        shocks.append((s_max, s_max + 0.5, 0.5 * (s_max + sol.u_star)))
    if not shocks:
        # Problems without shocks must really have no compression.
        assert sol.p_star <= min(left[2], right[2])
        return
    for speed, xi_pre, xi_post in shocks:
        rho, u, p = sample(left, right, np.array([xi_pre, xi_post]) * t, t, gamma=gamma)
        assert rho[1] > rho[0] and p[1] > p[0]  # compressive
        v = u - speed  # velocities in the shock frame
        mass = rho * v
        momentum = rho * v**2 + p
        energy = v * (0.5 * rho * v**2 + gamma / (gamma - 1.0) * p)
        for flux in (mass, momentum, energy):
            assert abs(flux[1] - flux[0]) <= 1e-10 * np.max(np.abs(flux)), flux


@pytest.mark.parametrize(
    ("left", "right", "gamma"), PROBLEMS + [(*VACUUM, GAMMA)], ids=PROBLEM_IDS + ["vacuum"]
)
def test_rarefaction_invariants(left, right, gamma):
    sol = solve(left, right, gamma)
    s_min, s_max = sol.wave_speeds()
    t = 1.3
    checked = 0
    for side, state in (("left", left), ("right", right)):
        rho_k, u_k, p_k = state
        if not sol.vacuum and sol.p_star > p_k:
            continue  # a shock on this side
        c_k = sound_speed(rho_k, p_k, gamma)
        sign = 1.0 if side == "left" else -1.0
        if sol.vacuum:
            tail = u_k + sign * 2.0 * c_k / (gamma - 1.0)
        else:
            rho_star = sol.rho_star_left if side == "left" else sol.rho_star_right
            tail = sol.u_star - sign * sound_speed(rho_star, sol.p_star, gamma)
        head = s_min if side == "left" else s_max
        # Points through the fan, plus one in the star region just behind the tail.
        frac = np.linspace(0.0, 1.0, 11)
        xi = head + frac * (tail - head)
        if not sol.vacuum:
            xi = np.append(xi, tail + 0.25 * (sol.u_star - tail))
        else:
            xi = xi[:-1]  # the tail itself borders vacuum, where the entropy is undefined
        rho, u, p = sol.sample(xi * t, t)
        c = np.sqrt(gamma * p / rho)
        invariant = u + sign * 2.0 * c / (gamma - 1.0)
        entropy = p / rho**gamma
        inv0 = u_k + sign * 2.0 * c_k / (gamma - 1.0)
        scale = abs(inv0) + c_k
        np.testing.assert_allclose(invariant, inv0, rtol=0, atol=1e-10 * scale)
        np.testing.assert_allclose(entropy, p_k / rho_k**gamma, rtol=1e-10)
        # Inside the fan the characteristic u -/+ c equals x/t (the fan is really sampled).
        inner = slice(1, 10)
        np.testing.assert_allclose(
            (u - sign * c)[inner], xi[inner], rtol=0, atol=1e-10 * (scale + abs(xi).max())
        )
        assert np.all(np.diff(rho[:11]) < 0)  # density falls from head to tail
        checked += 1
    if sol.p_star <= min(left[2], right[2]) or sol.vacuum:
        assert checked == 2


@pytest.mark.parametrize(("left", "right", "gamma"), PROBLEMS, ids=PROBLEM_IDS)
def test_contact(left, right, gamma):
    sol = solve(left, right, gamma)
    t = 0.4
    d = 1e-6 * (1.0 + abs(sol.u_star))
    rho, u, p = sol.sample(np.array([sol.u_star - d, sol.u_star + d]) * t, t)
    np.testing.assert_allclose(p, [sol.p_star, sol.p_star], rtol=1e-12)
    assert p[0] == pytest.approx(p[1], rel=1e-12)
    assert u[0] == pytest.approx(u[1], rel=1e-12, abs=1e-14)
    assert u[0] == pytest.approx(sol.u_star, rel=1e-12, abs=1e-14)
    np.testing.assert_allclose(rho, [sol.rho_star_left, sol.rho_star_right], rtol=1e-12)
    # The contact velocity reached from each side through its outer wave (Toro eqs. 4.6-4.7,
    # written out here independently) must agree: this is f(p*) = 0.
    a_b = [
        (2.0 / ((gamma + 1.0) * rho_k), (gamma - 1.0) / (gamma + 1.0) * p_k)
        for rho_k, _, p_k in (left, right)
    ]
    jumps = []
    for (rho_k, _, p_k), (a_k, b_k) in zip((left, right), a_b, strict=True):
        ps = sol.p_star
        if ps > p_k:
            jumps.append((ps - p_k) * math.sqrt(a_k / (ps + b_k)))
        else:
            c_k = sound_speed(rho_k, p_k, gamma)
            jumps.append(
                2.0 * c_k / (gamma - 1.0) * ((ps / p_k) ** ((gamma - 1) / (2 * gamma)) - 1)
            )
    scale = abs(left[1]) + abs(right[1]) + sound_speed(*left[::2], gamma)
    assert left[1] - jumps[0] == pytest.approx(sol.u_star, abs=1e-10 * scale)
    assert right[1] + jumps[1] == pytest.approx(sol.u_star, abs=1e-10 * scale)


def test_contact_density_jump():
    sol = solve((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), GAMMA)
    rho, _, _ = sol.sample([sol.u_star * 0.1 - 1e-9, sol.u_star * 0.1 + 1e-9], 0.1)
    assert rho[0] - rho[1] > 0.1


@pytest.mark.parametrize(
    ("left", "right", "gamma"), PROBLEMS + [(*VACUUM, GAMMA)], ids=PROBLEM_IDS + ["vacuum"]
)
def test_initial_states_at_t0(left, right, gamma):
    x0 = 0.3
    x = np.array([-2.0, 0.0, x0 - 1e-12, x0, x0 + 1e-12, 2.0])
    rho, u, p = solve(left, right, gamma).sample(x, 0.0, x0)
    is_right = np.array([False, False, False, True, True, True])
    for out, k in zip((rho, u, p), range(3), strict=True):
        assert out.shape == x.shape and out.dtype == np.float64
        np.testing.assert_array_equal(out, np.where(is_right, right[k], left[k]))


@pytest.mark.parametrize(
    ("left", "right", "gamma"), PROBLEMS + [(*VACUUM, GAMMA)], ids=PROBLEM_IDS + ["vacuum"]
)
def test_mirror_symmetry(left, right, gamma):
    sol = solve(left, right, gamma)
    m_left = (right[0], -right[1], right[2])
    m_right = (left[0], -left[1], left[2])
    mirrored = solve(m_left, m_right, gamma)
    assert mirrored.vacuum == sol.vacuum
    assert mirrored.p_star == pytest.approx(sol.p_star, rel=1e-12, abs=1e-300)
    assert mirrored.rho_star_left == pytest.approx(sol.rho_star_right, rel=1e-12)
    assert mirrored.rho_star_right == pytest.approx(sol.rho_star_left, rel=1e-12)
    if not sol.vacuum:
        assert mirrored.u_star == pytest.approx(-sol.u_star, rel=1e-12, abs=1e-12)
    s_min, s_max = sol.wave_speeds()
    m_min, m_max = mirrored.wave_speeds()
    assert m_min == pytest.approx(-s_max, rel=1e-12) and m_max == pytest.approx(-s_min, rel=1e-12)

    rng = np.random.default_rng(1234)
    t = 0.25
    x = rng.uniform(1.2 * s_min * t, 1.2 * s_max * t, size=400)
    rho, u, p = sol.sample(x, t)
    m_rho, m_u, m_p = mirrored.sample(-x, t)
    scale_u = max(abs(left[1]), abs(right[1])) + sound_speed(*left[::2], gamma)
    np.testing.assert_allclose(m_rho, rho, rtol=1e-10, atol=1e-300)
    np.testing.assert_allclose(m_p, p, rtol=1e-10, atol=1e-300)
    np.testing.assert_allclose(m_u, -u, rtol=0, atol=1e-10 * scale_u)


@pytest.mark.parametrize(
    ("left", "right", "gamma"), PROBLEMS + [(*VACUUM, GAMMA)], ids=PROBLEM_IDS + ["vacuum"]
)
def test_wave_speeds_bracket_disturbance(left, right, gamma):
    sol = solve(left, right, gamma)
    s_min, s_max = sol.wave_speeds()
    assert s_min < s_max
    t, x0 = 0.2, -0.4
    width = (s_max - s_min) * t
    margin = 1e-9 * width
    eta = 1e-4 * width
    x_left = x0 + s_min * t - np.linspace(margin, 3.0, 50)
    x_right = x0 + s_max * t + np.linspace(margin, 3.0, 50)
    for xs, state in ((x_left, left), (x_right, right)):
        for out, value in zip(sol.sample(xs, t, x0), state, strict=True):
            np.testing.assert_array_equal(out, value)
    # Just inside each edge the state differs from the undisturbed one.
    for xs, state in ((x0 + s_min * t + eta, left), (x0 + s_max * t - eta, right)):
        inside = np.array([float(a) for a in sol.sample(xs, t, x0)])
        diff = np.abs(inside - np.array(state))
        assert np.max(diff / (np.abs(state) + 1.0)) > 1e-8, (inside, state)


def test_vacuum_generation():
    left, right = VACUUM
    sol = solve(left, right, GAMMA)
    assert isinstance(sol, RiemannSolution)
    assert sol.vacuum is True
    assert sol.p_star == 0.0 and sol.rho_star_left == 0.0 and sol.rho_star_right == 0.0
    assert math.isnan(sol.u_star)
    c = sound_speed(1.0, 0.4, GAMMA)
    tail_l = -5.0 + 2.0 * c / (GAMMA - 1.0)
    tail_r = 5.0 - 2.0 * c / (GAMMA - 1.0)
    assert tail_l < tail_r
    t = 0.5
    x = np.linspace(-8.0, 8.0, 2001)
    rho, u, p = sol.sample(x, t)
    for out in (rho, u, p):
        assert np.all(np.isfinite(out))
    assert np.all(rho >= 0.0) and np.all(p >= 0.0)
    mid = sol.sample([0.0], t)
    assert mid[0][0] == 0.0 and mid[2][0] == 0.0
    in_vacuum = (x > tail_l * t) & (x < tail_r * t)
    assert in_vacuum.sum() > 100
    assert np.all(rho[in_vacuum] == 0.0) and np.all(p[in_vacuum] == 0.0)
    # Outside the vacuum, inside the fans, the density is positive and tends to zero.
    in_fans = ((x > (-5.0 - c) * t) & (x < tail_l * t)) | ((x < (5.0 + c) * t) & (x > tail_r * t))
    assert np.all(rho[in_fans] > 0.0)
    near_edge = sol.sample([(tail_l - 1e-6) * t, (tail_r + 1e-6) * t], t)[0]
    assert np.all(near_edge < 1e-6) and np.all(near_edge > 0.0)
    # Undisturbed gas outside the rarefaction heads.
    assert sol.wave_speeds() == pytest.approx((-5.0 - c, 5.0 + c), rel=1e-14)
    assert rho[0] == 1.0 and u[0] == -5.0 and rho[-1] == 1.0 and u[-1] == 5.0


def test_threshold_of_vacuum():
    c = sound_speed(1.0, 0.4, GAMMA)
    du_crit = 2.0 / (GAMMA - 1.0) * 2.0 * c
    below = solve((1.0, -0.499 * du_crit, 0.4), (1.0, 0.499 * du_crit, 0.4), GAMMA)
    assert not below.vacuum and 0.0 < below.p_star < 1e-8
    above = solve((1.0, -0.501 * du_crit, 0.4), (1.0, 0.501 * du_crit, 0.4), GAMMA)
    assert above.vacuum


def test_convenience_sample_matches_solution():
    left, right = (1.0, 0.3, 2.0), (0.4, -0.2, 0.3)
    x = np.linspace(-1.0, 1.0, 101)
    expected = solve(left, right, 1.6).sample(x, 0.3, 0.1)
    got = sample(left, right, x, 0.3, gamma=1.6, x0=0.1)
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)
    # ... and differs from the default gamma.
    other = sample(left, right, x, 0.3, x0=0.1)
    assert not np.allclose(other[0], got[0])


def test_sample_shape_scalar_and_2d():
    sol = solve((1.0, 0.0, 1.0), (0.125, 0.0, 0.1))
    rho, u, p = sol.sample(0.1, 0.2)
    assert rho.shape == () and float(p) == pytest.approx(sol.p_star)
    x = np.linspace(-0.5, 0.5, 12).reshape(3, 4)
    rho2, _, _ = sol.sample(x, 0.2)
    assert rho2.shape == (3, 4)
    np.testing.assert_array_equal(rho2.ravel(), sol.sample(x.ravel(), 0.2)[0])


GOOD_L, GOOD_R = (1.0, 0.0, 1.0), (0.125, 0.0, 0.1)


@pytest.mark.parametrize(
    ("left", "right", "gamma", "name"),
    [
        ((0.0, 0.0, 1.0), GOOD_R, GAMMA, "left density"),
        ((-1.0, 0.0, 1.0), GOOD_R, GAMMA, "left density"),
        ((math.nan, 0.0, 1.0), GOOD_R, GAMMA, "left density"),
        (GOOD_L, (math.inf, 0.0, 0.1), GAMMA, "right density"),
        ((1.0, math.nan, 1.0), GOOD_R, GAMMA, "left velocity"),
        (GOOD_L, (0.125, -math.inf, 0.1), GAMMA, "right velocity"),
        ((1.0, 0.0, 0.0), GOOD_R, GAMMA, "left pressure"),
        (GOOD_L, (0.125, 0.0, 0.0), GAMMA, "right pressure"),
        (GOOD_L, (0.125, 0.0, -0.1), GAMMA, "right pressure"),
        (GOOD_L, (0.125, 0.0, math.nan), GAMMA, "right pressure"),
        (GOOD_L, (0.125, 0.0, "abc"), GAMMA, "right pressure"),
        ((1.0, 0.0), GOOD_R, GAMMA, "left"),
        (GOOD_L, (0.125, 0.0, 0.1, 1.0), GAMMA, "right"),
        (1.0, GOOD_R, GAMMA, "left"),
        (GOOD_L, GOOD_R, 1.0, "gamma"),
        (GOOD_L, GOOD_R, 0.5, "gamma"),
        (GOOD_L, GOOD_R, math.nan, "gamma"),
        (GOOD_L, GOOD_R, math.inf, "gamma"),
    ],
)
def test_bad_inputs(left, right, gamma, name):
    with pytest.raises(ValueError, match=name):
        solve(left, right, gamma)
    with pytest.raises(ValueError, match=name):
        sample(left, right, [0.0], 0.1, gamma=gamma)


@pytest.mark.parametrize("t", [-1e-3, -1.0, math.nan, math.inf])
def test_bad_time(t):
    sol = solve(GOOD_L, GOOD_R)
    with pytest.raises(ValueError, match=r"\bt\b"):
        sol.sample([0.0], t)
    with pytest.raises(ValueError, match=r"\bt\b"):
        sample(GOOD_L, GOOD_R, [0.0], t)


def test_bad_solver_options():
    with pytest.raises(ValueError, match="tol"):
        solve(GOOD_L, GOOD_R, tol=0.0)
    with pytest.raises(ValueError, match="max_iter"):
        solve(GOOD_L, GOOD_R, max_iter=0)
    with pytest.raises(ValueError, match="x0"):
        solve(GOOD_L, GOOD_R).sample([0.0], 0.1, x0=math.nan)
    with pytest.raises(RuntimeError):
        solve((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), max_iter=1)
