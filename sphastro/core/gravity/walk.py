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

with :math:`\mathbf{a}^\mathrm{old}` the targets' last accelerations (``a_last``, an
``(N, 3)`` array; the walk takes :math:`|\mathbf{a}|/G` of each). Far from where the
mass is, or where the acceleration is large, nodes are taken at up to :math:`\theta`
that the fixed criterion would open; a group with a target of zero (unknown)
acceleration uses the geometric test alone.

The particles of
opened leaves are summed pair by pair (with Plummer softening, all softened): with kernel
softening those with :math:`|\mathbf{x}_j - \mathbf{c}_g| -
r_g > \kappa \max(\epsilon_g, \epsilon_j)` are beyond both kernel supports for every target
of the group (Newtonian); for the others each target tests
:math:`r_{ij} \ge \kappa \max(\epsilon_i, \epsilon_j)` (Newtonian) and softens the rest as
:func:`~sphastro.core.softening.softened_pair` does, skipping itself.

**Cell-cell interactions** (``local``, the default; not with a nonzero Plummer
softening). A multipole far from a whole cell of targets is taken once for all of them,
through a local (Taylor) expansion about the cell's centre :math:`\mathbf{c}`, as in a
fast multipole method (Greengard & Rokhlin 1987; Dehnen 2002; SWIFT's and PKDGRAV3's
FMM). With :math:`\phi = -G\psi` and :math:`\mathbf{s}` a target's offset from
:math:`\mathbf{c}`,

.. math::

    \psi(\mathbf{c} + \mathbf{s}) = L^{(0)} + L^{(1)}_i s_i + \tfrac12 L^{(2)}_{ij} s_i s_j
        + \tfrac16 L^{(3)}_{ijk} s_i s_j s_k, \qquad
    \mathbf{a} = G\,\nabla\psi,

where a node of mass :math:`M` and quadrupole :math:`Q` at :math:`\mathbf{R} = \mathbf{c} -
\mathbf{x}_\mathrm{com}` adds (M2L, to total order 3 in the target's and the source's
offsets; :math:`D^{(n)} = \nabla^n (1/R)`)

.. math::

    L^{(0)} = \frac{M}{R} + \frac{\mathbf{R}^T Q \mathbf{R}}{2 R^5}, \quad
    L^{(1)} = M D^{(1)} + \tfrac16 Q_{jk} D^{(3)}_{ijk}, \quad
    L^{(2)} = M D^{(2)}, \quad L^{(3)} = M D^{(3)}

(a particle is a node with :math:`Q = 0`). The error of the force is then of the order
of the terms dropped, :math:`4 G M (b_\mathrm{max} + r)^3 / d^5` for a cell of radius
:math:`r` (the gradient of the fourth-order term), as the octupole is for a multipole at a
single target. A node (or a particle) goes into the expansion only where the multipole
criterion above holds for the cell and, besides,

.. math::

    \lambda\, r < \theta\, d, \qquad \text{and, with } \alpha > 0:\quad
    4 G M (b_\mathrm{max} + r)^3 / d^5 \le \alpha\, \min_{i}
    |\mathbf{a}_i^\mathrm{old}|,

with :math:`d` the nearest any target of the cell can be to the node's centre of mass and
:math:`\lambda` = ``LOCAL_SIZE`` (4: measured, it keeps the errors of the group walk at the
same :math:`\theta`, see the tests). Cells are the tree's nodes from the root down to
the groups. Each node of more than ``GROUP_SIZE`` particles takes from its list
(the root's: the root) the nodes that pass, opens those that every one of its targets
would open (the multipole test fails even at the farthest of them) and hands the rest
on to its children, with its expansion moved to theirs (L2L, exact for a cubic).
A group then walks from what its ancestors left it, takes the nodes and particles that
pass for its own expansion, and sums the others per target as above. Each target adds
the expansion at its offset (L2P). The nodes near the top are descended once, serially;
the subtrees of at most ``max(8 GROUP_SIZE, N / 512)`` particles they reach, and their
groups, are the jobs shared out between threads.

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
from .tree import _grow1 as _grow
from .tree import _grow2 as _grow_rows

# The interaction-list loops may be reassociated (so that LLVM vectorises their sums) and
# divide without Python's zero check; square roots and divisions stay exact IEEE operations.
# No "contract": with it, whether a*b + c becomes one fused multiply-add differed between
# the code Numba runs right after compiling and the code it loads from its cache, so a run
# on a fresh install differed in the last bits from the same run later (and a killed run
# resumed from a warm cache did not end bit for bit where an uninterrupted one did).
_FAST = {"reassoc", "nsz"}

#: The factor of the relative criterion's error estimate for a local expansion: the
#: gradient of its dropped fourth-order term, 4 G M (b + r)^3 / d^5.
LOCAL_K = 4.0
#: A cell of radius r takes a node or particle into its local expansion only if
#: LOCAL_SIZE r < theta d (4 keeps the group walk's errors at the same theta, measured on
#: a Plummer sphere of 10^5 and a softened sphere of 5000; 3 raised the 99th percentile
#: of the error by 23-35%, 2 by 6x).
LOCAL_SIZE = 4.0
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


@njit(cache=True, fastmath=_FAST, error_model="numpy")
def _m2l(c0, c1, c2, ln, n, out):
    r"""The local expansion about ``(c0, c1, c2)`` of a list of multipoles (rows of ``ln``:
    com xyz, mass, Q xx yy zz xy xz yz; a particle has Q = 0), to total order 3 (see the
    module notes): ``out`` gets the 20 coefficients L0, L1 (x y z), L2 (xx yy zz xy xz
    yz) and L3 (xxx yyy zzz xxy xxz xyy yyz xzz yzz xyz) of :math:`\psi`, with
    :math:`\phi = -G\psi`."""
    l0 = 0.0
    l1x = 0.0
    l1y = 0.0
    l1z = 0.0
    l2xx = 0.0
    l2yy = 0.0
    l2zz = 0.0
    l2xy = 0.0
    l2xz = 0.0
    l2yz = 0.0
    l3xxx = 0.0
    l3yyy = 0.0
    l3zzz = 0.0
    l3xxy = 0.0
    l3xxz = 0.0
    l3xyy = 0.0
    l3yyz = 0.0
    l3xzz = 0.0
    l3yzz = 0.0
    l3xyz = 0.0
    for k in range(n):
        rx = c0 - ln[0, k]
        ry = c1 - ln[1, k]
        rz = c2 - ln[2, k]
        mm = ln[3, k]
        r2 = rx * rx + ry * ry + rz * rz
        inv = 1.0 / np.sqrt(r2)
        inv2 = inv * inv
        inv3 = inv2 * inv
        inv5 = inv3 * inv2
        inv7 = inv5 * inv2
        qrx = ln[4, k] * rx + ln[7, k] * ry + ln[8, k] * rz
        qry = ln[7, k] * rx + ln[5, k] * ry + ln[9, k] * rz
        qrz = ln[8, k] * rx + ln[9, k] * ry + ln[6, k] * rz
        rqr = rx * qrx + ry * qry + rz * qrz
        l0 += mm * inv + 0.5 * rqr * inv5
        f = mm * inv3 + 2.5 * rqr * inv7
        l1x += -f * rx + qrx * inv5
        l1y += -f * ry + qry * inv5
        l1z += -f * rz + qrz * inv5
        a2 = 3.0 * mm * inv5
        b2 = mm * inv3
        l2xx += a2 * rx * rx - b2
        l2yy += a2 * ry * ry - b2
        l2zz += a2 * rz * rz - b2
        l2xy += a2 * rx * ry
        l2xz += a2 * rx * rz
        l2yz += a2 * ry * rz
        a3 = -15.0 * mm * inv7
        b3x = a2 * rx  # 3 M R_i / r^5
        b3y = a2 * ry
        b3z = a2 * rz
        ax2 = a3 * rx * rx
        ay2 = a3 * ry * ry
        az2 = a3 * rz * rz
        l3xxx += ax2 * rx + 3.0 * b3x
        l3yyy += ay2 * ry + 3.0 * b3y
        l3zzz += az2 * rz + 3.0 * b3z
        l3xxy += ax2 * ry + b3y
        l3xxz += ax2 * rz + b3z
        l3xyy += ay2 * rx + b3x
        l3yyz += ay2 * rz + b3z
        l3xzz += az2 * rx + b3x
        l3yzz += az2 * ry + b3y
        l3xyz += a3 * rx * ry * rz
    out[0] = l0
    out[1] = l1x
    out[2] = l1y
    out[3] = l1z
    out[4] = l2xx
    out[5] = l2yy
    out[6] = l2zz
    out[7] = l2xy
    out[8] = l2xz
    out[9] = l2yz
    out[10] = l3xxx
    out[11] = l3yyy
    out[12] = l3zzz
    out[13] = l3xxy
    out[14] = l3xxz
    out[15] = l3xyy
    out[16] = l3yyz
    out[17] = l3xzz
    out[18] = l3yzz
    out[19] = l3xyz


@njit(cache=True, inline="always")
def _l2p(sx, sy, sz, L):
    r"""The local expansion ``L`` (of :func:`_m2l`) at offset ``s`` from its centre:
    :math:`\nabla\psi` and :math:`\psi`."""
    vx = 0.5 * (L[10] * sx * sx + L[15] * sy * sy + L[17] * sz * sz) + (
        L[13] * sx * sy + L[14] * sx * sz + L[19] * sy * sz
    )
    vy = 0.5 * (L[13] * sx * sx + L[11] * sy * sy + L[18] * sz * sz) + (
        L[15] * sx * sy + L[19] * sx * sz + L[16] * sy * sz
    )
    vz = 0.5 * (L[14] * sx * sx + L[16] * sy * sy + L[12] * sz * sz) + (
        L[19] * sx * sy + L[17] * sx * sz + L[18] * sy * sz
    )
    hx = L[4] * sx + L[7] * sy + L[8] * sz
    hy = L[7] * sx + L[5] * sy + L[9] * sz
    hz = L[8] * sx + L[9] * sy + L[6] * sz
    gx = L[1] + hx + vx
    gy = L[2] + hy + vy
    gz = L[3] + hz + vz
    psi = (
        L[0]
        + L[1] * sx
        + L[2] * sy
        + L[3] * sz
        + 0.5 * (hx * sx + hy * sy + hz * sz)
        + (vx * sx + vy * sy + vz * sz) / 3.0
    )
    return gx, gy, gz, psi


@njit(cache=True, inline="always")
def _multipole_ok(node, nd, c0, c1, c2, r, ks, plummer, kappa, theta, alpha, ag):
    """The multipole criterion (module notes) of node ``nd`` for every target within
    ``r`` of ``c`` (their largest kappa eps: ``ks``; smallest last |a| / G: ``ag``):
    whether it passes, the nearest any of them can be to its centre of mass, and the
    softening support it must clear."""
    dx = node[nd, 0] - c0
    dy = node[nd, 1] - c1
    dz = node[nd, 2] - c2
    d = np.sqrt(dx * dx + dy * dy + dz * dz) - r
    soft = 0.0 if plummer else max(ks, kappa * node[nd, 6])
    accept = node[nd, 4] < theta * d and d > node[nd, 5] + soft
    if accept and alpha > 0.0 and ag > 0.0:
        b = node[nd, 5]  # the octupole term, against alpha |a_old| / G
        d2 = d * d
        accept = node[nd, 3] * b * b * b <= alpha * ag * d2 * d2 * d
    return accept, d, soft


@njit(cache=True, inline="always")
def _to_local(mass, size, r, d, theta, alpha, ag):
    """Whether a multipole (or particle: ``size`` 0) of this mass and :math:`b_{max}`
    at least ``d`` from every target of a cell of radius ``r`` goes into the cell's
    local expansion (see the module notes; it passes the multipole criterion)."""
    if not LOCAL_SIZE * r < theta * d:
        return False
    if alpha <= 0.0 or ag <= 0.0:
        return True
    br = size + r
    d2 = d * d
    return LOCAL_K * mass * br * br * br <= alpha * ag * d2 * d2 * d


@njit(cache=True)
def _interaction_lists(gs, ge, plummer, kappa, theta, alpha, node, first, n_child, start,
                       count, xs, act, stack, nodes, far, near, near_p, local, lnodes, cg,
                       seeds, sa, sb):  # fmt: skip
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
        ag = min(ag, xs[5, p])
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
    cg[0] = c0
    cg[1] = c1
    cg[2] = c2
    # The group's local expansion takes the multipoles and particles far enough that its
    # own truncation, G M r_g^3 / R^5 at distance R from its centre, passes the same test
    # as the multipole's (geometric: r_g < theta R; relative: against alpha |a_old|).
    n_nodes = 0
    n_far = 0
    n_near = 0
    n_local = 0
    # The walk starts from the nodes ``seeds[sa:sb]`` (the root, or what the group's
    # ancestors left, see _descend).
    if sb - sa > stack.size:
        return -1, 0, 0, 0
    top = 0
    for k in range(sa, sb):
        stack[top] = seeds[k]
        top += 1
    while top > 0:
        top -= 1
        nd = stack[top]
        accept, dg, soft = _multipole_ok(node, nd, c0, c1, c2, rg, keg, plummer, kappa, theta,
                                         alpha, ag)  # fmt: skip
        if accept and local and _to_local(node[nd, 3], node[nd, 5], rg, dg, theta, alpha, ag):
            if n_local == lnodes.shape[1]:
                return -1, 0, 0, 0
            for k in range(4):
                lnodes[k, n_local] = node[nd, k]
            for k in range(6):
                lnodes[4 + k, n_local] = node[nd, 8 + k]
            n_local += 1
            continue
        if accept:
            if n_nodes == nodes.shape[1]:
                return -1, 0, 0, 0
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
                return -1, 0, 0, 0
            for c in range(first[nd], first[nd] + nc):
                stack[top] = c
                top += 1
            continue
        s = start[nd]
        e = s + count[nd]
        if (
            n_far + count[nd] > far.shape[1]
            or n_near + count[nd] > near.shape[1]
            or n_local + count[nd] > lnodes.shape[1]
        ):
            return -1, 0, 0, 0
        own = s >= gs and s < ge  # a leaf of the group: holds targets
        whole = not own and (plummer or dg > node[nd, 5] + soft)
        if whole and not local:
            # Beyond every softening support and no expansion to take them: copied.
            for p in range(s, e):
                for k in range(4):
                    far[k, n_far] = xs[k, p]
                far[4, n_far] = _soft(xs, p, plummer, kappa) if plummer else 0.0
                n_far += 1
            continue
        for p in range(s, e):
            d0 = xs[0, p] - c0
            d1 = xs[1, p] - c1
            d2 = xs[2, p] - c2
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            lim = rg + max(keg, _soft(xs, p, plummer, kappa))
            if whole or (not own and not plummer and r2 > lim * lim):
                if local and _to_local(xs[3, p], 0.0, rg, np.sqrt(r2) - rg, theta, alpha, ag):
                    for k in range(4):
                        lnodes[k, n_local] = xs[k, p]
                    for k in range(4, 10):
                        lnodes[k, n_local] = 0.0
                    n_local += 1
                    continue
                for k in range(4):
                    far[k, n_far] = xs[k, p]
                far[4, n_far] = _soft(xs, p, plummer, kappa) if plummer else 0.0
                n_far += 1
            else:
                for k in range(4):
                    near[k, n_near] = xs[k, p]
                near[4, n_near] = _soft(xs, p, plummer, kappa)
                near[5, n_near] = 0.0 if plummer else 1.0 / xs[4, p]
                near_p[n_near] = p
                n_near += 1
    return n_nodes, n_far, n_near, n_local


@njit(cache=True, inline="always")
def _soft(xs, p, plummer, kappa):
    """The softening term of the particle in tree slot ``p``: half eps^2 (Plummer) or the
    kernel support kappa eps, the same arithmetic as its former row of ``xs``."""
    e = xs[4, p]
    return 0.5 * e * e if plummer else kappa * e


@njit(cache=True)
def _node_targets(first, n_child, start, count, act, xs):
    """Per node, bottom-up (children have larger indices): whether it holds a target due,
    and the smallest last |a| / G of those (0: one of them has none)."""
    n_nodes = first.size
    has = np.zeros(n_nodes, dtype=np.bool_)
    amin = np.full(n_nodes, np.inf)
    for nd in range(n_nodes - 1, -1, -1):
        if n_child[nd] == 0:
            for p in range(start[nd], start[nd] + count[nd]):
                if act[p]:
                    has[nd] = True
                    amin[nd] = min(amin[nd], xs[5, p])
        else:
            for c in range(first[nd], first[nd] + n_child[nd]):
                if has[c]:
                    has[nd] = True
                    amin[nd] = min(amin[nd], amin[c])
    return has, amin


@njit(cache=True, inline="always")
def _l2l(L, tx, ty, tz, out):
    """The local expansion ``L`` (of :func:`_m2l`) moved to a centre ``t`` away: exact,
    as the expansion is a cubic polynomial."""
    gx, gy, gz, psi = _l2p(tx, ty, tz, L)
    out[0] = psi
    out[1] = gx
    out[2] = gy
    out[3] = gz
    out[4] = L[4] + L[10] * tx + L[13] * ty + L[14] * tz
    out[5] = L[5] + L[15] * tx + L[11] * ty + L[16] * tz
    out[6] = L[6] + L[17] * tx + L[18] * ty + L[12] * tz
    out[7] = L[7] + L[13] * tx + L[15] * ty + L[19] * tz
    out[8] = L[8] + L[14] * tx + L[19] * ty + L[17] * tz
    out[9] = L[9] + L[19] * tx + L[16] * ty + L[18] * tz
    for k in range(10, 20):
        out[k] = L[k]


@njit(cache=True)
def _add_job(jobs_i, jobs_f, jobs_cl, n_jobs, n_cl, kind, a, b, cl, ca, cb, f):
    """Append job ``n_jobs`` (kind, a, b; its list ``cl[ca:cb]``; its expansion and
    centre ``f``) to the job arrays, grown as needed; returns them and the new length
    of the lists."""
    if n_jobs == jobs_i.shape[0]:
        jobs_i = _grow_rows(jobs_i, 2 * n_jobs + 8)
        jobs_f = _grow_rows(jobs_f, 2 * n_jobs + 8)
    if n_cl + cb - ca > jobs_cl.size:
        jobs_cl = _grow(jobs_cl, 2 * (n_cl + cb - ca))
    jobs_i[n_jobs, 0] = kind
    jobs_i[n_jobs, 1] = a
    jobs_i[n_jobs, 2] = b
    jobs_i[n_jobs, 3] = n_cl
    for k in range(ca, cb):
        jobs_cl[n_cl] = cl[k]
        n_cl += 1
    jobs_i[n_jobs, 4] = n_cl
    for k in range(23):
        jobs_f[n_jobs, k] = f[k]
    return jobs_i, jobs_f, jobs_cl, n_cl


@njit(cache=True)
def _descend(a0, seeds, sa, sb, L0, c0, task_size, plummer, kappa, theta, alpha, node, first,
             n_child, start, count, has, amin):  # fmt: skip
    """The sink side of the walk (cell-cell, as an FMM's): from node ``a0`` down, each
    node holding more than ``GROUP_SIZE`` particles takes the nodes of its list (the
    seeds ``seeds[sa:sb]`` at ``a0``) that are far enough for its local expansion
    (:func:`_m2l`, about its centre of mass), opens those that all its targets would open,
    and passes the rest (and the leaves) on to its children with its expansion
    (:func:`_l2l`).

    Returns the jobs that it reached: groups of targets (kind 0; tree slots ``gs:ge``) and,
    where ``task_size > 0``, nodes of at most that many particles left whole (kind 1), each
    with its list (``jobs_cl[jobs_i[j, 3]:jobs_i[j, 4]]``) and its parent's local
    expansion and centre (``jobs_f[j]``: 20 coefficients, then xyz)."""
    jobs_i = np.empty((64, 5), dtype=np.int64)
    jobs_f = np.empty((64, 23))
    jobs_cl = np.empty(1024, dtype=np.int64)
    n_jobs = 0
    n_cl = 0
    # Sinks still to do: node, their list (in ``cl``) and their parent's expansion.
    cap_s = 256
    s_node = np.empty(cap_s, dtype=np.int64)
    s_a = np.empty(cap_s, dtype=np.int64)
    s_b = np.empty(cap_s, dtype=np.int64)
    s_f = np.empty((cap_s, 23))
    cl = np.empty(max(1024, 2 * (sb - sa)), dtype=np.int64)
    for k in range(sa, sb):
        cl[k - sa] = seeds[k]
    top_cl = sb - sa
    s_node[0] = a0
    s_a[0] = 0
    s_b[0] = top_cl
    for k in range(23):
        s_f[0, k] = L0[k] if k < 20 else c0[k - 20]
    n_s = 1 if has[a0] else 0
    tst = np.empty(256, dtype=np.int64)
    lnodes = np.empty((10, 256))
    la = np.empty(23)  # a sink's expansion, then its centre
    lm = np.empty(20)
    while n_s > 0:
        n_s -= 1
        A = s_node[n_s]
        a = s_a[n_s]
        b = s_b[n_s]
        # The lists above this one belong to finished sinks (depth first).
        top_cl = b
        small = count[A] <= GROUP_SIZE or n_child[A] == 0
        if small or (task_size > 0 and count[A] <= task_size):
            # A group by itself, or a task to hand out whole: a job with its list.
            jobs_i, jobs_f, jobs_cl, n_cl = _add_job(
                jobs_i, jobs_f, jobs_cl, n_jobs, n_cl, 0 if small else 1,
                start[A] if small else A, start[A] + count[A], cl, a, b, s_f[n_s],
            )  # fmt: skip
            n_jobs += 1
            continue
        # This sink's expansion: its parent's, moved here, plus the nodes it takes.
        cx = node[A, 0]
        cy = node[A, 1]
        cz = node[A, 2]
        ra = node[A, 5]
        ka = 0.0 if plummer else kappa * node[A, 6]
        ag = amin[A]
        _l2l(s_f[n_s], cx - s_f[n_s, 20], cy - s_f[n_s, 21], cz - s_f[n_s, 22], la)
        n_l = 0
        n_t = 0
        for k in range(a, b):
            if n_t == tst.size:
                tst = _grow(tst, 2 * tst.size)
            tst[n_t] = cl[k]
            n_t += 1
        out_a = top_cl
        while n_t > 0:
            n_t -= 1
            B = tst[n_t]
            accept, d, soft = _multipole_ok(node, B, cx, cy, cz, ra, ka, plummer, kappa, theta,
                                            alpha, ag)  # fmt: skip
            if accept and _to_local(node[B, 3], node[B, 5], ra, d, theta, alpha, ag):
                if n_l == lnodes.shape[1]:
                    grown = np.empty((10, 2 * n_l))
                    grown[:, :n_l] = lnodes
                    lnodes = grown
                for k in range(4):
                    lnodes[k, n_l] = node[B, k]
                for k in range(6):
                    lnodes[4 + k, n_l] = node[B, 8 + k]
                n_l += 1
            elif n_child[B] == 0 or not (
                node[B, 4] >= theta * (d + 2.0 * ra) or d + 2.0 * ra <= node[B, 5] + soft
            ):
                # Handed on whole unless every target of this node would open it (the
                # multipole test fails even at the farthest of them, d + 2 r): opened
                # here, a node that a group further down would take whole reached it in
                # pieces (measured: the walk 1.5x slower, Plummer sphere of 10^5).
                if top_cl == cl.size:
                    cl = _grow(cl, 2 * cl.size)
                cl[top_cl] = B
                top_cl += 1
            else:
                if n_t + n_child[B] > tst.size:
                    tst = _grow(tst, 2 * tst.size + n_child[B])
                for c in range(first[B], first[B] + n_child[B]):
                    tst[n_t] = c
                    n_t += 1
        _m2l(cx, cy, cz, lnodes, n_l, lm)
        for k in range(20):
            la[k] += lm[k]
        la[20] = cx
        la[21] = cy
        la[22] = cz
        out_b = top_cl
        # Its children: the large ones are sinks, runs of small ones are groups (as in
        # _groups), all with this list and expansion.
        open_b = -1
        open_e = -1
        open_due = False
        for c in range(first[A], first[A] + n_child[A] + 1):
            last = c == first[A] + n_child[A]
            if not last and count[c] > GROUP_SIZE and n_child[c] > 0:
                if has[c]:
                    if n_s == cap_s:
                        cap_s *= 2
                        s_node = _grow(s_node, cap_s)
                        s_a = _grow(s_a, cap_s)
                        s_b = _grow(s_b, cap_s)
                        s_f = _grow_rows(s_f, cap_s)
                    s_node[n_s] = c
                    s_a[n_s] = out_a
                    s_b[n_s] = out_b
                    for k in range(23):
                        s_f[n_s, k] = la[k]
                    n_s += 1
                continue
            if not last:
                cs = start[c]
                ce = cs + count[c]
                if open_b >= 0 and open_e == cs and ce - open_b <= GROUP_SIZE:
                    open_e = ce
                    open_due = open_due or has[c]
                    continue
            if open_b >= 0 and open_due:
                jobs_i, jobs_f, jobs_cl, n_cl = _add_job(
                    jobs_i, jobs_f, jobs_cl, n_jobs, n_cl, 0, open_b, open_e, cl, out_a, out_b,
                    la,
                )  # fmt: skip
                n_jobs += 1
            if not last:
                open_b = start[c]
                open_e = open_b + count[c]
                open_due = has[c]
    return jobs_i[:n_jobs], jobs_f[:n_jobs], jobs_cl[:n_cl]


@njit(cache=True)
def _group_forces(gs, ge, seeds, sa, sb, Lp, plummer, kappa, theta, alpha, node, first,
                  n_child, start, count, xs, act, order, kid, mass_t, phi_t, dmass_t, central,
                  G, local, acc, pot, stack, nodes, far, near, near_p, scratch, flags, lnodes,
                  cg, loc, lsh):  # fmt: skip
    """One group of targets: its interaction lists from the seeds, its local expansion
    (its own cell-cell part plus ``Lp``, an ancestor's expansion and centre, moved to
    the group's centre), and every target's sum, each writing only its own row. Returns
    False (having written nothing) when a list array is too small."""
    n_nodes, n_far, n_near, n_local = _interaction_lists(
        gs, ge, plummer, kappa, theta, alpha, node, first, n_child, start, count, xs, act,
        stack, nodes, far, near, near_p, local, lnodes, cg, seeds, sa, sb,
    )  # fmt: skip
    if n_nodes < 0:
        return False
    # The far field, once for the whole group (cell-cell), then at each target.
    _m2l(cg[0], cg[1], cg[2], lnodes, n_local, loc)
    _l2l(Lp, cg[0] - Lp[20], cg[1] - Lp[21], cg[2] - Lp[22], lsh)
    for k in range(20):
        loc[k] += lsh[k]
    for t in range(gs, ge):
        if not act[t]:
            continue
        xi0 = xs[0, t]
        xi1 = xs[1, t]
        xi2 = xs[2, t]
        e2i = _soft(xs, t, plummer, kappa) if plummer else 0.0
        ax, ay, az, ph = _sum_nodes(xi0, xi1, xi2, e2i, nodes, n_nodes)
        gx, gy, gz, psi = _l2p(xi0 - cg[0], xi1 - cg[1], xi2 - cg[2], loc)
        ax += gx
        ay += gy
        az += gz
        ph -= psi
        fx, fy, fz, fp = _sum_particles(xi0, xi1, xi2, e2i, far, n_far)
        ax += fx
        ay += fy
        az += fz
        ph += fp
        if plummer:
            fx, fy, fz, fp = _sum_plummer_own(xi0, xi1, xi2, e2i, t, near, near_p, n_near)
        else:
            # Near pairs beyond both supports are Newtonian (vectorised); the rest are
            # kernel-softened.
            ki = _soft(xs, t, plummer, kappa)
            fx, fy, fz, fp = _sum_outside(xi0, xi1, xi2, ki, t, near, near_p, n_near, flags)
            ax += fx
            ay += fy
            az += fz
            ph += fp
            fx, fy, fz, fp = _sum_inside(
                xi0, xi1, xi2, 1.0 / xs[4, t], near, n_near, flags, scratch, kid, mass_t,
                phi_t, dmass_t, central, kappa,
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
    return True


@njit(cache=True)
def _list_arrays(cap):
    """A group's interaction-list arrays (rows as in _sum_nodes, _sum_particles,
    _sum_outside / _sum_inside or _sum_plummer_own, and _m2l), ``cap`` times the
    first size: the stack, nodes, far and near particles (and their slots), scratch,
    flags and the local expansion's sources."""
    n_nodes, n_parts = 512 * cap, 1024 * cap
    return (np.empty(256 * cap, dtype=np.int64), np.empty((11, n_nodes)),
            np.empty((5, n_parts)), np.empty((6, n_parts)), np.empty(n_parts, dtype=np.int64),
            np.empty(n_parts, dtype=np.int64), np.empty(n_parts, dtype=np.int64),
            np.empty((10, n_nodes + n_parts)))  # fmt: skip


@njit(cache=True)
def _jobs_forces(jobs_i, jobs_f, jobs_cl, sel, plummer, kappa, theta, alpha, node, first, n_child,
                 start, count, xs, act, order, kid, mass_t, phi_t, dmass_t, central, G, local,
                 acc, pot):  # fmt: skip
    """Run the group jobs ``sel`` of :func:`_descend`, with list arrays of their own that
    grow whenever a group overflows them."""
    cap = 1
    stack, nodes, far, near, near_p, scratch, flags, lnodes = _list_arrays(cap)
    cg = np.empty(3)
    loc = np.empty(20)
    lsh = np.empty(20)
    for j in sel:
        while not _group_forces(
            jobs_i[j, 1], jobs_i[j, 2], jobs_cl, jobs_i[j, 3], jobs_i[j, 4], jobs_f[j],
            plummer, kappa, theta, alpha, node, first, n_child, start, count, xs, act, order,
            kid, mass_t, phi_t, dmass_t, central, G, local, acc, pot, stack, nodes, far,
            near, near_p, scratch, flags, lnodes, cg, loc, lsh,
        ):  # fmt: skip
            cap *= 2
            stack, nodes, far, near, near_p, scratch, flags, lnodes = _list_arrays(cap)


def _walk_impl(
    x, m, eps, kid, kappa, mass_t, phi_t, dmass_t, central, G, theta, node, first, n_child,
    start, count, order, acc, pot, active, alpha, a_last, local,
):  # fmt: skip
    n = x.shape[0]
    plummer = kid < 0
    # Particles in tree order, one row per component, so that a leaf is a contiguous slice:
    # x, y, z, m, eps, and the last |a| / G of the relative criterion (0: none), from
    # a_last before any target's new acceleration is written (a_last may be acc itself).
    # The softening's kappa eps (kernels) or half eps^2 (Plummer) is formed where it is
    # read (_soft): a seventh row was 8 bytes a particle at the walk's memory peak.
    xs = np.empty((6, n))
    adaptive = alpha > 0.0 and a_last.shape[0] == n
    for p in range(n):
        j = order[p]
        xs[0, p] = x[j, 0]
        xs[1, p] = x[j, 1]
        xs[2, p] = x[j, 2]
        xs[3, p] = m[j]
        xs[4, p] = eps[j]
        if adaptive:
            a0, a1, a2 = a_last[j, 0], a_last[j, 1], a_last[j, 2]
            xs[5, p] = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2) / G
        else:
            xs[5, p] = 0.0
    act = np.empty(n, dtype=np.bool_)
    for p in range(n):
        act[p] = active[order[p]]
    if n == 0:
        return
    alpha_w = alpha if adaptive else 0.0
    # Local expansions are Newtonian: not with Plummer softening (which is not compact),
    # unless it is zero.
    if plummer and np.max(eps) > 0.0:
        local = False
    has, amin = _node_targets(first, n_child, start, count, act, xs)
    root = np.zeros(1, dtype=np.int64)
    no_l = np.zeros(23)
    if local:
        # The top of the tree is descended once (serially, it is a few nodes); the
        # nodes of at most task_size particles it reaches, and its groups, are the
        # tasks shared out.
        task_size = max(8 * GROUP_SIZE, n // 512)
        jobs_i, jobs_f, jobs_cl = _descend(0, root, 0, 1, no_l[:20], no_l[20:], task_size,
                                           plummer, kappa, theta, alpha_w, node, first,
                                           n_child, start, count, has, amin)  # fmt: skip
    else:
        # The group walk alone: every group from the root, with no expansion of its own
        # ancestors.
        groups = _groups(first, n_child, start, count, GROUP_SIZE)
        n_g = groups.shape[0]
        jobs_i = np.zeros((n_g, 5), dtype=np.int64)
        jobs_f = np.zeros((n_g, 23))
        jobs_cl = root
        k = 0
        for gi in range(n_g):
            for t in range(groups[gi, 0], groups[gi, 1]):
                if act[t]:
                    jobs_i[k, 1] = groups[gi, 0]
                    jobs_i[k, 2] = groups[gi, 1]
                    jobs_i[k, 4] = 1
                    k += 1
                    break
        jobs_i = jobs_i[:k]
        jobs_f = jobs_f[:k]
    # Only jobs with a target due, shared out interleaved: prange gives each thread an
    # equal run of its range, and the targets due under individual time steps are bunched
    # in space (a shocked region, the denser bins), so runs of neighbouring jobs left one
    # thread most of the walk (measured on the 2 x 10^4 collision: its walk 1.57x faster
    # on two threads than on one with runs of all groups, 1.99x with those due).
    n_jobs = jobs_i.shape[0]
    stride = 8
    n_chunks = (n_jobs + stride - 1) // stride
    for chunk in prange(n_chunks):
        mine = np.arange(chunk, n_jobs, n_chunks)
        groups_here = mine[jobs_i[mine, 0] == 0]
        _jobs_forces(jobs_i, jobs_f, jobs_cl, groups_here, plummer, kappa, theta, alpha_w,
                     node, first, n_child, start, count, xs, act, order, kid, mass_t, phi_t,
                     dmass_t, central, G, local, acc, pot)  # fmt: skip
        for j in mine:
            if jobs_i[j, 0] == 1:
                # A task node: descended here, then its groups.
                sub_i, sub_f, sub_cl = _descend(
                    jobs_i[j, 1], jobs_cl, jobs_i[j, 3], jobs_i[j, 4], jobs_f[j, :20],
                    jobs_f[j, 20:], 0, plummer, kappa, theta, alpha_w, node, first, n_child,
                    start, count, has, amin,
                )  # fmt: skip
                _jobs_forces(sub_i, sub_f, sub_cl, np.arange(sub_i.shape[0]), plummer, kappa,
                             theta, alpha_w, node, first, n_child, start, count, xs, act,
                             order, kid, mass_t, phi_t, dmass_t, central, G, local, acc,
                             pot)  # fmt: skip


walk_serial, walk_parallel = serial_and_parallel(_walk_impl)
