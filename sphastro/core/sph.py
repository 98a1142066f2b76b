r"""SPH density and force loops (Numba, code units, structure of arrays).

Density and smoothing length
----------------------------
For each particle the density sum and the smoothing-length relation are solved together
(Springel & Hernquist 2002; Price 2012, JCP 231, 759):

.. math::

    \rho_i = \sum_j m_j W(r_{ij}, h_i), \qquad h_i = \eta \left(\frac{m_i}{\rho_i}\right)^{1/d},

by Newton-Raphson on :math:`f(h) = \rho_\mathrm{sum}(h) - m_i (\eta / h)^d` with
:math:`f'(h) = \sum_j m_j \partial W_{ij}/\partial h + d\, m_i \eta^d / h^{d+1}`,
safeguarded by bisection. The grad-h term is

.. math::

    \Omega_i = 1 + \frac{h_i}{d\, \rho_i} \sum_j m_j \frac{\partial W_{ij}(h_i)}{\partial h_i}.

The velocity divergence (for the viscosity switch and the h prediction) is
:math:`\nabla\cdot\mathbf{v}_i = -\frac{1}{\Omega_i \rho_i}\sum_j m_j \mathbf{v}_{ij}\cdot
\nabla_i W_{ij}(h_i)`.

Forces and energy
-----------------
The symmetric form of Monaghan (1992), as in the seed lecture, with grad-h terms
(Price 2012, eqs. 35-36) and :math:`F_{ij}(h) = \partial W / \partial r`:

.. math::

    \frac{d\mathbf{v}_i}{dt} = -\sum_j m_j \left[
        \frac{P_i}{\Omega_i \rho_i^2} F_{ij}(h_i) + \frac{P_j}{\Omega_j \rho_j^2} F_{ij}(h_j)
        + \Pi_{ij} \bar F_{ij} \right] \hat{\mathbf{r}}_{ij},

.. math::

    \frac{du_i}{dt} = \frac{P_i}{\Omega_i \rho_i^2} \sum_j m_j\, w_{ij} F_{ij}(h_i)
        + \frac{1}{2}\sum_j m_j \Pi_{ij}\, w_{ij} \bar F_{ij}
        + \sum_j m_j \alpha_u v^u_{\mathrm{sig},ij} (u_i - u_j)
          \frac{1}{2}\left[\frac{F_{ij}(h_i)}{\Omega_i\rho_i}
          + \frac{F_{ij}(h_j)}{\Omega_j\rho_j}\right],

with :math:`w_{ij} = \mathbf{v}_{ij}\cdot\hat{\mathbf{r}}_{ij}`,
:math:`\bar F_{ij} = \frac{1}{2}[F_{ij}(h_i) + F_{ij}(h_j)]`. Artificial viscosity with the
signal velocity of Monaghan (1997):

.. math::

    \Pi_{ij} = -\frac{\alpha_{ij}}{2} \frac{v_{\mathrm{sig},ij}\, w_{ij}}{\bar\rho_{ij}}
    \ (w_{ij} < 0), \qquad v_{\mathrm{sig},ij} = c_i + c_j - \beta\, w_{ij},

:math:`\alpha_{ij} = (\alpha_i + \alpha_j)/2` from the switch, optionally times the
Balsara (1995) factor :math:`(f_i + f_j)/2` of the shear limiter,

.. math::

    f_i = \frac{|\nabla\cdot\mathbf{v}_i|}{|\nabla\cdot\mathbf{v}_i|
        + |\nabla\times\mathbf{v}_i| + 10^{-4} c_i / h_i}, \qquad
    \nabla\times\mathbf{v}_i = -\frac{1}{\Omega_i\rho_i}\sum_j m_j\,
        \mathbf{v}_{ij}\times\nabla_i W_{ij}(h_i),

which is near 1 in a shock (compression, no curl) and near 0 in a shear flow, where the
viscosity would otherwise act on the approach speed that the shear gives neighbours
(damping a Kelvin-Helmholtz instability or a rotating disk), and artificial conductivity
(Price 2008) with :math:`v^u_{\mathrm{sig},ij} = \sqrt{|P_i - P_j| / \bar\rho_{ij}}`, or,
in self-gravitating gas, :math:`v^u_{\mathrm{sig},ij} = |w_{ij}|` (Wadsley, Veeravalli &
Couchman 2008; Price et al. 2018): a star or planet in hydrostatic equilibrium has a
pressure gradient but no contact discontinuity, and the pressure-based speed would
conduct heat outwards from its core at rest, puffing the envelope up (measured: an
n = 1 polytrope of 2000 particles grows its 90% mass radius by 20% in two dynamical
times), whereas the velocity-based one vanishes at rest.
Every pair term is antisymmetric in :math:`i, j`, so momentum and total energy
:math:`\sum_i m_i (v_i^2/2 + u_i)` are conserved to round-off by the spatial
discretisation; the time integration adds its own (second-order) error.

Evolved density at material contacts
------------------------------------
Equal-mass particles of two materials of different density meet at a jump in their
spacing, and the kernel sum smooths the density across it: the pressures there are
the EOS's at a density between the two (a "blip"), which pushes the materials apart.
With ``evolved=True`` the density is instead a variable of its own, evolved with
the continuity equation, and the pressure force and P dV work of Colagrossi & Landrini
(2003, JCP 191, 448), as SWIFT's REMIX scheme also evolves its density (Sandnes et al.
2025):

.. math::

    \frac{d\rho_i}{dt} = \rho_i \sum_j \frac{m_j}{\rho_j}\, w_{ij} \bar F_{ij}, \qquad
    \frac{d\mathbf{v}_i}{dt} = -\sum_j m_j \left[\frac{P_i + P_j}{\rho_i \rho_j}
        + \Pi_{ij}\right] \bar F_{ij}\, \hat{\mathbf{r}}_{ij}, \qquad
    \frac{du_i}{dt} = \frac{P_i}{\rho_i} \sum_j \frac{m_j}{\rho_j}\, w_{ij} \bar F_{ij}
        + \dots,

so :math:`du_i = (P_i/\rho_i^2)\, d\rho_i` (adiabatic) and total energy is conserved
(the pair terms are antisymmetric). A density jump set at the start (iron against rock)
stays a jump: no kernel sum smooths it, so the pressures on both sides keep the EOS's
value at the material's own density. The number density :math:`\sum_j W_{ij}` still
sets h (and Omega, div v). The price: the density is tied to the particles' spacing
only through the continuity equation, and a shock leaves it a few percent off (the
docs' "Planetary matter" page measures it on Sod's tube).

All loops are gather loops (iteration ``i`` writes only row ``i``) built serial and
parallel from one source; the pair preamble of the force loop (separation, kernel slopes
at both smoothing lengths) is that of :mod:`sphastro.core.pairs`.
This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from ._jit import serial_and_parallel
from .kernels import kernel_shape
from .neighbours import displacement_spread, next_neighbour
from .pairs import gradient_factor, pair_kernel_slopes, pair_separation


def _density_impl(
    x, v, m, h, start, index, size, periodic, kid, norm, kappa, eta, tol, max_iter,
    h_limit, h_max, rho, omega, div_v, curl_v, status, active,
):  # fmt: skip
    r"""Solve rho(h), h(rho) for every particle; fill rho, omega, div_v, h in place,
    and ``curl_v`` (the magnitude of the curl, for the Balsara factor) unless it is empty.

    ``h`` holds the first guess on entry and the solution on exit. ``h_limit[i]`` is the
    largest h that the neighbour list of ``i`` covers. ``status[i]``: 0 converged,
    1 needs a larger search radius, 2 did not converge. A particle whose root lies
    beyond ``h_max`` keeps :math:`h = h_\max`, its density is the sum at that h, and
    :math:`\Omega = 1` (h no longer depends on the positions). Only the rows flagged
    in ``active`` are solved (individual time steps); the others are left as they were.
    """
    n, dim = x.shape
    want_curl = curl_v.size > 0 and dim > 1
    due = np.flatnonzero(active)  # compacted, as in the force loop (see there)
    for t in prange(due.size):
        i = due[t]
        dx = np.empty(dim)
        cap = min(h_limit[i], h_max)
        hi = min(h[i], cap)
        mi = m[i]
        etad = eta**dim
        # One pass over the list keeps the pairs that any h up to ``cap`` can reach
        # (Verlet lists hold ~(1 + skin)^d times the kernel's neighbours; the r^2 test
        # rejects the extra ones before the square root), with what the sums need: the
        # Newton-Raphson iterations then stream over these, without the list's random
        # reads of x, v and m (measured on a captured call of the 2 x 10^4 collision, all
        # particles due, 1 thread, best of 15: 81-92 ms -> 62-77 ms; same bits).
        row = start[i + 1] - start[i]
        pm = np.empty(row)
        pr2 = np.empty(row)
        pr = np.empty(row)  # its square root, once
        pvx = np.empty(row)  # (v_i - v_j) . x_ij
        pcr = np.empty((row, 3) if want_curl else (0, 3))  # (v_i - v_j) x x_ij
        reach2 = (kappa * cap) ** 2
        npair = 0
        p = start[i]
        end = start[i + 1]
        while p < end:
            j, p = next_neighbour(index, p, i)
            r2 = pair_separation(x, i, j, size, periodic, dx)
            if r2 >= reach2:
                continue
            pm[npair] = m[j]
            pr2[npair] = r2
            pr[npair] = np.sqrt(r2)
            vx = 0.0
            if j != i:
                for k in range(dim):
                    vx += (v[i, k] - v[j, k]) * dx[k]
                if want_curl:
                    wx = v[i, 0] - v[j, 0]
                    wy = v[i, 1] - v[j, 1]
                    pcr[npair, 2] = wx * dx[1] - wy * dx[0]
                    if dim > 2:
                        wz = v[i, 2] - v[j, 2]
                        pcr[npair, 0] = wy * dx[2] - wz * dx[1]
                        pcr[npair, 1] = wz * dx[0] - wx * dx[2]
            pvx[npair] = vx  # 0 for i itself (r = 0), which the sums skip
            npair += 1
        h_lo = 0.0
        h_hi = cap
        upper = False  # whether some h tried so far gave too many neighbours (fval >= 0)
        st = 2
        rho_i = 0.0
        om_i = 1.0
        dv_i = 0.0
        for _ in range(max_iter):
            inv_h = 1.0 / hi
            c_w = norm * inv_h**dim
            support2 = (kappa * hi) ** 2
            rsum = 0.0
            dsum = 0.0
            vsum = 0.0
            cx = 0.0  # the curl's sum (z only in 2D)
            cy = 0.0
            cz = 0.0
            for c in range(npair):
                r2 = pr2[c]
                if r2 >= support2:
                    continue
                q = pr[c] * inv_h
                f, df = kernel_shape(q, kid, dim)
                mj = pm[c]
                rsum += mj * c_w * f
                dsum -= mj * c_w * inv_h * (dim * f + q * df)
                if q > 0.0:
                    # v_ij . grad_i W_ij = (v_ij . x_ij) F / r with F = c_w inv_h df
                    vsum += mj * pvx[c] * c_w * inv_h * df / (q * hi)
                    if want_curl:
                        g = mj * c_w * inv_h * df / (q * hi)
                        cz += pcr[c, 2] * g  # m_j v_ij x x_ij F / r
                        if dim > 2:
                            cx += pcr[c, 0] * g
                            cy += pcr[c, 1] * g
            rho_h = mi * etad * inv_h**dim
            fval = rsum - rho_h
            fprime = dsum + dim * rho_h * inv_h
            rho_i = rsum
            om_i = 1.0 + hi / (dim * rsum) * dsum
            # (Omega is 0 where the kernel holds only i itself: a guess far too small,
            # which the iteration leaves; its div v is then not needed.)
            dv_i = -vsum / (om_i * rsum) if om_i != 0.0 else 0.0
            if fval < 0.0:
                h_lo = hi
            else:
                h_hi = hi
                upper = True
            hnew = hi - fval / fprime if fprime > 0.0 else -1.0
            if hnew <= h_lo or hnew >= h_hi:
                # Newton left the bracket: bisect, or grow geometrically while no h tried
                # has been too large. (Testing ``h_hi < cap`` instead, as this did, took a
                # root found below the cap for none: from h = cap, with too many
                # neighbours there, a Newton step below h_lo then "grew" to the cap again
                # and stopped there, at a step of zero, with the wrong h.)
                hnew = 0.5 * (h_lo + h_hi) if upper else min(1.5 * hi, cap)
            if fval < 0.0 and hi >= 0.999999 * cap:
                if h_max <= h_limit[i]:
                    # The root lies beyond h_max: h stays there, a constant, so the
                    # grad-h term is 1 (Lagrangian with fixed h_i).
                    st = 0
                    om_i = 1.0
                    dv_i = -vsum / rsum
                else:
                    st = 1  # the root lies beyond what the neighbour list covers
                break
            if abs(hnew - hi) < tol * hi:
                st = 0
                break
            hi = hnew
        h[i] = hi
        rho[i] = rho_i
        omega[i] = om_i
        div_v[i] = dv_i
        if want_curl:
            # |curl v_i| = |sum_j m_j v_ij x grad_i W_ij| / (Omega_i rho_i)
            curl_v[i] = np.sqrt(cx * cx + cy * cy + cz * cz) / (om_i * rho_i)
        status[i] = st


def _forces_impl(
    x, v, m, u, h, rho, omega, pressure, sound_speed, alpha, start, index, size, periodic,
    kid, norm, kappa, beta, alpha_u, cond_velocity, acc, du_dt, v_sig_max, active, evolved,
    drho_dt, material, shear,
):  # fmt: skip
    """Add accelerations and du/dt to ``acc`` and ``du_dt``; store the largest signal
    velocity of each particle in ``v_sig_max``. ``cond_velocity`` selects the signal
    speed of the conductivity: False for Price (2008), True for Wadsley et al. (2008).
    Only the rows flagged in ``active`` are computed (individual time steps); the
    others are left as they were. ``evolved``: the forms of an evolved density (module
    notes), whose rate is added to ``drho_dt`` (not touched otherwise). The
    conductivity acts only between particles of one ``material`` (ids per particle;
    empty: one material for all, as standard SPH has it): across a contact u jumps where
    the pressure is continuous, and conducting it would heat one side and cool the
    other. ``shear``:
    each particle's Balsara factor, which scales the viscosity by
    :math:`(f_i + f_j)/2`; empty for none."""
    n, dim = x.shape
    limited = shear.size > 0
    # sigma_d / h^(d+1) per particle, once: a power with a runtime exponent per pair
    # would cost a pow() call each.
    grad_norm = np.empty(n)
    for j in prange(n):
        grad_norm[j] = gradient_factor(h[j], norm, dim)
    # The rows due, compacted: prange gives each thread an equal run of its range, and
    # under individual time steps the particles due are bunched in index (space).
    due = np.flatnonzero(active)
    for t in prange(due.size):
        i = due[t]
        dx = np.empty(dim)
        ai = np.zeros(dim)
        dui = 0.0
        drhoi = 0.0
        hi = h[i]
        rhoi = rho[i]
        ci = sound_speed[i]
        ui = u[i]
        pi_ = pressure[i]
        xi = pi_ / (omega[i] * rhoi * rhoi)
        cwi = grad_norm[i]
        vsig_i = 2.0 * ci
        p = start[i]
        end = start[i + 1]
        while p < end:
            j, p = next_neighbour(index, p, i)
            if j == i:
                continue
            r2 = pair_separation(x, i, j, size, periodic, dx)
            ok, r, dfi, dfj = pair_kernel_slopes(r2, hi, h[j], kappa, kid, dim, True)
            if not ok:
                continue
            fi = cwi * dfi
            fj = grad_norm[j] * dfj
            inv_r = 1.0 / r
            w = 0.0
            for k in range(dim):
                w += (v[i, k] - v[j, k]) * dx[k]
            w *= inv_r
            rhoj = rho[j]
            xj = pressure[j] / (omega[j] * rhoj * rhoj)
            rho_bar = 0.5 * (rhoi + rhoj)
            f_bar = 0.5 * (fi + fj)
            vsig = ci + sound_speed[j]
            visc = 0.0
            if w < 0.0:
                vsig -= beta * w
                visc = -0.25 * (alpha[i] + alpha[j]) * vsig * w / rho_bar
                if limited:
                    visc *= 0.5 * (shear[i] + shear[j])
            if vsig > vsig_i:
                vsig_i = vsig
            mj = m[j]
            if evolved:
                pij = pi_ / (rhoi * rhoj)
                scal = mj * ((pij + pressure[j] / (rhoi * rhoj)) + visc) * f_bar * inv_r
                dui += mj * (pij + 0.5 * visc) * f_bar * w
                drhoi += mj / rhoj * f_bar * w
            else:
                scal = mj * (xi * fi + xj * fj + visc * f_bar) * inv_r
                # P dV work and viscous heating
                dui += mj * (xi * fi + 0.5 * visc * f_bar) * w
            for k in range(dim):
                ai[k] -= scal * dx[k]
            # Artificial conductivity: Price (2008), or Wadsley et al. (2008) where
            # gravity holds a pressure gradient in equilibrium (see the module notes).
            if material.size and material[i] != material[j]:
                continue
            if cond_velocity:
                vsig_u = abs(w)
            else:
                vsig_u = np.sqrt(abs(pi_ - pressure[j]) / rho_bar)
            dui += (
                mj * alpha_u * vsig_u * (ui - u[j])
                * 0.5 * (fi / (omega[i] * rhoi) + fj / (omega[j] * rhoj))
            )  # fmt: skip
        for k in range(dim):
            acc[i, k] += ai[k]
        du_dt[i] += dui
        if evolved:
            drho_dt[i] += rhoi * drhoi
        v_sig_max[i] = vsig_i


@njit(cache=True)
def predict_smoothing_length(h, div_v, dt, dim):
    """First guess of h after ``dt`` from the continuity equation, dh/dt = h div(v) / d
    (the exponent is capped at +-0.5 so a wild div(v) cannot throw the guess far)."""
    for i in range(h.size):
        e = div_v[i] * dt / dim
        h[i] *= np.exp(min(max(e, -0.5), 0.5)) if abs(e) > 1e-3 else 1.0 + e * (1.0 + 0.5 * e)


@njit(cache=True)
def viscosity_switch_rate(alpha, div_v, h, sound_speed, alpha_min, alpha_max, decay, out):
    """Add the Morris & Monaghan (1997) d(alpha)/dt to ``out``; clip alpha to its range."""
    for i in range(alpha.size):
        a = min(max(alpha[i], alpha_min), alpha_max)
        alpha[i] = a
        source = max(-div_v[i], 0.0) * (alpha_max - a)
        out[i] += source - (a - alpha_min) * decay * sound_speed[i] / h[i]


@njit(cache=True)
def balsara_factor(div_v, curl_v, sound_speed, h, out):
    """The Balsara (1995) factor of each particle (module notes) into ``out``."""
    for i in range(out.size):
        d = abs(div_v[i])
        total = d + curl_v[i] + 1e-4 * sound_speed[i] / h[i]
        out[i] = d / total if total > 0.0 else 1.0  # (gas at rest without pressure)


@njit(cache=True)
def hydro_timestep(h, v_sig, u, du_dt, courant, energy_factor):
    """min_i of the Courant limit ``C h_i / v_sig,i`` and, where u falls,
    ``C_u u_i / |du_i/dt|``."""
    dt = np.inf
    for i in range(h.size):
        dt = min(dt, courant * h[i] / v_sig[i])
        if du_dt[i] < 0.0:
            dt = min(dt, energy_factor * u[i] / -du_dt[i])
    return dt


@njit(cache=True)
def _displacements(x, x_ref, size, periodic, delta):
    """delta = x - x_ref (minimum image on periodic axes)."""
    n, dim = x.shape
    for i in range(n):
        for k in range(dim):
            d = x[i, k] - x_ref[i, k]
            if periodic[k]:
                d -= size[k] * np.round(d / size[k])
            delta[i, k] = d


@njit(cache=True)
def _limit_from_spread(r_build, spread, kappa, h_limit):
    lowest = np.inf
    for i in range(r_build.size):
        h_limit[i] = (r_build[i] - spread[i]) / kappa
        lowest = min(lowest, h_limit[i])
    return lowest


def verlet_h_limit(x, x_ref, r_build, kappa, lo, size, periodic, cell_size, h_limit,
                   parallel=True, coarse_size=None):  # fmt: skip
    r"""Fill ``h_limit`` with the largest h each particle's Verlet list still covers.

    Lists built at positions ``x_ref`` with radii R hold every pair with
    :math:`r < \max(R_i, R_j)`. A missing pair can since have closed in by
    :math:`|\delta_i - \delta_j|`, its relative displacement. Let :math:`s_i` bound
    :math:`|\delta_i - \delta_j|` over every j now within :math:`R_i` of i
    (:func:`sphastro.core.neighbours.displacement_spread`: the spread of the
    displacements in the cells around i). Then every pair closer than
    :math:`\kappa\max(h_i, h_j)` is listed as long as

    .. math:: \kappa h_i \le R_i - s_i \quad \text{for all } i.

    Proof: if :math:`h_i \ge h_j` and :math:`r_{ij} < \kappa h_i \le R_i`, j is in the
    cells around i, so :math:`r_{ij} \ge r_{ij}^{build} - s_i \ge R_i - s_i \ge
    \kappa h_i`, a contradiction. Unlike the global bound
    :math:`\delta_i + \max_j \delta_j`, this is Galilean-relative and local: two
    planets on a collision course, or a remnant with fast debris far away, do not force
    rebuilds of the lists of particles that moved together. Returns ``min(h_limit)``.
    """
    delta = np.empty_like(x)
    _displacements(x, x_ref, size, periodic, delta)
    spread = displacement_spread(x, delta, r_build, lo, size, periodic, cell_size, coarse_size,
                                 parallel=parallel)  # fmt: skip
    return _limit_from_spread(r_build, spread, kappa, h_limit)


_density_serial, _density_parallel = serial_and_parallel(_density_impl)
_forces_serial, _forces_parallel = serial_and_parallel(_forces_impl)


def density(*args, parallel=True):
    """Dispatch to the serial or parallel density loop (same arguments as the loop)."""
    return (_density_parallel if parallel else _density_serial)(*args)


def forces(*args, parallel=True):
    """Dispatch to the serial or parallel force loop (same arguments as the loop)."""
    return (_forces_parallel if parallel else _forces_serial)(*args)
