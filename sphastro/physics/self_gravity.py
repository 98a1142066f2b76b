"""Self-gravity of all particles in a scene (tree or direct summation)."""

from __future__ import annotations

import numpy as np

from ..core import gravity as core
from ..core import kernels
from ..core import softening as soft
from ..fields import Field
from ..gravity import FORCE_ACCURACY, LOCAL_EXPANSIONS
from ..parameters import Parameter
from .base import Context, Derivatives, PhysicsModule

_TABLES = (soft.MASS_TABLE, soft.PHI_TABLE, soft.DMASS_TABLE, soft.CENTRAL)

#: The gravitational constant of a gravity module: the scene's (``UnitSystem.G``) unless
#: given (a Quantity; a number in a dimensionless scene).
GRAVITATIONAL_CONSTANT = Parameter(
    "G", "gravitational constant", None, "gravitational constant (default: the scene's)",
    minimum=0, strict=True,
)  # fmt: skip

#: The gravitational potential, as SWIFT writes it.
POTENTIAL_FIELD = Field(
    "potential", "Potentials", "specific energy", "Co-moving gravitational potentials", -1.0
)


class SelfGravity(PhysicsModule):
    r"""Newtonian self-gravity, :math:`\mathbf{a}_i = -\nabla_i \phi`, by a Barnes-Hut
    octree with quadrupoles (or direct summation), see :mod:`sphastro.core.gravity`.

    Parameters
    ----------
    G : Quantity, optional
        The gravitational constant; by default the scene's (``UnitSystem.G``).
    softening : Quantity or "smoothing_length"
        A fixed softening length, or ``"smoothing_length"``: kernel
        softening with each particle's SPH smoothing length, so that gas feels the
        gravity of the same mass distribution the SPH density describes
        (Price & Monaghan 2007). That needs a module that provides smoothing lengths
        (:class:`~sphastro.Hydrodynamics`) earlier in the scene.
    kernel : str
        ``"plummer"`` or an SPH kernel name for a fixed softening; with
        ``"smoothing_length"`` it must be the hydro module's kernel (default: cubic).
    max_softening : Quantity, optional
        With ``"smoothing_length"``: :math:`\epsilon_i = \min(h_i, \epsilon_{max})`.
        Gas keeps the consistent softening at h where it is dense; particles that have
        expanded beyond :math:`\epsilon_{max}` (a collision's debris, with h up to many
        planet radii) get a fixed softening, as every gas particle has in SWIFT. Besides
        sparing sparse debris a softening larger than the planets, this keeps the tree
        walk fast: a node within a huge softening length cannot be accepted as a
        multipole. Measured 13 h into the default collision (h up to 20 R_J): the walk
        took 157 ms uncapped, 79 ms capped at 0.25 R_J.
    method : {"tree", "direct"}
    opening_angle : float
        Barnes-Hut :math:`\theta` (with ``force_accuracy``: the largest opening angle).
    force_accuracy : float, optional
        :math:`\alpha` of the relative opening criterion (Salmon & Warren 1994; SWIFT's
        ``epsilon_fmm``, GADGET's ``ErrTolForceAcc``): a node is used whole only where
        the octupole term its quadrupole expansion drops, :math:`G M b_{max}^3/d^5`, is
        below :math:`\alpha` times the target's acceleration at its last step (see
        :mod:`sphastro.core.gravity.walk`). The first evaluation, which has no last
        acceleration, is geometric alone. None: the geometric criterion alone.
    timestep_factor : float
        :math:`\Delta t \le C \sqrt{\epsilon_i / |\mathbf{a}_i|}` for the collisionless
        case (particles without a smoothing length).
    parallel : bool
    local_expansions : bool
        The far field of each cell of the tree through one local expansion that its
        particles share (cell-cell interactions, as in a fast multipole method; see
        :mod:`sphastro.core.gravity.walk`); False: the group walk alone. Not with a
        nonzero Plummer softening, which has no edge beyond which it is Newtonian.

    Dimensional values are Quantities; plain numbers only in a dimensionless scene.
    """

    name = "self_gravity"
    individual_steps = True
    reorderable = True
    per_particle = ("_acc", "_pot", "_eps")
    provides = ("potential", "gravity")
    fields = (POTENTIAL_FIELD,)
    PARAMETERS = (
        GRAVITATIONAL_CONSTANT,
        Parameter(
            "softening",
            "length",
            0.0,
            "softening length, or smoothing_length",
            minimum=0,
            special=("smoothing_length",),
            example="0.05 * u.R_jup",
        ),  # fmt: skip
        Parameter(
            "kernel", None, "plummer", "softening kernel: plummer or an SPH kernel", kind="string"
        ),  # fmt: skip
        Parameter(
            "method", None, "tree", "tree or direct", kind="choice", choices=("tree", "direct")
        ),  # fmt: skip
        Parameter(
            "opening_angle",
            None,
            0.5,
            "tree opening angle theta",
            minimum=0,
            strict=True,
            maximum=1.5,
        ),  # fmt: skip
        FORCE_ACCURACY,
        Parameter(
            "timestep_factor",
            None,
            0.25,
            "C of the collisionless time step",
            minimum=0,
            strict=True,
        ),  # fmt: skip
        Parameter(
            "max_softening", "length", None, "cap on softening at h", minimum=0, strict=True
        ),  # fmt: skip
        Parameter("parallel", None, True, "threaded loops", kind="bool"),
        LOCAL_EXPANSIONS,
    )

    def __init__(self, G=None, softening=0.0, *, kernel: str = "plummer",
                 method: str = "tree", opening_angle: float = 0.5, force_accuracy=None,
                 timestep_factor: float = 0.25, max_softening=None,
                 parallel: bool = True, local_expansions: bool = True):  # fmt: skip
        self._set_parameters(G=G, softening=softening, kernel=kernel, method=method,
                             opening_angle=opening_angle, force_accuracy=force_accuracy,
                             local_expansions=local_expansions,
                             timestep_factor=timestep_factor, max_softening=max_softening,
                             parallel=parallel)  # fmt: skip
        self.from_h = isinstance(softening, str)
        if self.from_h:
            self.requires = ("smoothing_length",)
            if kernel == "plummer":
                self.kernel = kernel = "cubic"
        if force_accuracy is not None and method == "direct":
            raise ValueError("self_gravity: force_accuracy: applies to method='tree' (direct "
                             "summation has no opening criterion)")  # fmt: skip
        if max_softening is not None and not self.from_h:
            raise ValueError(
                "self_gravity: max_softening: applies to softening='smoothing_length' only"
            )
        if kernel == "plummer":
            self.kid, self.kappa = soft.PLUMMER, 0.0
        else:
            self.kid = kernels.kernel_id(kernel)
            self.kappa = float(kernels.KERNEL_SUPPORT[self.kid])
            if not self.from_h and isinstance(softening, (int, float)) and softening == 0:
                raise ValueError(
                    "self_gravity: softening: kernel softening needs a positive length"
                )

    def bind(self, units) -> None:
        super().bind(units)
        if self.G is None:
            self.G = units.G

    def setup(self, particles, ctx: Context) -> None:
        if particles.dim != 3:
            raise ValueError("positions: self-gravity needs three dimensions")
        if ctx.box.periodic.any():
            raise ValueError("box: self-gravity is for isolated (non-periodic) systems")
        if self.kid != soft.PLUMMER and not self.from_h and not self.softening > 0:
            raise ValueError("self_gravity: softening: kernel softening needs a positive length")
        if self.from_h and particles.smoothing_length is None:
            raise ValueError("softening: 'smoothing_length' needs a hydrodynamics module to set h")
        n = particles.n
        self._acc = np.zeros((n, 3))
        self._pot = np.zeros(n)
        self._eps = np.full(n, 0.0 if self.from_h else float(self.softening))
        self._all = np.ones(n, dtype=np.bool_)
        self._no_last = np.zeros((0, 3))

    def compute(self, particles, derivs: Derivatives, ctx: Context) -> None:
        x, m = particles.positions, particles.masses
        eps = self.softening_lengths(particles)
        active = ctx.active  # individual time steps: those due now
        if self.method == "direct" or particles.n <= core.LEAF_SIZE:
            fn = core.direct_parallel if self.parallel else core.direct_serial
            if active is None:
                fn(x, m, eps, self.kid, self.kappa, *_TABLES, self.G, np.arange(particles.n),
                   self._acc, self._pot)  # fmt: skip
            else:
                targets = np.flatnonzero(active)
                acc, pot = np.empty((targets.size, 3)), np.empty(targets.size)
                fn(x, m, eps, self.kid, self.kappa, *_TABLES, self.G, targets, acc, pot)
                self._acc[targets] = acc
                self._pot[targets] = pot
        else:
            with ctx.timers("self_gravity/tree_build"):
                tree = core.build_tree(x, m, eps, core.LEAF_SIZE, self.parallel)
            if active is None:
                active = self._all
            with ctx.timers("self_gravity/tree_walk"):
                fn = core.walk_parallel if self.parallel else core.walk_serial
                alpha, last = 0.0, self._no_last
                if self.force_accuracy is not None:
                    # The targets' last accelerations, read by the walk before it writes
                    # the new ones (zero before the first evaluation: a group with one
                    # such target is walked geometrically).
                    alpha, last = self.force_accuracy, self._acc
                fn(x, m, eps, self.kid, self.kappa, *_TABLES, self.G, self.opening_angle,
                   *tree, self._acc, self._pot, active, alpha, last,
                   self.local_expansions)  # fmt: skip
        derivs.acceleration += self._acc

    def softening_lengths(self, particles) -> np.ndarray:
        """The softening length of each particle now (code units)."""
        if not self.from_h:
            return self._eps
        if self.max_softening is None:
            return particles.smoothing_length
        np.minimum(particles.smoothing_length, self.max_softening, out=self._eps)
        return self._eps

    def potential_energy(self, particles, ctx: Context) -> float:
        return float(0.5 * np.sum(particles.masses * self._pot))

    def timesteps(self, particles, derivs, ctx):
        """Per particle :math:`C \\sqrt{\\epsilon_i / |\\mathbf{a}_i|}` (collisionless
        particles); None with a smoothing length (the integrator's criterion on h)."""
        if particles.smoothing_length is not None:
            return None
        a = np.sqrt(np.sum(self._acc**2, axis=1))
        ok = (a > 0) & (self._eps > 0)
        dt = np.full(particles.n, np.inf)
        dt[ok] = self.timestep_factor * np.sqrt(self._eps[ok] / a[ok])
        return dt

    def timestep(self, particles, derivs, ctx) -> float:
        dt = self.timesteps(particles, derivs, ctx)
        return np.inf if dt is None or dt.size == 0 else float(dt.min())

    def state(self) -> dict:
        return {"acceleration": self._acc, "potential": self._pot, "softening": self._eps}

    def load_state(self, state: dict) -> None:
        self._acc[...] = state["acceleration"]
        self._pot[...] = state["potential"]
        self._eps[...] = state["softening"]

    def output_fields(self, particles) -> dict[str, np.ndarray]:
        return {"potential": self._pot}
