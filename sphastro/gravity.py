"""Self-gravity of a set of particles, with units: ``accelerations`` and ``potential``.

A thin frontend in the style of pytreegrav: it validates the input, converts the
Quantities once (to a unit system of the positions' length unit, the masses' mass unit
and seconds), and calls the Numba core of :mod:`sphastro.core.gravity`.

Examples
--------
>>> import astropy.units as u, numpy as np
>>> from sphastro import gravity
>>> x = [[0, 0, 0], [1, 0, 0]] * u.au
>>> m = [1, 1e-3] * u.M_sun
>>> a = gravity.accelerations(x, m, softening=0 * u.au, method="direct")
>>> a.unit
Unit("AU / s2")
"""

from __future__ import annotations

import astropy.constants as const
import astropy.units as u
import numpy as np

from .core import gravity as core
from .core import kernels, softening
from .parameters import Parameter
from .units import _convert, check_finite

__all__ = ["accelerations", "potential", "prepare"]

METHODS = ("tree", "direct")


def prepare(positions, masses, softening_length, G, kernel):
    """Validate and convert; return code-unit arrays and the output units.

    Positions must be an (N, 3) length Quantity and masses an (N,) mass Quantity (or both
    plain floats, with G a float, for dimensionless problems). Softening is a length
    (scalar or per particle; 0 for none), ``kernel`` is ``"plummer"`` or an SPH kernel name.
    """
    if isinstance(positions, u.Quantity):
        length = positions.unit
        _convert(positions, u.m, "positions", "a length Quantity")
        if not isinstance(masses, u.Quantity):
            raise u.UnitTypeError("masses: expected a mass Quantity to go with the positions")
        mass_unit = masses.unit
        _convert(masses, u.kg, "masses", "a mass Quantity")
        x, m = positions.value, masses.value
        eps = _convert(u.Quantity(softening_length), length, "softening", "a length Quantity")
        g = _convert(u.Quantity(G), length**3 / (mass_unit * u.s**2), "G",
                     "a gravitational constant")  # fmt: skip
    else:
        if isinstance(masses, u.Quantity) or isinstance(G, u.Quantity):
            raise u.UnitTypeError(
                "positions: plain numbers given while masses or G carry units; "
                "give positions as a length Quantity"
            )
        length = mass_unit = None
        x, m, eps, g = positions, masses, softening_length, G
    x = np.ascontiguousarray(check_finite(x, "positions"), dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"positions: expected shape (N, 3), got {x.shape}")
    n = x.shape[0]
    if n == 0:
        raise ValueError("positions: zero particles")
    m = np.array(check_finite(m, "masses"), dtype=np.float64).reshape(-1)
    if m.size == 1:
        m = np.full(n, m[0])
    if m.shape != (n,):
        raise ValueError(f"masses: expected {n} values, got {m.size}")
    if np.any(m < 0):
        raise ValueError("masses: negative mass")
    eps = np.array(check_finite(eps, "softening"), dtype=np.float64).reshape(-1)
    if eps.size == 1:
        eps = np.full(n, eps[0])
    if eps.shape != (n,):
        raise ValueError(f"softening: expected a scalar or {n} values, got {eps.size}")
    if np.any(eps < 0):
        raise ValueError("softening: negative softening length")
    g = float(check_finite(g, "G"))
    if kernel == "plummer":
        kid = softening.PLUMMER
        kappa = 0.0
    else:
        kid = kernels.kernel_id(kernel)
        kappa = float(kernels.KERNEL_SUPPORT[kid])
        if np.any(eps == 0):
            raise ValueError("softening: kernel softening needs a positive length per particle")
    return x, m, eps, g, kid, kappa, length, mass_unit


_OPENING_ANGLE = Parameter("opening_angle", None, 0.5, "tree opening angle", minimum=0,
                           strict=True, maximum=1.5)  # fmt: skip
#: The relative opening criterion's alpha (shared with :class:`~sphastro.SelfGravity`).
FORCE_ACCURACY = Parameter("force_accuracy", None, None, "relative opening criterion alpha "
                           "(None: geometric only)", minimum=0, strict=True, maximum=1)  # fmt: skip
#: Whether the tree walk takes far nodes through local expansions (cell-cell, as an FMM),
#: shared with :class:`~sphastro.SelfGravity`.
LOCAL_EXPANSIONS = Parameter("local_expansions", None, True, "far nodes through local "
                             "expansions (False: the group walk alone)", kind="bool")  # fmt: skip


def _evaluate(positions, masses, softening_length, method, opening_angle, G, kernel, parallel,
              force_accuracy=None, local_expansions=True):  # fmt: skip
    if method not in METHODS:
        raise ValueError(f"method: unknown {method!r}; choose one of {METHODS}")
    opening_angle = _OPENING_ANGLE.check(opening_angle, "")
    local = LOCAL_EXPANSIONS.check(local_expansions, "")
    if force_accuracy is not None:
        force_accuracy = FORCE_ACCURACY.check(force_accuracy, "")
        if method == "direct":
            raise ValueError("force_accuracy: applies to method='tree' (direct summation "
                             "has no opening criterion)")  # fmt: skip
    x, m, eps, g, kid, kappa, length, mass_unit = prepare(
        positions, masses, softening_length, G, kernel
    )
    n = x.shape[0]
    acc = np.zeros((n, 3))
    pot = np.zeros(n)
    tables = (softening.MASS_TABLE, softening.PHI_TABLE, softening.DMASS_TABLE, softening.CENTRAL)
    try:
        if method == "direct" or n <= core.LEAF_SIZE:
            fn = core.direct_parallel if parallel else core.direct_serial
            fn(x, m, eps, kid, kappa, *tables, g, np.arange(n), acc, pot)
        else:
            tree = build_tree(x, m, eps, parallel)
            fn = core.walk_parallel if parallel else core.walk_serial
            everyone = np.ones(n, dtype=np.bool_)
            fn(x, m, eps, kid, kappa, *tables, g, float(opening_angle), *tree, acc, pot,
               everyone, 0.0, np.zeros((0, 3)), local)  # fmt: skip
            if force_accuracy is not None:
                # The relative criterion needs each target's |a|: the geometric pass's,
                # read by the walk before it writes the new accelerations over them.
                fn(x, m, eps, kid, kappa, *tables, g, float(opening_angle), *tree, acc, pot,
                   everyone, float(force_accuracy), acc, local)  # fmt: skip
    except ZeroDivisionError:  # the serial loops divide with Python's error model
        acc[:] = np.inf
    check_finite_gravity(x, eps, acc, pot, "gravity")
    return acc, pot, length, mass_unit


def check_finite_gravity(x, eps, acc, pot, owner: str, ids=None) -> None:
    """Raise where a gravity evaluation gave NaN or inf, naming the first such particle
    (by index, or by id where ``ids`` are given) and the cause: two particles at one
    position with zero softening, or values beyond float64 (an overflowing result, an
    underflowing separation).

    Raises
    ------
    FloatingPointError
    """
    if np.all(np.isfinite(acc)) and np.all(np.isfinite(pot)):
        return
    bad = int(np.flatnonzero(~np.isfinite(acc).all(axis=1) | ~np.isfinite(pot))[0])
    same = np.flatnonzero(np.all(x == x[bad], axis=1))
    if same.size <= 1 or not np.any(eps[same] == 0):
        same = _coincident_unsoftened(x, eps)
    label = "particle" if ids is None else "particle id"
    if ids is not None:
        bad, same = int(ids[bad]), np.asarray(ids)[same]
    if same.size > 1:
        cause = f"{label}s {same[:2].tolist()} sit at the same position with zero softening"
    else:
        cause = ("the result overflows or a separation underflows (positions and masses "
                 "too extreme for float64 in these units); choose other units or a "
                 "softening")  # fmt: skip
    raise FloatingPointError(f"{owner}: non-finite acceleration of {label} {bad}: {cause}")


def _coincident_unsoftened(x, eps) -> np.ndarray:
    """Indices of the first group of particles at one position, one of them unsoftened
    (an empty array if there is none)."""
    _, inverse, counts = np.unique(x, axis=0, return_inverse=True, return_counts=True)
    for group in np.flatnonzero(counts > 1):
        members = np.flatnonzero(inverse.ravel() == group)
        if np.any(eps[members] == 0):
            return members
    return np.zeros(0, dtype=np.int64)


def build_tree(x, m, eps, parallel: bool = True):
    """The octree of code-unit arrays (for benchmarks and tests), built on all of Numba's
    threads (``parallel``) or on one."""
    return core.build_tree(x, m, eps, core.LEAF_SIZE, parallel)


def accelerations(
    positions,
    masses,
    *,
    softening,
    method: str = "tree",
    opening_angle: float = 0.5,
    G=const.G,
    kernel: str = "plummer",
    parallel: bool = True,
    force_accuracy=None,
    local_expansions: bool = True,
):
    """Gravitational accelerations of every particle due to all others.

    Parameters
    ----------
    positions : Quantity (N, 3)
        Positions (any length unit), or plain floats when ``G`` is a float.
    masses : Quantity (N,)
        Masses (any mass unit).
    softening : Quantity
        Softening length, a scalar or one per particle (0 for Newtonian point masses with
        Plummer softening).
    method : {"tree", "direct"}
        Barnes-Hut octree with quadrupoles, or direct summation (O(N^2)).
    opening_angle : float
        Barnes-Hut :math:`\\theta`: a node of side l at distance d is used whole if
        l/d < theta (with ``force_accuracy``, theta is the largest angle allowed).
    G : Quantity or float
        The gravitational constant (default: CODATA, :data:`astropy.constants.G`).
    kernel : str
        ``"plummer"`` or an SPH kernel name for kernel softening (Price & Monaghan 2007).
    parallel : bool
    force_accuracy : float, optional
        :math:`\\alpha` of the relative opening criterion (see
        :mod:`sphastro.core.gravity.walk`): a node of mass M within :math:`b_{max}` of
        its centre of mass is used whole only if also :math:`G M b_{max}^3 / d^5 \\le
        \\alpha |\\mathbf{a}|`. The accelerations :math:`|\\mathbf{a}|` come from a
        first, geometric pass at ``opening_angle``, so this costs both passes; in a
        simulation (:class:`~sphastro.SelfGravity`) the last step's are used instead.
    local_expansions : bool
        Take the far field of each cell of the tree once, through a local (Taylor)
        expansion about its centre that its particles share (cell-cell interactions, as
        in a fast multipole method), where that keeps the error of the same opening
        criterion; False: every group of targets sums every node it accepts (the group
        walk alone). See :mod:`sphastro.core.gravity.walk`.

    Returns
    -------
    Quantity (N, 3)
        In units of the positions' length per second squared (plain floats when
        dimensionless).
    """
    acc, _, length, _ = _evaluate(
        positions, masses, softening, method, opening_angle, G, kernel, parallel, force_accuracy,
        local_expansions,
    )  # fmt: skip
    return acc if length is None else acc * (length / u.s**2)


def potential(
    positions,
    masses,
    *,
    softening,
    method: str = "tree",
    opening_angle: float = 0.5,
    G=const.G,
    kernel: str = "plummer",
    parallel: bool = True,
    force_accuracy=None,
    local_expansions: bool = True,
):
    """Gravitational potential at every particle due to all others (same arguments as
    :func:`accelerations`); in (length / s)^2. The potential energy is
    ``0.5 * sum(m * potential)``."""
    _, pot, length, _ = _evaluate(
        positions, masses, softening, method, opening_angle, G, kernel, parallel, force_accuracy,
        local_expansions,
    )  # fmt: skip
    return pot if length is None else pot * (length / u.s) ** 2
