r"""Barnes-Hut octree of the particles, with quadrupole moments, for the walk.

The tree (Barnes & Hut 1986) is built top-down into plain arrays: each node holds its
particles as a contiguous range of a permutation (the tree order), its mass, centre of
mass, traceless quadrupole :math:`Q_{ab} = \sum_k m_k (3 d_a d_b - d^2 \delta_{ab})`, the
radius :math:`b_\mathrm{max}` of the sphere about the centre of mass that holds its
particles, and its largest softening length.

:func:`build_tree` returns the arrays as a :class:`Tree`, a named tuple that Numba
passes and returns in nopython mode; it unpacks in field order (``walk(..., *tree,
...)``).

This module imports only numpy and numba.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

LEAF_SIZE = 16
"""Most particles in a leaf (a node with more is split, unless degenerate)."""


class Tree(NamedTuple):
    """The octree as arrays, one row per node; node 0 is the root. Nodes are numbered
    top-down, so children always have larger indices than their parent."""

    #: ``(n_nodes, 14)`` float64, what the walk reads per node in one row: centre of
    #: mass x y z (columns 0-2), mass (3), side (4), :math:`b_\mathrm{max}` (5), largest
    #: softening length (6), mass-weighted mean softening^2 (7), traceless quadrupole
    #: xx yy zz xy xz yz (8-13).
    node: np.ndarray
    #: ``(n_nodes,)`` int64, the first child (the children of a node are contiguous);
    #: -1 for a leaf.
    first: np.ndarray
    #: ``(n_nodes,)`` int64, the number of children (0 for a leaf).
    n_child: np.ndarray
    #: ``(n_nodes,)`` int64, where the node's particles begin in the tree order.
    start: np.ndarray
    #: ``(n_nodes,)`` int64, how many particles the node holds: ``order[start:start +
    #: count]``.
    count: np.ndarray
    #: ``(N,)`` int64, the particle indices in tree order.
    order: np.ndarray


@njit(cache=True)
def build_tree(x, m, eps, leaf_size):
    """Build the octree of the particles ``x`` (masses ``m``, softening lengths ``eps``),
    splitting nodes of more than ``leaf_size`` particles. Returns a :class:`Tree`."""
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
    return Tree(node, first, n_child, start[:n_nodes].copy(), count[:n_nodes].copy(), order)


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
    out = np.empty((n, a.shape[1]), dtype=a.dtype)
    out[: a.shape[0]] = a
    return out


@njit(cache=True)
def _grow_child(a, n):
    out = -np.ones((n, 8), dtype=np.int64)
    out[: a.shape[0]] = a
    return out
