r"""Self-gravity in Numba: direct summation and a Barnes-Hut octree with quadrupoles.

Both return, for every particle, the acceleration and the potential (code units)

.. math::

    \mathbf{a}_i = -G \sum_{j \ne i} m_j\, g(r_{ij})\, \mathbf{r}_{ij}, \qquad
    \phi_i = -G \sum_{j \ne i} m_j\, p(r_{ij}),

with :math:`g = 1/r^3`, :math:`p = 1/r` softened as in :mod:`sphastro.core.softening`.

The tree (Barnes & Hut 1986) is built top-down into plain arrays: each node holds its
particles as a contiguous range of a permutation, its mass, centre of mass, traceless
quadrupole :math:`Q_{ab} = \sum_k m_k (3 d_a d_b - d^2 \delta_{ab})`, the radius
:math:`b_\mathrm{max}` of the sphere about the centre of mass that holds its particles,
and its largest softening length. A node of side :math:`\ell` at distance :math:`d`
(from the centre of mass) is used as a multipole when

.. math::

    \ell / d < \theta, \qquad d > b_\mathrm{max} + \kappa \max(\epsilon_i,
    \epsilon_\mathrm{node}),

the second condition keeping softened interactions exact (no particle of the node lies
within the softening support of the target, or the target within theirs). Accepted nodes
contribute

.. math::

    \phi = -G\left[\frac{M}{d} + \frac{\mathbf{d}^T Q \mathbf{d}}{2 d^5}\right],\qquad
    \mathbf{a} = -G\left[\frac{M \mathbf{d}}{d^3} - \frac{Q\mathbf{d}}{d^5}
        + \frac{5}{2}\frac{(\mathbf{d}^T Q \mathbf{d})\,\mathbf{d}}{d^7}\right],

with :math:`\mathbf{d}` from the node's centre of mass to the target. The walk is a gather
loop over targets (each writes only its own row), threaded with ``prange``.

This module imports only numpy and numba.
"""

import numpy as np
from numba import njit, prange

from ._jit import serial_and_parallel
from .softening import softened_pair

LEAF_SIZE = 16


def _direct_impl(x, m, eps, kid, kappa, mass_t, phi_t, dmass_t, central, G, targets, acc, pot):
    """Direct sum for the particles ``targets`` (row t of acc/pot is particle targets[t])."""
    n = x.shape[0]
    for t in prange(targets.size):
        i = targets[t]
        ax = 0.0
        ay = 0.0
        az = 0.0
        ph = 0.0
        xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
        for j in range(n):
            if j == i:
                continue
            dx = xi0 - x[j, 0]
            dy = xi1 - x[j, 1]
            dz = xi2 - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            g, p = softened_pair(r2, eps[i], eps[j], kid, mass_t, phi_t, dmass_t, central, kappa)
            gm = m[j] * g
            ax -= gm * dx
            ay -= gm * dy
            az -= gm * dz
            ph -= m[j] * p
        acc[t, 0] = G * ax
        acc[t, 1] = G * ay
        acc[t, 2] = G * az
        pot[t] = G * ph


direct_serial, direct_parallel = serial_and_parallel(_direct_impl)


@njit(cache=True)
def build_tree(x, m, eps, leaf_size):
    """Build the octree. Returns a tuple of node arrays (see the module docstring)."""
    n = x.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = x[:, k].min()
        hi[k] = x[:, k].max()
    half0 = 0.5 * max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) * (1.0 + 1e-12) + 1e-300
    max_nodes = 2 * n + 64
    center = np.empty((max_nodes, 3))
    half = np.empty(max_nodes)
    start = np.empty(max_nodes, dtype=np.int64)
    count = np.empty(max_nodes, dtype=np.int64)
    child = -np.ones((max_nodes, 8), dtype=np.int64)
    order = np.arange(n)
    for k in range(3):
        center[0, k] = 0.5 * (lo[k] + hi[k])
    half[0] = half0
    start[0] = 0
    count[0] = n
    n_nodes = 1
    node = 0
    tmp = np.empty(n, dtype=np.int64)
    octant = np.empty(n, dtype=np.int64)
    while node < n_nodes:
        c = count[node]
        # Split nodes holding more than leaf_size particles, unless they are degenerate
        # (coincident particles: stop at 1e-12 of the root size).
        if c > leaf_size and half[node] > 1e-12 * half0:
            s = start[node]
            counts = np.zeros(8, dtype=np.int64)
            for p in range(s, s + c):
                j = order[p]
                o = 0
                if x[j, 0] >= center[node, 0]:
                    o |= 1
                if x[j, 1] >= center[node, 1]:
                    o |= 2
                if x[j, 2] >= center[node, 2]:
                    o |= 4
                octant[p] = o
                counts[o] += 1
            offs = np.zeros(9, dtype=np.int64)
            for o in range(8):
                offs[o + 1] = offs[o] + counts[o]
            fill = offs[:8].copy()
            for p in range(s, s + c):
                o = octant[p]
                tmp[s + fill[o]] = order[p]
                fill[o] += 1
            for p in range(s, s + c):
                order[p] = tmp[p]
            if n_nodes + 8 > max_nodes:
                # Grow the node arrays (rare: only for very clustered distributions).
                new_max = 2 * max_nodes
                center = _grow2(center, new_max)
                half = _grow1(half, new_max)
                start = _grow1i(start, new_max)
                count = _grow1i(count, new_max)
                child = _grow_child(child, new_max)
                max_nodes = new_max
            hh = 0.5 * half[node]
            for o in range(8):
                if counts[o] == 0:
                    continue
                cn = n_nodes
                n_nodes += 1
                child[node, o] = cn
                center[cn, 0] = center[node, 0] + (hh if o & 1 else -hh)
                center[cn, 1] = center[node, 1] + (hh if o & 2 else -hh)
                center[cn, 2] = center[node, 2] + (hh if o & 4 else -hh)
                half[cn] = hh
                start[cn] = s + offs[o]
                count[cn] = counts[o]
        node += 1
    # Moments, children before parents (children always have larger indices).
    mass = np.zeros(n_nodes)
    com = np.zeros((n_nodes, 3))
    quad = np.zeros((n_nodes, 6))  # xx, yy, zz, xy, xz, yz
    bmax = np.zeros(n_nodes)
    eps_max = np.zeros(n_nodes)
    eps2 = np.zeros(n_nodes)  # mass-weighted mean softening^2 (for Plummer multipoles)
    for nd in range(n_nodes - 1, -1, -1):
        leaf = True
        for o in range(8):
            if child[nd, o] >= 0:
                leaf = False
        if leaf:
            mt = 0.0
            cx = 0.0
            cy = 0.0
            cz = 0.0
            em = 0.0
            e2 = 0.0
            for p in range(start[nd], start[nd] + count[nd]):
                j = order[p]
                mt += m[j]
                cx += m[j] * x[j, 0]
                cy += m[j] * x[j, 1]
                cz += m[j] * x[j, 2]
                em = max(em, eps[j])
                e2 += m[j] * eps[j] * eps[j]
            cx /= mt
            cy /= mt
            cz /= mt
            q = np.zeros(6)
            b = 0.0
            for p in range(start[nd], start[nd] + count[nd]):
                j = order[p]
                dx = x[j, 0] - cx
                dy = x[j, 1] - cy
                dz = x[j, 2] - cz
                d2 = dx * dx + dy * dy + dz * dz
                q[0] += m[j] * (3 * dx * dx - d2)
                q[1] += m[j] * (3 * dy * dy - d2)
                q[2] += m[j] * (3 * dz * dz - d2)
                q[3] += m[j] * 3 * dx * dy
                q[4] += m[j] * 3 * dx * dz
                q[5] += m[j] * 3 * dy * dz
                b = max(b, np.sqrt(d2))
        else:
            mt = 0.0
            cx = 0.0
            cy = 0.0
            cz = 0.0
            em = 0.0
            e2 = 0.0
            for o in range(8):
                c = child[nd, o]
                if c >= 0:
                    mt += mass[c]
                    cx += mass[c] * com[c, 0]
                    cy += mass[c] * com[c, 1]
                    cz += mass[c] * com[c, 2]
                    em = max(em, eps_max[c])
                    e2 += mass[c] * eps2[c]
            cx /= mt
            cy /= mt
            cz /= mt
            q = np.zeros(6)
            b = 0.0
            for o in range(8):
                c = child[nd, o]
                if c < 0:
                    continue
                dx = com[c, 0] - cx
                dy = com[c, 1] - cy
                dz = com[c, 2] - cz
                d2 = dx * dx + dy * dy + dz * dz
                mc = mass[c]
                # Parallel-axis theorem for the traceless quadrupole.
                q[0] += quad[c, 0] + mc * (3 * dx * dx - d2)
                q[1] += quad[c, 1] + mc * (3 * dy * dy - d2)
                q[2] += quad[c, 2] + mc * (3 * dz * dz - d2)
                q[3] += quad[c, 3] + mc * 3 * dx * dy
                q[4] += quad[c, 4] + mc * 3 * dx * dz
                q[5] += quad[c, 5] + mc * 3 * dy * dz
                b = max(b, bmax[c] + np.sqrt(d2))
        mass[nd] = mt
        com[nd, 0] = cx
        com[nd, 1] = cy
        com[nd, 2] = cz
        for k in range(6):
            quad[nd, k] = q[k]
        bmax[nd] = b
        eps_max[nd] = em
        eps2[nd] = e2 / mt if mt > 0 else 0.0
    # Pack what the walk reads into one row per node (one or two cache lines per visit):
    # com xyz, mass, side, bmax, eps_max, eps2, quadrupole (6). Children of a node are
    # contiguous (created together), so a node is a first-child index and a count.
    node = np.empty((n_nodes, 14))
    first = np.full(n_nodes, -1, dtype=np.int64)
    n_child = np.zeros(n_nodes, dtype=np.int64)
    for nd in range(n_nodes):
        node[nd, 0:3] = com[nd]
        node[nd, 3] = mass[nd]
        node[nd, 4] = 2.0 * half[nd]
        node[nd, 5] = bmax[nd]
        node[nd, 6] = eps_max[nd]
        node[nd, 7] = eps2[nd]
        node[nd, 8:14] = quad[nd]
        for o in range(8):
            c = child[nd, o]
            if c >= 0:
                if first[nd] < 0:
                    first[nd] = c
                n_child[nd] += 1
    return node, first, n_child, start[:n_nodes].copy(), count[:n_nodes].copy(), order


@njit(cache=True)
def _grow1(a, n):
    out = np.empty(n, dtype=a.dtype)
    out[: a.size] = a
    return out


@njit(cache=True)
def _grow1i(a, n):
    out = np.empty(n, dtype=np.int64)
    out[: a.size] = a
    return out


@njit(cache=True)
def _grow2(a, n):
    out = np.empty((n, a.shape[1]))
    out[: a.shape[0]] = a
    return out


@njit(cache=True)
def _grow_child(a, n):
    out = -np.ones((n, 8), dtype=np.int64)
    out[: a.shape[0]] = a
    return out


def _walk_impl(
    x, m, eps, kid, kappa, mass_t, phi_t, dmass_t, central, G, theta, node, first, n_child,
    start, count, order, acc, pot,
):  # fmt: skip
    n = x.shape[0]
    n_chunks = (n + 63) // 64
    for chunk in prange(n_chunks):
        stack = np.empty(1024, dtype=np.int64)
        # Targets in tree order: consecutive targets are neighbours in space and walk
        # nearly the same nodes, which keeps those in cache.
        for t in range(chunk * 64, min(n, chunk * 64 + 64)):
            i = order[t]
            xi0, xi1, xi2 = x[i, 0], x[i, 1], x[i, 2]
            ei = eps[i]
            ax = 0.0
            ay = 0.0
            az = 0.0
            ph = 0.0
            stack[0] = 0
            top = 1
            while top > 0:
                top -= 1
                nd = stack[top]
                dx = xi0 - node[nd, 0]
                dy = xi1 - node[nd, 1]
                dz = xi2 - node[nd, 2]
                d2 = dx * dx + dy * dy + dz * dz
                soft = kappa * max(ei, node[nd, 6]) if kid >= 0 else 0.0
                lim = node[nd, 5] + soft
                if node[nd, 4] * node[nd, 4] < theta * theta * d2 and d2 > lim * lim:
                    # Plummer softening is not compact: soften the expansion with the
                    # pair rule eps_ij^2 = (eps_i^2 + eps_j^2) / 2 (node: mean eps_j^2).
                    s2 = d2 + 0.5 * (ei * ei + node[nd, 7]) if kid < 0 else d2
                    inv = 1.0 / np.sqrt(s2)
                    inv2 = inv * inv
                    inv3 = inv2 * inv
                    inv5 = inv3 * inv2
                    qdx = node[nd, 8] * dx + node[nd, 11] * dy + node[nd, 12] * dz
                    qdy = node[nd, 11] * dx + node[nd, 9] * dy + node[nd, 13] * dz
                    qdz = node[nd, 12] * dx + node[nd, 13] * dy + node[nd, 10] * dz
                    dqd = dx * qdx + dy * qdy + dz * qdz
                    mm = node[nd, 3]
                    f = mm * inv3 + 2.5 * dqd * inv5 * inv2
                    ax += -f * dx + qdx * inv5
                    ay += -f * dy + qdy * inv5
                    az += -f * dz + qdz * inv5
                    ph -= mm * inv + 0.5 * dqd * inv5
                    continue
                nc = n_child[nd]
                if nc > 0:
                    if top + nc > stack.size:
                        grown = np.empty(2 * stack.size, dtype=np.int64)
                        grown[: stack.size] = stack
                        stack = grown
                    for c in range(first[nd], first[nd] + nc):
                        stack[top] = c
                        top += 1
                    continue
                for p in range(start[nd], start[nd] + count[nd]):
                    j = order[p]
                    if j == i:
                        continue
                    rx = xi0 - x[j, 0]
                    ry = xi1 - x[j, 1]
                    rz = xi2 - x[j, 2]
                    r2 = rx * rx + ry * ry + rz * rz
                    g, pp = softened_pair(
                        r2, ei, eps[j], kid, mass_t, phi_t, dmass_t, central, kappa
                    )
                    gm = m[j] * g
                    ax -= gm * rx
                    ay -= gm * ry
                    az -= gm * rz
                    ph -= m[j] * pp
            acc[i, 0] = G * ax
            acc[i, 1] = G * ay
            acc[i, 2] = G * az
            pot[i] = G * ph


walk_serial, walk_parallel = serial_and_parallel(_walk_impl)
