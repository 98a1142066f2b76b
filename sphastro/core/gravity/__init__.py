r"""Self-gravity in Numba: direct summation and a Barnes-Hut octree with quadrupoles.

Both return, for every particle, the acceleration and the potential (code units)

.. math::

    \mathbf{a}_i = -G \sum_{j \ne i} m_j\, g(r_{ij})\, \mathbf{r}_{ij}, \qquad
    \phi_i = -G \sum_{j \ne i} m_j\, p(r_{ij}),

with :math:`g = 1/r^3`, :math:`p = 1/r` softened as in :mod:`sphastro.core.softening`.

The package has one module per job:

* :mod:`~sphastro.core.gravity.direct`: direct summation over all pairs
  (``direct_serial``, ``direct_parallel``);
* :mod:`~sphastro.core.gravity.tree`: the Barnes-Hut octree with quadrupoles
  (:class:`~sphastro.core.gravity.tree.Tree`, ``build_tree``, ``LEAF_SIZE``);
* :mod:`~sphastro.core.gravity.walk`: the walk shared by groups of targets, the cells'
  local expansions, the interaction lists and their sums (``walk_serial``,
  ``walk_parallel``, ``GROUP_SIZE``).

A tree force is ``tree = build_tree(x, m, eps, LEAF_SIZE, parallel)`` then ``walk_parallel(x, m,
eps, kid, kappa, *tables, G, theta, *tree, acc, pot, active, alpha, a_last, local)``
(``alpha = 0`` and an empty ``(0, 3)`` ``a_last``: the geometric opening criterion
alone; else ``a_last`` holds the targets' last accelerations, and may be ``acc`` itself;
``local``:
far nodes through the cells' local expansions, else the group walk alone).

This package imports only numpy and numba.
"""

from .direct import direct_parallel, direct_serial
from .tree import LEAF_SIZE, Tree, build_tree
from .walk import GROUP_SIZE, walk_parallel, walk_serial

__all__ = [
    "GROUP_SIZE",
    "LEAF_SIZE",
    "Tree",
    "build_tree",
    "direct_parallel",
    "direct_serial",
    "walk_parallel",
    "walk_serial",
]
