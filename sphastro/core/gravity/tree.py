r"""Barnes-Hut octree of the particles, with quadrupole moments, for the walk.

The tree (Barnes & Hut 1986) is built top-down into plain arrays: each node holds its
particles as a contiguous range of a permutation (the tree order), its mass, centre of
mass, traceless quadrupole :math:`Q_{ab} = \sum_k m_k (3 d_a d_b - d^2 \delta_{ab})`, the
radius :math:`b_\mathrm{max}` of the sphere about the centre of mass that holds its
particles, and its largest softening length.

:func:`build_tree` returns the arrays as a :class:`Tree`, a named tuple that Numba
passes and returns in nopython mode; it unpacks in field order (``walk(..., *tree,
...)``).

The build is parallel (:func:`build_tree`, ``parallel=True``): the top of the tree is
split breadth first with each split a stable sort by octant shared out among the
threads in runs, down to nodes of at most max(``SUBTREE_SIZE``, N / 256) particles; each
of those then grows its subtree on one thread, once to count its nodes and, once the
node arrays are made to the exact size, again to write its nodes and moments straight
into their final rows. Each split sorts the permutation and reads the positions again in
its order, so that the next split reads its particles in a row. The serial and the
parallel build give the same tree, to the bit.

This module imports only numpy and numba.
"""

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .._jit import serial_and_parallel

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
    #: ``(N,)`` int32, the particle indices in tree order.
    order: np.ndarray


SUBTREE_SIZE = 4096
"""The top of the tree is split serially down to nodes of at most
max(``SUBTREE_SIZE``, N / 256) particles; the subtrees below them are built in
parallel."""

N_CHUNKS = 16
"""Runs of a top node's range that the threads sort in parallel."""


def build_tree(x, m, eps, leaf_size, parallel=True):
    """Build the octree of the particles ``x`` (masses ``m``, softening lengths ``eps``),
    splitting nodes of more than ``leaf_size`` particles, on all of Numba's threads
    (``parallel``) or on one. Returns a :class:`Tree`; both builds give the same one."""
    fn = build_tree_parallel if parallel else build_tree_serial
    return fn(x, m, eps, leaf_size)


def _build_impl(x, m, eps, leaf_size):
    """The build: the top of the tree breadth first, each split shared out among the
    threads, down to nodes of at most max(``SUBTREE_SIZE``, N / 256) particles; then the
    subtree under each of those on its own thread (each writes only its own rows and its
    own range of the tree order), split once to count its nodes and again to write them;
    then the top's moments."""
    n = x.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = x[:, k].min()
        hi[k] = x[:, k].max()
    half0 = 0.5 * max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) * (1.0 + 1e-12) + 1e-300
    # Degenerate nodes (coincident particles) are not split: stop at 1e-12 of the root.
    min_half = 1e-12 * half0
    # The tree order in int32 (4 bytes a particle less, in the build and the walk).
    order = np.empty(n, dtype=np.int32)
    for i in range(n):
        order[i] = i
    xs = x.copy()  # the positions in tree order, so that each split reads them in a row
    tmp_o = np.empty(n, dtype=np.int32)
    octant = np.empty(n, dtype=np.int8)
    sub = max(SUBTREE_SIZE, n // 256, leaf_size)
    # The top. A split is a stable sort by octant in N_CHUNKS runs of the node's range:
    # each run counts its octants, then writes them where the counts before it end.
    geo, li = _root(0.5 * (lo + hi), half0, 0, n, 64)
    cnt = np.zeros((N_CHUNKS, 8), dtype=np.int64)
    pos = np.empty((N_CHUNKS, 8), dtype=np.int64)
    n_top = 1
    nd = 0
    while nd < n_top:
        s, c = li[nd, 0], li[nd, 1]
        if c > sub and geo[nd, 3] > min_half:
            step = (c + N_CHUNKS - 1) // N_CHUNKS
            for ch in prange(N_CHUNKS):
                _octants(xs, octant, s + ch * step, min(s + c, s + (ch + 1) * step), geo[nd],
                         cnt[ch])  # fmt: skip
            q = s
            for o in range(8):
                for ch in range(N_CHUNKS):
                    pos[ch, o] = q
                    q += cnt[ch, o]
            for ch in prange(N_CHUNKS):
                a, b = s + ch * step, min(s + c, s + (ch + 1) * step)
                _scatter(order, octant, tmp_o, a, b, pos[ch])
            for ch in prange(N_CHUNKS):
                a, b = s + ch * step, min(s + c, s + (ch + 1) * step)
                _reorder(x, xs, order, tmp_o, a, b)
            if n_top + 8 > geo.shape[0]:
                geo, li = _grow2(geo, 2 * geo.shape[0]), _grow2(li, 2 * geo.shape[0])
            n_top = _children(geo, li, nd, cnt.sum(axis=0), n_top)
        nd += 1
    # The top's unsplit nodes are the subtrees' roots (local node 0 of each).
    roots = np.flatnonzero(li[:n_top, 3] == 0)
    n_sub = roots.size
    # Two passes over the subtrees. The first splits each one and keeps only its number
    # of nodes (its split arrays are freed as soon as it is counted); the tree order of
    # its particles is then final. The final node arrays are made to that exact size,
    # and the second pass splits each subtree again (the same nodes: a stable sort of
    # sorted particles) and writes its moments straight into them. No scratch of rows
    # for all the subtrees (N / 2 rows of 14 floats and 4 links: 64 bytes a particle
    # beside the final arrays at the build's peak), and no serial redo of clustered
    # subtrees that overflowed it.
    n_local = np.zeros(n_sub, dtype=np.int64)
    # Interleaved shares, as the walk's jobs: neighbouring subtrees are alike in size.
    n_shares = (n_sub + 7) // 8
    for share in prange(n_shares):
        for i in range(share, n_sub, n_shares):
            r = roots[i]
            _, _, nl = _split_nodes(x, xs, order, tmp_o, octant, geo[r], li[r], leaf_size,
                                    min_half, li[r, 1] // 4 + 16)  # fmt: skip
            n_local[i] = nl
    # Final numbering: the top's nodes, then each subtree's below its root, in turn.
    off = np.empty(n_sub + 1, dtype=np.int64)
    off[0] = n_top
    for i in range(n_sub):
        off[i + 1] = off[i] + n_local[i] - 1
    n_nodes = off[n_sub]
    node = np.empty((n_nodes, 14))
    first = np.full(n_nodes, -1, dtype=np.int64)
    n_child = np.zeros(n_nodes, dtype=np.int64)
    start = np.empty(n_nodes, dtype=np.int64)
    count = np.empty(n_nodes, dtype=np.int64)
    for share in prange(n_shares):
        for i in range(share, n_sub, n_shares):
            r = roots[i]
            # Room for the counted nodes (+ 8: the arrays are never grown).
            g, lk, nl = _split_nodes(x, xs, order, tmp_o, octant, geo[r], li[r], leaf_size,
                                     min_half, n_local[i] + 8)  # fmt: skip
            _moments(xs, order, m, eps, g, lk, nl, r, off[i], node, first, n_child, start,
                     count)  # fmt: skip
    # The top's own nodes: links, then moments children before parents (children always
    # have larger indices, and the subtrees' roots are done).
    for nd in range(n_top - 1, -1, -1):
        if li[nd, 3] > 0:
            start[nd], count[nd] = li[nd, 0], li[nd, 1]
            first[nd], n_child[nd] = li[nd, 2], li[nd, 3]
            node[nd, 4] = 2.0 * geo[nd, 3]
            _parent_moments(node, first[nd], n_child[nd], node[nd])
    return Tree(node, first, n_child, start, count, order)


build_tree_serial, build_tree_parallel = serial_and_parallel(_build_impl)


@njit(cache=True)
def _root(center, half, start, count, cap):
    """Node arrays with one node: ``geo`` rows (centre x y z, half side) and ``li`` rows
    (start, count, first child or -1, number of children)."""
    geo = np.empty((max(cap, 16), 4))
    li = np.empty((max(cap, 16), 4), dtype=np.int64)
    geo[0, :3] = center
    geo[0, 3] = half
    li[0, 0] = start
    li[0, 1] = count
    li[0, 2] = -1
    li[0, 3] = 0
    return geo, li


@njit(cache=True, inline="always")
def _octants(xs, octant, a, b, g, cnt):
    """The octant (bits x, y, z) about centre ``g[:3]`` of particles ``a : b`` of the tree
    order, and how many are in each (``cnt``)."""
    cnt[:] = 0
    for p in range(a, b):
        o = 0
        if xs[p, 0] >= g[0]:
            o |= 1
        if xs[p, 1] >= g[1]:
            o |= 2
        if xs[p, 2] >= g[2]:
            o |= 4
        octant[p] = o
        cnt[o] += 1


@njit(cache=True, inline="always")
def _scatter(order, octant, tmp_o, a, b, pos):
    """The particle indices ``order[a : b]`` to ``tmp_o`` at ``pos[octant]``, in turn
    (stable)."""
    for p in range(a, b):
        o = octant[p]
        q = pos[o]
        pos[o] += 1
        tmp_o[q] = order[p]


@njit(cache=True, inline="always")
def _reorder(x, xs, order, tmp_o, a, b):
    """The new order of ``a : b`` from ``tmp_o``, and the positions in it read again from
    ``x`` (``xs[p] = x[order[p]]``): no second buffer of positions (24 bytes a particle
    at the build's peak) to sort them through."""
    for p in range(a, b):
        j = tmp_o[p]
        order[p] = j
        xs[p, 0] = x[j, 0]
        xs[p, 1] = x[j, 1]
        xs[p, 2] = x[j, 2]


@njit(cache=True)
def _children(geo, li, nd, counts, n_nodes):
    """Node ``nd``'s children, one per non-empty octant (``counts``), numbered from
    ``n_nodes`` on, their particles in octant order from the node's start. Returns the new
    number of nodes."""
    hh = 0.5 * geo[nd, 3]
    q = li[nd, 0]
    for o in range(8):
        if counts[o] == 0:
            continue
        cn = n_nodes
        n_nodes += 1
        if li[nd, 2] < 0:
            li[nd, 2] = cn
        li[nd, 3] += 1
        geo[cn, 0] = geo[nd, 0] + (hh if o & 1 else -hh)
        geo[cn, 1] = geo[nd, 1] + (hh if o & 2 else -hh)
        geo[cn, 2] = geo[nd, 2] + (hh if o & 4 else -hh)
        geo[cn, 3] = hh
        li[cn, 0] = q
        li[cn, 1] = counts[o]
        li[cn, 2] = -1
        li[cn, 3] = 0
        q += counts[o]
    return n_nodes


@njit(cache=True)
def _split_nodes(x, xs, order, tmp_o, octant, g0, l0, leaf_size, min_half, cap):
    """Breadth-first splitting of one node (``geo`` row ``g0``, ``li`` row ``l0``, as
    :func:`_root`): each node of more than ``leaf_size`` particles and a half side above
    ``min_half`` gets a child per non-empty octant (:func:`_children`), its particles
    sorted stably by octant (``order`` through ``tmp_o``, and ``xs`` read again from ``x``).
    Node 0 is the given node. Returns ``geo``, ``li`` and the number of nodes; ``cap`` is
    the first size of the arrays."""
    geo, li = _root(g0[:3], g0[3], l0[0], l0[1], cap)
    counts = np.empty(8, dtype=np.int64)
    pos = np.empty(8, dtype=np.int64)
    n_nodes = 1
    nd = 0
    while nd < n_nodes:
        s, c = li[nd, 0], li[nd, 1]
        if c > leaf_size and geo[nd, 3] > min_half:
            _octants(xs, octant, s, s + c, geo[nd], counts)
            q = s
            for o in range(8):
                pos[o] = q
                q += counts[o]
            _scatter(order, octant, tmp_o, s, s + c, pos)
            _reorder(x, xs, order, tmp_o, s, s + c)
            if n_nodes + 8 > geo.shape[0]:
                # Grow the node arrays (only for clustered distributions).
                geo, li = _grow2(geo, 2 * geo.shape[0]), _grow2(li, 2 * geo.shape[0])
            n_nodes = _children(geo, li, nd, counts, n_nodes)
        nd += 1
    return geo, li, n_nodes


@njit(cache=True)
def _moments(xs, order, m, eps, geo, li, n_local, root, off, node, first, n_child, start,
             count):  # fmt: skip
    """The moments of a subtree's nodes ``0 : n_local`` (from :func:`_split_nodes`),
    children before parents, straight into the tree's arrays: its local node 0 is the
    top's node ``root``, local node ``l > 0`` is node ``off + l - 1`` (so each subtree
    writes only its own rows)."""
    for loc in range(n_local - 1, -1, -1):
        nd = root if loc == 0 else off + loc - 1
        row = node[nd]
        row[4] = 2.0 * geo[loc, 3]
        s, c, kids = li[loc, 0], li[loc, 1], li[loc, 3]
        start[nd] = s
        count[nd] = c
        n_child[nd] = kids
        if kids > 0:
            f = off + li[loc, 2] - 1
            first[nd] = f
            _parent_moments(node, f, kids, row)
            continue
        first[nd] = -1
        mt = cx = cy = cz = em = e2 = 0.0
        for p in range(s, s + c):
            j = order[p]
            mt += m[j]
            cx += m[j] * xs[p, 0]
            cy += m[j] * xs[p, 1]
            cz += m[j] * xs[p, 2]
            em = max(em, eps[j])
            e2 += m[j] * eps[j] * eps[j]
        cx /= mt
        cy /= mt
        cz /= mt
        q0 = q1 = q2 = q3 = q4 = q5 = 0.0
        b = 0.0
        for p in range(s, s + c):
            mj = m[order[p]]
            dx = xs[p, 0] - cx
            dy = xs[p, 1] - cy
            dz = xs[p, 2] - cz
            d2 = dx * dx + dy * dy + dz * dz
            q0 += mj * (3 * dx * dx - d2)
            q1 += mj * (3 * dy * dy - d2)
            q2 += mj * (3 * dz * dz - d2)
            q3 += mj * 3 * dx * dy
            q4 += mj * 3 * dx * dz
            q5 += mj * 3 * dy * dz
            b = max(b, np.sqrt(d2))
        _set_row(row, cx, cy, cz, mt, b, em, e2 / mt if mt > 0 else 0.0, q0, q1, q2, q3, q4, q5)


@njit(cache=True)
def _parent_moments(rows, c0, n_c, row):
    """A parent's moments in ``row`` from its children's rows ``c0 : c0 + n_c``: mass,
    centre of mass, the quadrupole by the parallel-axis theorem, b_max, softenings."""
    mt = cx = cy = cz = em = e2 = 0.0
    for c in range(c0, c0 + n_c):
        mc = rows[c, 3]
        mt += mc
        cx += mc * rows[c, 0]
        cy += mc * rows[c, 1]
        cz += mc * rows[c, 2]
        em = max(em, rows[c, 6])
        e2 += mc * rows[c, 7]
    cx /= mt
    cy /= mt
    cz /= mt
    q0 = q1 = q2 = q3 = q4 = q5 = 0.0
    b = 0.0
    for c in range(c0, c0 + n_c):
        dx = rows[c, 0] - cx
        dy = rows[c, 1] - cy
        dz = rows[c, 2] - cz
        d2 = dx * dx + dy * dy + dz * dz
        mc = rows[c, 3]
        q0 += rows[c, 8] + mc * (3 * dx * dx - d2)
        q1 += rows[c, 9] + mc * (3 * dy * dy - d2)
        q2 += rows[c, 10] + mc * (3 * dz * dz - d2)
        q3 += rows[c, 11] + mc * 3 * dx * dy
        q4 += rows[c, 12] + mc * 3 * dx * dz
        q5 += rows[c, 13] + mc * 3 * dy * dz
        b = max(b, rows[c, 5] + np.sqrt(d2))
    _set_row(row, cx, cy, cz, mt, b, em, e2 / mt if mt > 0 else 0.0, q0, q1, q2, q3, q4, q5)


@njit(cache=True, inline="always")
def _set_row(row, cx, cy, cz, mt, b, em, e2, q0, q1, q2, q3, q4, q5):
    """One node's row, all but its side (column 4)."""
    row[0] = cx
    row[1] = cy
    row[2] = cz
    row[3] = mt
    row[5] = b
    row[6] = em
    row[7] = e2
    row[8] = q0
    row[9] = q1
    row[10] = q2
    row[11] = q3
    row[12] = q4
    row[13] = q5


@njit(cache=True)
def _grow1(a, n):
    out = np.empty(n, dtype=a.dtype)
    out[: a.size] = a
    return out


@njit(cache=True)
def _grow2(a, n):
    out = np.empty((n, a.shape[1]), dtype=a.dtype)
    out[: a.shape[0]] = a
    return out
