r"""Tree walk of self-gravity: groups of targets, interaction lists and their sums.

The walk is shared by groups of targets (Barnes 1990, as in GADGET-4 and Bonsai): runs of
at most ``GROUP_SIZE`` particles contiguous in tree order (a node, or consecutive small
sibling nodes). A group has a bounding sphere of centre :math:`\mathbf{c}_g` and radius
:math:`r_g` and a largest softening length :math:`\epsilon_g`;

.. math::

    d_g = |\mathbf{x}_\mathrm{com} - \mathbf{c}_g| - r_g

is a lower bound on the distance from any of its targets to a node's centre of mass. The
tree is walked once per group, and a node of side :math:`\ell` is used as a multipole when

.. math::

    \ell < \theta\, d_g, \qquad d_g > b_\mathrm{max} + \kappa \max(\epsilon_g,
    \epsilon_\mathrm{node}),

which implies, for every target :math:`i` of the group at distance :math:`d \ge d_g`, the
per-target criterion :math:`\ell / d < \theta`, :math:`d > b_\mathrm{max} + \kappa
\max(\epsilon_i, \epsilon_\mathrm{node})`: the second condition keeps softened
interactions exact (no particle of the node lies within the softening support of the
target, or the target within theirs), and the criterion is stricter than a walk per target,
so errors at a given :math:`\theta` are smaller. For Plummer softening, which is not
compact, :math:`\kappa = 0` here and the expansion is softened with the pair rule
:math:`\epsilon_{ij}^2 = (\epsilon_i^2 + \epsilon_j^2)/2` (node: its mass-weighted mean
:math:`\epsilon_j^2`). Accepted nodes contribute

.. math::

    \phi = -G\left[\frac{M}{d} + \frac{\mathbf{d}^T Q \mathbf{d}}{2 d^5}\right],\qquad
    \mathbf{a} = -G\left[\frac{M \mathbf{d}}{d^3} - \frac{Q\mathbf{d}}{d^5}
        + \frac{5}{2}\frac{(\mathbf{d}^T Q \mathbf{d})\,\mathbf{d}}{d^7}\right],

with :math:`\mathbf{d}` from the node's centre of mass to the target.

With a force accuracy :math:`\alpha > 0` (the relative, or adaptive, opening criterion of
Salmon & Warren 1994, as GADGET's and SWIFT's ``epsilon_fmm``), a node that passes the
geometric test (:math:`\theta` is then the largest opening angle allowed) is also
required to keep the term the quadrupole expansion drops, the octupole, below a fraction
of the target's acceleration:

.. math::

    \frac{G M b_\mathrm{max}^3}{d_g^5} \le \alpha\, \min_{i \in g}
    |\mathbf{a}_i^\mathrm{old}|,

with :math:`\mathbf{a}^\mathrm{old}` the targets' last accelerations (``amag``,
:math:`|\mathbf{a}|/G`). Far from where the mass is, or where the acceleration is
large, nodes are taken at up to :math:`\theta` that the fixed criterion would open; a
group with a target of zero (unknown) acceleration uses the geometric test alone.

The particles of
opened leaves are summed pair by pair (with Plummer softening, all softened): with kernel
softening those with :math:`|\mathbf{x}_j - \mathbf{c}_g| -
r_g > \kappa \max(\epsilon_g, \epsilon_j)` are beyond both kernel supports for every target
of the group (Newtonian); for the others each target tests
:math:`r_{ij} \ge \kappa \max(\epsilon_i, \epsilon_j)` (Newtonian) and softens the rest as
:func:`~sphastro.core.softening.softened_pair` does, skipping itself.

The walk fills, per group, contiguous interaction lists (multipoles, Newtonian particles,
possibly softened particles); every target of the group then sums them in tight loops
that LLVM vectorises, and writes only its own row. Groups run in parallel with ``prange``.
Only the targets flagged in ``active`` are summed (individual time steps: the particles
whose step ends now), and a group without one is not walked; the other rows of the
output are left as they were.

The tree comes from :func:`sphastro.core.gravity.tree.build_tree`; the walk takes its
arrays unpacked (``*tree``).

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel
from ..softening import kernel_term

# The interaction-list loops may be reassociated (so that LLVM vectorises their sums) and
# divide without Python's zero check; square roots and divisions stay exact IEEE operations.
# No "contract": with it, whether a*b + c becomes one fused multiply-add differed between
# the code Numba runs right after compiling and the code it loads from its cache, so a run
# on a fresh install differed in the last bits from the same run later (and a killed run
# resumed from a warm cache did not end bit for bit where an uninterrupted one did).
_FAST = {"reassoc", "nsz"}

GROUP_SIZE = 32
"""Most targets that share one walk (a run of sibling subtrees, contiguous in tree order)."""


@njit(cache=True)
def _groups(first, n_child, start, count, group_size):
    """Split the tree order into groups of nearby targets: ``(begin, end)`` rows.

    A node holding at most ``group_size`` particles (or a leaf) is one group; the children
    of a larger node are walked in order, and consecutive small ones are merged while the
    merged count stays within ``group_size``."""
    out = np.empty((count.size, 2), dtype=np.int64)
    n_out = 0
    stack = np.empty(1024, dtype=np.int64)
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        nd = stack[top]
        if count[nd] <= group_size or n_child[nd] == 0:
            out[n_out, 0] = start[nd]
            out[n_out, 1] = start[nd] + count[nd]
            n_out += 1
            continue
        # Children are contiguous in tree order, each a contiguous range.
        big = np.empty(8, dtype=np.int64)
        n_big = 0
        open_b = -1
        open_e = -1
        for c in range(first[nd], first[nd] + n_child[nd]):
            if count[c] > group_size and n_child[c] > 0:
                big[n_big] = c
                n_big += 1
                continue
            s = start[c]
            e = s + count[c]
            if open_b >= 0 and open_e == s and e - open_b <= group_size:
                open_e = e
            else:
                if open_b >= 0:
                    out[n_out, 0] = open_b
                    out[n_out, 1] = open_e
                    n_out += 1
                open_b = s
                open_e = e
        if open_b >= 0:
            out[n_out, 0] = open_b
            out[n_out, 1] = open_e
            n_out += 1
        if top + n_big > stack.size:
            grown = np.empty(2 * stack.size + n_big, dtype=np.int64)
            grown[: stack.size] = stack
            stack = grown
        for b in range(n_big - 1, -1, -1):
            stack[top] = big[b]
            top += 1
    return out[:n_out]


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _sum_particles(xi, yi, zi, e2i, pl, n):
    """Pair sums over a particle list (rows of ``pl``: x, y, z, m, and half the softening^2
    for Plummer or 0): unsoftened, or Plummer with ``s^2 = r^2 + e2i + pl[4]``."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    ph = 0.0
    px = pl[0]
    py = pl[1]
    pz = pl[2]
    pm = pl[3]
    pe2 = pl[4]
    for k in range(n):
        dx = xi - px[k]
        dy = yi - py[k]
        dz = zi - pz[k]
        s2 = dx * dx + dy * dy + dz * dz + e2i + pe2[k]
        inv = 1.0 / np.sqrt(s2)
        mi = pm[k] * inv
        gm = mi * inv * inv
        ax -= gm * dx
        ay -= gm * dy
        az -= gm * dz
        ph -= mi
    return ax, ay, az, ph


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _sum_outside(xi, yi, zi, ki, t, pl, slot, n, inside):
    """Newtonian pair sums over the particles of a list (rows: x, y, z, m, kappa eps) that
    lie beyond both kernel supports, ``r >= max(ki, kappa eps_j)``. The others, except
    slot ``t`` (the target itself), are flagged in ``inside`` for ``_sum_inside``: one
    comparison decides each pair, so none is counted twice or missed."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    ph = 0.0
    px = pl[0]
    py = pl[1]
    pz = pl[2]
    pm = pl[3]
    pk = pl[4]
    for k in range(n):
        dx = xi - px[k]
        dy = yi - py[k]
        dz = zi - pz[k]
        r2 = dx * dx + dy * dy + dz * dz
        lim = max(ki, pk[k])
        out = r2 >= lim * lim
        inside[k] = (not out) & (slot[k] != t)
        inv = 1.0 / np.sqrt(r2 if out else 1.0)
        mi = pm[k] * inv if out else 0.0
        gm = mi * inv * inv
        ax -= gm * dx
        ay -= gm * dy
        az -= gm * dz
        ph -= mi
    return ax, ay, az, ph


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _sum_nodes(xi, yi, zi, e2i, nl, n):
    """Monopole + quadrupole sums over a node list (rows of ``nl``: com xyz, mass, Q xx yy
    zz xy xz yz, and half the mean softening^2 for Plummer or 0)."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    ph = 0.0
    cx = nl[0]
    cy = nl[1]
    cz = nl[2]
    mm = nl[3]
    qxx = nl[4]
    qyy = nl[5]
    qzz = nl[6]
    qxy = nl[7]
    qxz = nl[8]
    qyz = nl[9]
    ne2 = nl[10]
    for k in range(n):
        dx = xi - cx[k]
        dy = yi - cy[k]
        dz = zi - cz[k]
        s2 = dx * dx + dy * dy + dz * dz + e2i + ne2[k]
        inv = 1.0 / np.sqrt(s2)
        inv2 = inv * inv
        inv3 = inv2 * inv
        inv5 = inv3 * inv2
        qdx = qxx[k] * dx + qxy[k] * dy + qxz[k] * dz
        qdy = qxy[k] * dx + qyy[k] * dy + qyz[k] * dz
        qdz = qxz[k] * dx + qyz[k] * dy + qzz[k] * dz
        dqd = dx * qdx + dy * qdy + dz * qdz
        f = mm[k] * inv3 + 2.5 * dqd * inv5 * inv2
        ax += -f * dx + qdx * inv5
        ay += -f * dy + qdy * inv5
        az += -f * dz + qdz * inv5
        ph -= mm[k] * inv + 0.5 * dqd * inv5
    return ax, ay, az, ph


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _sum_inside(xi, yi, zi, inv_ei, pl, n, inside, idx, kid, mass_t, phi_t, dmass_t, central,
                kappa):  # fmt: skip
    """Kernel-softened pair sums over the particles of a list (rows: x, y, z, m, kappa eps,
    1/eps) flagged in ``inside`` by ``_sum_outside``: the mean of both kernels, as in
    ``softened_pair``. ``idx`` is scratch of at least ``n`` entries."""
    # Gather the flagged pairs first, then sum them in a loop without branches, which LLVM
    # vectorises (table look-ups included, as gathers).
    n_in = 0
    for k in range(n):
        idx[n_in] = k
        n_in += inside[k]
    ax = 0.0
    ay = 0.0
    az = 0.0
    ph = 0.0
    for c in range(n_in):
        k = idx[c]
        dx = xi - pl[0, k]
        dy = yi - pl[1, k]
        dz = zi - pl[2, k]
        r = np.sqrt(dx * dx + dy * dy + dz * dz)
        inv_r = 1.0 / r if r > 0.0 else 0.0  # unused at r = 0 (the central limit applies)
        inv_j = pl[5, k]
        gi, pi = kernel_term(r * inv_ei, inv_ei, inv_r, kid, mass_t, phi_t, dmass_t, central,
                             kappa)  # fmt: skip
        gj, pj = kernel_term(r * inv_j, inv_j, inv_r, kid, mass_t, phi_t, dmass_t, central,
                             kappa)  # fmt: skip
        hm = 0.5 * pl[3, k]
        gm = hm * (gi + gj)
        ax -= gm * dx
        ay -= gm * dy
        az -= gm * dz
        ph -= hm * (pi + pj)
    return ax, ay, az, ph


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _sum_plummer_own(xi, yi, zi, e2i, t, pl, slot, n):
    """Plummer pair sums over a list (rows: x, y, z, m, half eps^2) except slot ``t``."""
    ax = 0.0
    ay = 0.0
    az = 0.0
    ph = 0.0
    for k in range(n):
        dx = xi - pl[0, k]
        dy = yi - pl[1, k]
        dz = zi - pl[2, k]
        other = slot[k] != t
        s2 = dx * dx + dy * dy + dz * dz + e2i + pl[4, k]
        inv = 1.0 / np.sqrt(s2 if other else 1.0)
        mi = pl[3, k] * inv if other else 0.0
        gm = mi * inv * inv
        ax -= gm * dx
        ay -= gm * dy
        az -= gm * dz
        ph -= mi
    return ax, ay, az, ph


@njit(cache=True)
def _interaction_lists(gs, ge, plummer, kappa, theta, alpha, node, first, n_child, start,
                       count, xs, act, stack, nodes, far, near, near_p):  # fmt: skip
    """Walk the tree once for the group of targets in tree slots ``gs:ge`` (those of them
    flagged in ``act``, in tree order) and fill its interaction lists: accepted
    multipoles (``nodes``), particles beyond every softening support of the group
    (``far``) and the other particles of opened leaves (``near``, their slots in
    ``near_p``); ``alpha > 0``: with the relative criterion too (see the module notes).
    Returns the three counts, or ``(-1, 0, 0)`` when one of the arrays
    (``stack`` included) is too small, to be called again with larger ones."""
    # Bounding sphere of the group's flagged targets (about the centre of their bounding
    # box), their largest softening length and their smallest last |a| / G: with
    # individual time steps, a group with few targets due is walked with those alone.
    t0 = gs
    while not act[t0]:
        t0 += 1
    lo0 = hi0 = xs[0, t0]
    lo1 = hi1 = xs[1, t0]
    lo2 = hi2 = xs[2, t0]
    eg = 0.0
    ag = np.inf
    for p in range(gs, ge):
        if not act[p]:
            continue
        ag = min(ag, xs[6, p])
        lo0 = min(lo0, xs[0, p])
        hi0 = max(hi0, xs[0, p])
        lo1 = min(lo1, xs[1, p])
        hi1 = max(hi1, xs[1, p])
        lo2 = min(lo2, xs[2, p])
        hi2 = max(hi2, xs[2, p])
        eg = max(eg, xs[4, p])
    c0 = 0.5 * (lo0 + hi0)
    c1 = 0.5 * (lo1 + hi1)
    c2 = 0.5 * (lo2 + hi2)
    rg2 = 0.0
    for p in range(gs, ge):
        if not act[p]:
            continue
        d0 = xs[0, p] - c0
        d1 = xs[1, p] - c1
        d2 = xs[2, p] - c2
        rg2 = max(rg2, d0 * d0 + d1 * d1 + d2 * d2)
    rg = np.sqrt(rg2)
    keg = 0.0 if plummer else kappa * eg
    n_nodes = 0
    n_far = 0
    n_near = 0
    stack[0] = 0
    top = 1
    while top > 0:
        top -= 1
        nd = stack[top]
        dx = node[nd, 0] - c0
        dy = node[nd, 1] - c1
        dz = node[nd, 2] - c2
        # The nearest any target of the group can be to the node's centre of mass.
        dg = np.sqrt(dx * dx + dy * dy + dz * dz) - rg
        soft = 0.0 if plummer else max(keg, kappa * node[nd, 6])
        accept = node[nd, 4] < theta * dg and dg > node[nd, 5] + soft
        if accept and alpha > 0.0 and ag > 0.0:
            b = node[nd, 5]  # the octupole term, against alpha |a_old| / G
            d2 = dg * dg
            accept = node[nd, 3] * b * b * b <= alpha * ag * d2 * d2 * dg
        if accept:
            if n_nodes == nodes.shape[1]:
                return -1, 0, 0
            for k in range(4):
                nodes[k, n_nodes] = node[nd, k]
            for k in range(6):
                nodes[4 + k, n_nodes] = node[nd, 8 + k]
            nodes[10, n_nodes] = 0.5 * node[nd, 7] if plummer else 0.0
            n_nodes += 1
            continue
        nc = n_child[nd]
        if nc > 0:
            if top + nc > stack.size:
                return -1, 0, 0
            for c in range(first[nd], first[nd] + nc):
                stack[top] = c
                top += 1
            continue
        s = start[nd]
        e = s + count[nd]
        if n_far + count[nd] > far.shape[1] or n_near + count[nd] > near.shape[1]:
            return -1, 0, 0
        own = s >= gs and s < ge  # a leaf of the group: holds targets
        if not own and (plummer or dg > node[nd, 5] + soft):
            for p in range(s, e):
                for k in range(4):
                    far[k, n_far] = xs[k, p]
                far[4, n_far] = xs[5, p] if plummer else 0.0
                n_far += 1
            continue
        for p in range(s, e):
            d0 = xs[0, p] - c0
            d1 = xs[1, p] - c1
            d2 = xs[2, p] - c2
            lim = rg + max(keg, xs[5, p])
            if not own and not plummer and d0 * d0 + d1 * d1 + d2 * d2 > lim * lim:
                for k in range(4):
                    far[k, n_far] = xs[k, p]
                far[4, n_far] = 0.0
                n_far += 1
            else:
                for k in range(5):
                    near[k, n_near] = xs[k if k < 4 else 5, p]
                near[5, n_near] = 0.0 if plummer else 1.0 / xs[4, p]
                near_p[n_near] = p
                n_near += 1
    return n_nodes, n_far, n_near


def _walk_impl(
    x, m, eps, kid, kappa, mass_t, phi_t, dmass_t, central, G, theta, node, first, n_child,
    start, count, order, acc, pot, active, alpha, amag,
):  # fmt: skip
    n = x.shape[0]
    plummer = kid < 0
    # Particles in tree order, one row per component, so that a leaf is a contiguous slice:
    # x, y, z, m, eps, kappa eps (kernels) or half eps^2 (Plummer), and the last |a| / G
    # of the relative criterion (0: none).
    xs = np.empty((7, n))
    adaptive = alpha > 0.0 and amag.size == n
    for p in range(n):
        j = order[p]
        xs[0, p] = x[j, 0]
        xs[1, p] = x[j, 1]
        xs[2, p] = x[j, 2]
        xs[3, p] = m[j]
        xs[4, p] = eps[j]
        xs[5, p] = 0.5 * eps[j] * eps[j] if plummer else kappa * eps[j]
        xs[6, p] = amag[j] if adaptive else 0.0
    act = np.empty(n, dtype=np.bool_)
    for p in range(n):
        act[p] = active[order[p]]
    groups = _groups(first, n_child, start, count, GROUP_SIZE)
    # Only the groups with a target due, compacted before they are shared out: prange
    # gives each thread an equal run of its range, and the targets due under individual
    # time steps are bunched in space (a shocked region, the denser bins), so a run over
    # all groups left one thread most of the walk (measured on the 2 x 10^4 collision:
    # its walk 1.57x faster on two threads than on one before, 1.99x after).
    due = np.zeros(groups.shape[0], dtype=np.bool_)
    for gi in range(groups.shape[0]):
        for t in range(groups[gi, 0], groups[gi, 1]):
            if act[t]:
                due[gi] = True
                break
    groups = groups[due]
    n_groups = groups.shape[0]
    n_chunks = (n_groups + 7) // 8
    for chunk in prange(n_chunks):
        # Interaction lists, rows as in _sum_nodes, _sum_particles and _sum_outside /
        # _sum_inside (Plummer: _sum_plummer_own); doubled whenever a group overflows them.
        cap_nodes = 512
        cap_parts = 1024
        cap_stack = 256
        stack = np.empty(cap_stack, dtype=np.int64)
        nodes = np.empty((11, cap_nodes))
        far = np.empty((5, cap_parts))
        near = np.empty((6, cap_parts))
        near_p = np.empty(cap_parts, dtype=np.int64)
        scratch = np.empty(cap_parts, dtype=np.int64)
        flags = np.empty(cap_parts, dtype=np.int64)
        for gi in range(chunk * 8, min(n_groups, chunk * 8 + 8)):
            gs = groups[gi, 0]
            ge = groups[gi, 1]
            while True:
                n_nodes, n_far, n_near = _interaction_lists(
                    gs, ge, plummer, kappa, theta, alpha if adaptive else 0.0, node, first,
                    n_child, start, count, xs, act, stack, nodes, far, near, near_p,
                )  # fmt: skip
                if n_nodes >= 0:
                    break
                cap_nodes *= 2
                cap_parts *= 2
                cap_stack *= 2
                stack = np.empty(cap_stack, dtype=np.int64)
                nodes = np.empty((11, cap_nodes))
                far = np.empty((5, cap_parts))
                near = np.empty((6, cap_parts))
                near_p = np.empty(cap_parts, dtype=np.int64)
                scratch = np.empty(cap_parts, dtype=np.int64)
                flags = np.empty(cap_parts, dtype=np.int64)
            # Every target of the group sums the same lists, writing only its own row.
            for t in range(gs, ge):
                if not act[t]:
                    continue
                xi0 = xs[0, t]
                xi1 = xs[1, t]
                xi2 = xs[2, t]
                e2i = xs[5, t] if plummer else 0.0
                ax, ay, az, ph = _sum_nodes(xi0, xi1, xi2, e2i, nodes, n_nodes)
                fx, fy, fz, fp = _sum_particles(xi0, xi1, xi2, e2i, far, n_far)
                ax += fx
                ay += fy
                az += fz
                ph += fp
                if plummer:
                    fx, fy, fz, fp = _sum_plummer_own(xi0, xi1, xi2, e2i, t, near, near_p, n_near)
                else:
                    # Near pairs beyond both supports are Newtonian (vectorised); the rest
                    # are kernel-softened.
                    ki = xs[5, t]
                    fx, fy, fz, fp = _sum_outside(xi0, xi1, xi2, ki, t, near, near_p, n_near, flags)
                    ax += fx
                    ay += fy
                    az += fz
                    ph += fp
                    fx, fy, fz, fp = _sum_inside(
                        xi0, xi1, xi2, 1.0 / xs[4, t], near, n_near, flags, scratch, kid,
                        mass_t, phi_t, dmass_t, central, kappa,
                    )  # fmt: skip
                ax += fx
                ay += fy
                az += fz
                ph += fp
                i = order[t]
                acc[i, 0] = G * ax
                acc[i, 1] = G * ay
                acc[i, 2] = G * az
                pot[i] = G * ph


walk_serial, walk_parallel = serial_and_parallel(_walk_impl)
