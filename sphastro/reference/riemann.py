r"""Exact Riemann solver for the one-dimensional Euler equations of an ideal gas.

This module is an independent reference solution (pure NumPy) against which the
SPH code can be tested, for example on Sod's shock tube. All quantities are
dimensionless floats.

The solver follows chapter 4 of Toro (2009): the star-region pressure is the root
of Toro's pressure function, found by Newton-Raphson iteration from an adaptive
initial guess; the star densities follow from the shock (Rankine-Hugoniot) or
isentropic relations, and the self-similar solution is sampled on the wave
pattern (shocks, rarefaction fans including their interior, and the contact
discontinuity). Initial data that generate vacuum are handled as in Toro's
section 4.6: two rarefactions separated by a vacuum region.

Examples
--------
Sod's shock tube (Toro's test 1):

>>> from sphastro.reference.riemann import solve
>>> sol = solve((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), gamma=1.4)
>>> round(sol.p_star, 5), round(sol.u_star, 5)
(0.30313, 0.92745)
>>> rho, u, p = sol.sample([-0.3, 0.0, 0.3], t=0.2)

References
----------
E. F. Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics: A Practical
Introduction*, 3rd edition, Springer, Berlin Heidelberg, 2009, chapter 4 ("The
Riemann problem for the Euler equations").
"""

import math

import numpy as np

__all__ = ["RiemannSolution", "sample", "solve"]


def _check_real(value, name):
    """Return ``value`` as a finite float or raise ValueError naming ``name``."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def _check_state(state, side):
    """Validate a ``(density, velocity, pressure)`` triple; ``side`` is 'left' or 'right'."""
    try:
        values = tuple(state)
    except TypeError:
        raise ValueError(
            f"{side} state must be a (density, velocity, pressure) triple, got {state!r}"
        ) from None
    if len(values) != 3:
        raise ValueError(
            f"{side} state must have length 3 (density, velocity, pressure), got length "
            f"{len(values)}"
        )
    rho = _check_real(values[0], f"{side} density")
    u = _check_real(values[1], f"{side} velocity")
    p = _check_real(values[2], f"{side} pressure")
    if rho <= 0.0:
        raise ValueError(f"{side} density must be > 0, got {rho!r}")
    if p <= 0.0:
        raise ValueError(f"{side} pressure must be > 0, got {p!r}")
    return rho, u, p


def _check_gamma(gamma):
    g = _check_real(gamma, "gamma")
    if g <= 1.0:
        raise ValueError(f"gamma must be > 1, got {g!r}")
    return g


def _pressure_function(p, rho_k, p_k, c_k, gamma):
    """Toro's :math:`f_K(p)` and its derivative for one side (Toro eqs. 4.6, 4.7, 4.37)."""
    if p > p_k:  # shock
        a_k = 2.0 / ((gamma + 1.0) * rho_k)
        b_k = (gamma - 1.0) / (gamma + 1.0) * p_k
        q = math.sqrt(a_k / (b_k + p))
        f = (p - p_k) * q
        df = q * (1.0 - 0.5 * (p - p_k) / (b_k + p))
    else:  # rarefaction
        ratio = p / p_k
        f = 2.0 * c_k / (gamma - 1.0) * (ratio ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)
        df = ratio ** (-(gamma + 1.0) / (2.0 * gamma)) / (rho_k * c_k)
    return f, df


def _initial_guess(left, right, c_l, c_r, gamma):
    """Adaptive initial guess for the star pressure (Toro section 4.3.2, routine GUESSP)."""
    rho_l, u_l, p_l = left
    rho_r, u_r, p_r = right
    q_user = 2.0
    p_min, p_max = min(p_l, p_r), max(p_l, p_r)
    # Primitive-variable (PVRS) guess, eq. 4.47.
    c_up = 0.25 * (rho_l + rho_r) * (c_l + c_r)
    p_pv = max(0.0, 0.5 * (p_l + p_r) + 0.5 * (u_l - u_r) * c_up)
    if p_max / p_min <= q_user and p_min <= p_pv <= p_max:
        return p_pv
    if p_pv < p_min:
        # Two-rarefaction guess, eq. 4.46 (exact when both waves are rarefactions).
        z = (gamma - 1.0) / (2.0 * gamma)
        num = c_l + c_r - 0.5 * (gamma - 1.0) * (u_r - u_l)
        den = c_l / p_l**z + c_r / p_r**z
        return (num / den) ** (1.0 / z)
    # Two-shock guess, eq. 4.48, with the PVRS value as the estimate p_0.
    g_l = math.sqrt((2.0 / ((gamma + 1.0) * rho_l)) / ((gamma - 1.0) / (gamma + 1.0) * p_l + p_pv))
    g_r = math.sqrt((2.0 / ((gamma + 1.0) * rho_r)) / ((gamma - 1.0) / (gamma + 1.0) * p_r + p_pv))
    return (g_l * p_l + g_r * p_r - (u_r - u_l)) / (g_l + g_r)


class RiemannSolution:
    r"""Exact solution of the Riemann problem; built by `solve`.

    Attributes
    ----------
    gamma : float
        Ratio of specific heats.
    left, right : tuple of float
        Initial states ``(density, velocity, pressure)`` left and right of the diaphragm.
    p_star : float
        Pressure in the star region between the two nonlinear waves (0 with vacuum).
    u_star : float
        Velocity of the star region, i.e. of the contact discontinuity; ``nan`` when
        the data generate vacuum (there is no contact then).
    rho_star_left, rho_star_right : float
        Densities of the star region left and right of the contact (0 with vacuum).
    vacuum : bool
        True when the data violate the pressure positivity condition, so that two
        rarefactions separated by a vacuum region appear (Toro section 4.6).

    Notes
    -----
    The solution is self-similar, a function of :math:`\xi = (x - x_0)/t` only. Inside
    the left rarefaction fan (Toro eq. 4.56)

    .. math::

        \rho = \rho_L \left[\frac{2}{\gamma+1}
               + \frac{\gamma-1}{(\gamma+1) c_L}(u_L - \xi)\right]^{2/(\gamma-1)}, \quad
        u = \frac{2}{\gamma+1}\left[c_L + \frac{\gamma-1}{2} u_L + \xi\right], \quad
        p = p_L \left[\frac{2}{\gamma+1}
            + \frac{\gamma-1}{(\gamma+1) c_L}(u_L - \xi)\right]^{2\gamma/(\gamma-1)},

    and symmetrically inside the right fan (eq. 4.63). The left shock moves with speed

    .. math::

        S_L = u_L - c_L \sqrt{\frac{\gamma+1}{2\gamma}\frac{p_*}{p_L}
              + \frac{\gamma-1}{2\gamma}},

    the right one with :math:`S_R = u_R + c_R \sqrt{\ldots}` (eqs. 4.52, 4.59). With
    vacuum, the fans end at :math:`S_{*L} = u_L + 2 c_L/(\gamma-1)` and
    :math:`S_{*R} = u_R - 2 c_R/(\gamma-1)`, and between them density and pressure are
    zero (Toro section 4.6). The velocity returned in the vacuum region is
    :math:`u = \xi`, which is continuous with both fan tails.
    """

    def __init__(self, gamma, left, right, p_star, u_star, rho_star_left, rho_star_right, vacuum):
        self.gamma = float(gamma)
        self.left = tuple(float(v) for v in left)
        self.right = tuple(float(v) for v in right)
        self.p_star = float(p_star)
        self.u_star = float(u_star)
        self.rho_star_left = float(rho_star_left)
        self.rho_star_right = float(rho_star_right)
        self.vacuum = bool(vacuum)

    def __repr__(self):
        return (
            f"RiemannSolution(gamma={self.gamma!r}, left={self.left!r}, right={self.right!r}, "
            f"p_star={self.p_star!r}, u_star={self.u_star!r}, "
            f"rho_star_left={self.rho_star_left!r}, rho_star_right={self.rho_star_right!r}, "
            f"vacuum={self.vacuum!r})"
        )

    def _sound_speeds(self):
        g = self.gamma
        return math.sqrt(g * self.left[2] / self.left[0]), math.sqrt(
            g * self.right[2] / self.right[0]
        )

    def _left_shock(self):
        return (not self.vacuum) and self.p_star > self.left[2]

    def _right_shock(self):
        return (not self.vacuum) and self.p_star > self.right[2]

    def wave_speeds(self):
        r"""Speeds of the outermost wave edges.

        Returns
        -------
        s_min : float
            Speed of the leftmost wave edge: the left shock speed :math:`S_L`, or the
            head speed :math:`u_L - c_L` of the left rarefaction.
        s_max : float
            Speed of the rightmost wave edge: the right shock speed :math:`S_R`, or the
            head speed :math:`u_R + c_R` of the right rarefaction.

        Notes
        -----
        Outside :math:`x_0 + s_\mathrm{min} t \le x \le x_0 + s_\mathrm{max} t` the gas
        is in its initial, undisturbed state.
        """
        g = self.gamma
        rho_l, u_l, p_l = self.left
        rho_r, u_r, p_r = self.right
        c_l, c_r = self._sound_speeds()
        if self._left_shock():
            s_min = u_l - c_l * math.sqrt(
                (g + 1.0) / (2.0 * g) * self.p_star / p_l + (g - 1.0) / (2.0 * g)
            )
        else:
            s_min = u_l - c_l
        if self._right_shock():
            s_max = u_r + c_r * math.sqrt(
                (g + 1.0) / (2.0 * g) * self.p_star / p_r + (g - 1.0) / (2.0 * g)
            )
        else:
            s_max = u_r + c_r
        return s_min, s_max

    def sample(self, x, t, x0=0.0):
        """Sample the solution at positions ``x`` and time ``t``.

        Parameters
        ----------
        x : array_like
            Positions.
        t : float
            Time, ``t >= 0``.
        x0 : float, optional
            Position of the diaphragm at ``t = 0`` (default 0).

        Returns
        -------
        density, velocity, pressure : numpy.ndarray
            Float arrays with the shape of ``x``. At ``t == 0`` these are the initial
            states: the left state for ``x < x0`` and the right state for ``x >= x0``.
            In a vacuum region density and pressure are 0 and the velocity is
            ``(x - x0) / t``.

        Raises
        ------
        ValueError
            If ``t`` is negative or not finite, or ``x0`` is not finite.
        """
        t = _check_real(t, "t")
        if t < 0.0:
            raise ValueError(f"t must be >= 0, got {t!r}")
        x0 = _check_real(x0, "x0")
        x = np.asarray(x, dtype=float)
        g = self.gamma
        rho_l, u_l, p_l = self.left
        rho_r, u_r, p_r = self.right

        if t == 0.0:
            is_right = x >= x0
            return (
                np.where(is_right, rho_r, rho_l),
                np.where(is_right, u_r, u_l),
                np.where(is_right, p_r, p_l),
            )

        xi = (x - x0) / t
        c_l, c_r = self._sound_speeds()
        s_min, s_max = self.wave_speeds()

        # Left rarefaction fan, Toro eq. 4.56 (clipped at the vacuum edge).
        base = 2.0 / (g + 1.0) + (g - 1.0) / ((g + 1.0) * c_l) * (u_l - xi)
        base = np.maximum(base, 0.0)
        fan_l = (
            rho_l * base ** (2.0 / (g - 1.0)),
            2.0 / (g + 1.0) * (c_l + 0.5 * (g - 1.0) * u_l + xi),
            p_l * base ** (2.0 * g / (g - 1.0)),
        )
        # Right rarefaction fan, Toro eq. 4.63.
        base = 2.0 / (g + 1.0) - (g - 1.0) / ((g + 1.0) * c_r) * (u_r - xi)
        base = np.maximum(base, 0.0)
        fan_r = (
            rho_r * base ** (2.0 / (g - 1.0)),
            2.0 / (g + 1.0) * (-c_r + 0.5 * (g - 1.0) * u_r + xi),
            p_r * base ** (2.0 * g / (g - 1.0)),
        )

        zeros = np.zeros_like(xi)
        if self.vacuum:
            tail_l = u_l + 2.0 * c_l / (g - 1.0)
            tail_r = u_r - 2.0 * c_r / (g - 1.0)
            star_l = star_r = (zeros, xi, zeros)  # vacuum
            split = 0.5 * (tail_l + tail_r)
        else:
            star_l = (zeros + self.rho_star_left, zeros + self.u_star, zeros + self.p_star)
            star_r = (zeros + self.rho_star_right, zeros + self.u_star, zeros + self.p_star)
            tail_l = self.u_star - c_l * (self.p_star / p_l) ** ((g - 1.0) / (2.0 * g))
            tail_r = self.u_star + c_r * (self.p_star / p_r) ** ((g - 1.0) / (2.0 * g))
            split = self.u_star

        # Left of the contact (or of the middle of the vacuum region).
        undisturbed_l = xi <= s_min
        if self._left_shock():
            side_l = [np.where(undisturbed_l, w, s) for w, s in zip(self.left, star_l, strict=True)]
        else:
            side_l = [
                np.where(undisturbed_l, w, np.where(xi > tail_l, s, f))
                for w, s, f in zip(self.left, star_l, fan_l, strict=True)
            ]
        # Right of the contact.
        undisturbed_r = xi >= s_max
        if self._right_shock():
            side_r = [
                np.where(undisturbed_r, w, s) for w, s in zip(self.right, star_r, strict=True)
            ]
        else:
            side_r = [
                np.where(undisturbed_r, w, np.where(xi < tail_r, s, f))
                for w, s, f in zip(self.right, star_r, fan_r, strict=True)
            ]
        on_left = xi <= split
        rho, u, p = (np.where(on_left, a, b) for a, b in zip(side_l, side_r, strict=True))
        return rho, u, p


def solve(left, right, gamma=1.4, *, tol=1e-12, max_iter=100):
    r"""Solve the Riemann problem for the 1D Euler equations of an ideal gas exactly.

    Parameters
    ----------
    left, right : sequence of float
        Initial states ``(density, velocity, pressure)`` left and right of the
        diaphragm; density and pressure must be positive.
    gamma : float, optional
        Ratio of specific heats, ``gamma > 1`` (default 1.4).
    tol : float, optional
        Newton-Raphson stops when the relative change of the pressure,
        :math:`2|p_{k+1} - p_k|/(p_{k+1} + p_k)`, is below ``tol``.
    max_iter : int, optional
        Maximum number of iterations.

    Returns
    -------
    RiemannSolution
        The star state and a sampler for the full solution.

    Raises
    ------
    ValueError
        For invalid input; the message names the offending argument (for example
        "left density", "right pressure", "gamma").
    RuntimeError
        If the iteration does not converge within ``max_iter`` iterations.

    Notes
    -----
    The star pressure :math:`p_*` is the root of Toro's pressure function (eqs. 4.5-4.7)

    .. math::

        f(p) = f_L(p, W_L) + f_R(p, W_R) + (u_R - u_L) = 0,

        f_K(p) = \begin{cases}
            (p - p_K) \left[\dfrac{A_K}{p + B_K}\right]^{1/2} & p > p_K \text{ (shock)},\\
            \dfrac{2 c_K}{\gamma - 1}\left[\left(\dfrac{p}{p_K}\right)^{(\gamma-1)/(2\gamma)}
            - 1\right] & p \le p_K \text{ (rarefaction)},
        \end{cases}

    with :math:`A_K = 2/((\gamma+1)\rho_K)`, :math:`B_K = p_K(\gamma-1)/(\gamma+1)` and
    :math:`c_K = \sqrt{\gamma p_K/\rho_K}`. The function is monotone and concave, and
    Newton-Raphson starts from Toro's adaptive guess (PVRS, two-rarefaction or
    two-shock approximation, section 4.3.2); a bisection step is taken should an
    iterate leave the bracket of the root. Then (eq. 4.9)

    .. math::

        u_* = \tfrac{1}{2}(u_L + u_R) + \tfrac{1}{2}\left[f_R(p_*) - f_L(p_*)\right],

    and the star densities follow from the shock relation (eqs. 4.50, 4.57) or the
    isentropic relation (eqs. 4.53, 4.60),

    .. math::

        \rho_{*K} = \rho_K \frac{p_*/p_K + (\gamma-1)/(\gamma+1)}
                    {(\gamma-1)/(\gamma+1)\, p_*/p_K + 1} \quad (p_* > p_K), \qquad
        \rho_{*K} = \rho_K \left(\frac{p_*}{p_K}\right)^{1/\gamma} \quad (p_* \le p_K).

    A positive star pressure exists only if the pressure positivity condition
    (eq. 4.40)

    .. math::

        \frac{2}{\gamma - 1}(c_L + c_R) > u_R - u_L

    holds. Otherwise the data generate vacuum (section 4.6): the result has
    ``vacuum=True``, ``p_star = 0``, zero star densities and ``u_star = nan``.

    References
    ----------
    E. F. Toro, *Riemann Solvers and Numerical Methods for Fluid Dynamics: A
    Practical Introduction*, 3rd edition, Springer, 2009, chapter 4.
    """
    left = _check_state(left, "left")
    right = _check_state(right, "right")
    gamma = _check_gamma(gamma)
    tol = _check_real(tol, "tol")
    if tol <= 0.0:
        raise ValueError(f"tol must be > 0, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer, got {max_iter!r}")

    rho_l, u_l, p_l = left
    rho_r, u_r, p_r = right
    c_l = math.sqrt(gamma * p_l / rho_l)
    c_r = math.sqrt(gamma * p_r / rho_r)
    du = u_r - u_l

    if 2.0 / (gamma - 1.0) * (c_l + c_r) <= du:
        nan = float("nan")
        return RiemannSolution(gamma, left, right, 0.0, nan, 0.0, 0.0, True)

    # Newton-Raphson on the concave, increasing f, with a bracket [lo, hi] kept as a
    # safeguard: f(0) < 0 by the positivity condition.
    p = _initial_guess(left, right, c_l, c_r, gamma)
    lo, hi = 0.0, math.inf
    if not p > 0.0:
        p = 0.5 * min(p_l, p_r)
    for _ in range(max_iter):
        f_l, df_l = _pressure_function(p, rho_l, p_l, c_l, gamma)
        f_r, df_r = _pressure_function(p, rho_r, p_r, c_r, gamma)
        f = f_l + f_r + du
        if f == 0.0:
            break
        if f < 0.0:
            lo = max(lo, p)
        else:
            hi = min(hi, p)
        p_new = p - f / (df_l + df_r)
        if not lo < p_new < hi:
            p_new = 0.5 * (lo + hi) if math.isfinite(hi) else 2.0 * p
        change = 2.0 * abs(p_new - p) / (p_new + p)
        p = p_new
        if change < tol:
            break
    else:
        raise RuntimeError(
            f"exact Riemann solver did not converge in {max_iter} iterations (p={p!r})"
        )

    f_l, _ = _pressure_function(p, rho_l, p_l, c_l, gamma)
    f_r, _ = _pressure_function(p, rho_r, p_r, c_r, gamma)
    u_star = 0.5 * (u_l + u_r) + 0.5 * (f_r - f_l)

    g6 = (gamma - 1.0) / (gamma + 1.0)

    def star_density(rho_k, p_k):
        ratio = p / p_k
        if p > p_k:
            return rho_k * (ratio + g6) / (g6 * ratio + 1.0)
        return rho_k * ratio ** (1.0 / gamma)

    return RiemannSolution(
        gamma, left, right, p, u_star, star_density(rho_l, p_l), star_density(rho_r, p_r), False
    )


def sample(left, right, x, t, *, gamma=1.4, x0=0.0):
    """Sample the exact solution of a Riemann problem; see `solve` and `RiemannSolution`.

    Equivalent to ``solve(left, right, gamma).sample(x, t, x0)``.

    Parameters
    ----------
    left, right : sequence of float
        Initial states ``(density, velocity, pressure)``.
    x : array_like
        Positions.
    t : float
        Time, ``t >= 0``.
    gamma : float, optional
        Ratio of specific heats (default 1.4).
    x0 : float, optional
        Position of the diaphragm (default 0).

    Returns
    -------
    density, velocity, pressure : numpy.ndarray
        Float arrays with the shape of ``x``.

    Raises
    ------
    ValueError
        For invalid states, ``gamma``, ``t`` or ``x0``; the message names the argument.
    """
    t = _check_real(t, "t")
    if t < 0.0:
        raise ValueError(f"t must be >= 0, got {t!r}")
    return solve(left, right, gamma).sample(x, t, x0)
