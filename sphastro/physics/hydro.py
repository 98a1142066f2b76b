r"""Hydrodynamics: SPH density, pressure forces, artificial viscosity and conductivity.

The equations are those of :mod:`sphastro.core.sph` (Monaghan 1992 symmetric form with
grad-h terms). The artificial-viscosity coefficient of each particle follows the switch of
Morris & Monaghan (1997):

.. math::

    \frac{d\alpha_i}{dt} = -\frac{\alpha_i - \alpha_\mathrm{min}}{\tau_i}
        + \max(-\nabla\cdot\mathbf{v}_i, 0)\,(\alpha_\mathrm{max} - \alpha_i),
    \qquad \tau_i = \frac{h_i}{\sigma c_i},

so viscosity is strong in shocks and decays to :math:`\alpha_\mathrm{min}` elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ..core import kernels
from ..core.neighbours import (
    choose_cell_size,
    coarse_cell_size,
    listed_within,
    neighbour_lists,
)
from ..core.neighbours.packed import WORD, pack_lists, row_lengths
from ..core.sph import (
    balsara_factor,
    density,
    forces,
    hydro_timestep,
    predict_smoothing_length,
    verlet_h_limit,
    viscosity_switch_rate,
)
from ..eos import Materials, eos_from
from ..fields import SWIFT_GAMMA, Field
from ..parameters import Parameter
from ..particles import check_distinct_positions
from .base import Context, Derivatives, PhysicsModule

SWITCHES = ("morris-monaghan", "none")
DENSITY_ESTIMATES = ("summation", "evolved")
CONDUCTIVITY_SIGNALS = ("auto", "pressure", "velocity")


@dataclass
class ArtificialViscosity:
    """Artificial viscosity and conductivity parameters.

    Parameters
    ----------
    alpha_max : float
        Viscosity coefficient in shocks (and the constant value when ``switch="none"``).
    alpha_min : float
        Floor the switch decays to away from shocks.
    beta : float
        Coefficient of the approach speed in the signal velocity
        :math:`v_{sig} = c_i + c_j - \\beta w_{ij}` (Monaghan 1997); 3 as in SWIFT.
    switch : str
        ``"morris-monaghan"`` (time-dependent alpha) or ``"none"`` (constant ``alpha_max``).
    decay : float
        :math:`\\sigma` in the decay time :math:`\\tau = h / (\\sigma c)` of the switch.
    conductivity : float
        :math:`\\alpha_u` of the artificial conductivity (Price 2008); 0 turns it off.
    conductivity_signal : {"auto", "pressure", "velocity"}
        Signal speed of the conductivity: ``"pressure"``,
        :math:`\\sqrt{|P_i - P_j|/\\bar\\rho_{ij}}` (Price 2008, for contact
        discontinuities), or ``"velocity"``, :math:`|\\mathbf{v}_{ij}\\cdot
        \\hat{\\mathbf{r}}_{ij}|` (Wadsley et al. 2008), which vanishes in a hydrostatic
        equilibrium held up against gravity. ``"auto"`` takes ``"velocity"`` when the
        scene has self-gravity or point masses, ``"pressure"`` otherwise.
    balsara : bool
        Scale the viscosity of each pair by the Balsara (1995) shear limiter
        :math:`(f_i + f_j)/2`, :math:`f = |\\nabla\\cdot\\mathbf{v}| /
        (|\\nabla\\cdot\\mathbf{v}| + |\\nabla\\times\\mathbf{v}| + 10^{-4} c/h)`
        (see :mod:`sphastro.core.sph`), as SWIFT's planetary scheme does: in a shear
        flow (a Kelvin-Helmholtz layer, a rotating disk) the viscosity then all but
        vanishes, in a shock it stays. Off by default (the stored runs were made
        without it); it has no effect in 1D, which has no curl.
    """

    alpha_max: float = 1.0
    alpha_min: float = 0.1
    beta: float = 3.0
    switch: str = "morris-monaghan"
    decay: float = 0.1
    conductivity: float = 1.0
    conductivity_signal: str = "auto"
    balsara: bool = False

    def __post_init__(self):
        for name in ("alpha_max", "alpha_min", "beta", "decay", "conductivity"):
            val = getattr(self, name)
            if not np.isfinite(val) or val < 0:
                raise ValueError(f"{name}: must be a finite number >= 0, got {val!r}")
        if self.alpha_min > self.alpha_max:
            raise ValueError(
                f"alpha_min: must not exceed alpha_max ({self.alpha_min} > {self.alpha_max})"
            )
        if self.conductivity_signal not in CONDUCTIVITY_SIGNALS:
            raise ValueError(
                f"conductivity_signal: unknown {self.conductivity_signal!r}; choose one of "
                f"{CONDUCTIVITY_SIGNALS}"
            )
        if self.switch not in SWITCHES:
            raise ValueError(f"switch: unknown {self.switch!r}; choose one of {SWITCHES}")
        if not isinstance(self.balsara, (bool, np.bool_)):
            raise TypeError(f"balsara: must be True or False, got {self.balsara!r}")
        self.balsara = bool(self.balsara)  # (a numpy bool would not go to JSON configs)


def _viscosity_from(value) -> ArtificialViscosity:
    """An :class:`ArtificialViscosity` from itself or a mapping of its parameters."""
    if isinstance(value, ArtificialViscosity):
        return value
    if isinstance(value, dict):
        try:
            return ArtificialViscosity(**value)
        except TypeError as exc:
            raise TypeError(f"hydro: viscosity: {exc}") from None
    raise TypeError(f"hydro: viscosity: expected ArtificialViscosity or a mapping, got {value!r}")


#: The default search margin of the neighbour lists over the kernel support,
#: :math:`R_i = \kappa h_i (1 + s)`. Measured on the default collision (2 x 10^4, 20 h,
#: ``sphastro collide``, both runs at once, one thread each on its own core, 2026-12-22):
#: 0.15 against 0.3 took 488 s against 525 s (density -34%, forces -19%, search +26% for
#: 855 builds against 486; the tree walk, the same code, 124 s in both), at the same
#: |dE/E| (2.20e-3), remnant (1.9704 M_J) and updates (2.84e7); its lists hold
#: (1.15/1.3)^3 = 0.69 of the entries. (0.1 was slower than 0.15 at 2 x 10^4, 554 s
#: against 544 s, with 1.3x the builds, 2026-12-21.) 0.15 waited until the thin margin
#: stopped changing results: a re-sorted run, whose lists are built at other times,
#: ended 3e-5 from the unsorted one, as the time-step limiter read the lists' margin and
#: the h solve could stop at its list's limit (both fixed; tests/test_resort.py).
SKIN = 0.15
#: The largest fraction of the particles whose lists are checked one by one when they fail
#: the Verlet bound (:meth:`Hydrodynamics._failures_checked`); past it the lists are
#: rebuilt. Swept on the default collision (``benchmarks/collision.py --check-fraction``,
#: 2 threads, 2026-12-25): 0.5 and 0.75 cut the builds from 585 to 444 and 343, but the
#: checks, made again at every step while the lists are kept, took back what the fewer
#: builds saved (search and checks 83 s and 88 s, against 80 s and 84 s at 0.25).
CHECK_FRACTION = 0.25
#: Room g above its predicted h that the list of a particle due now must cover for the
#: lists to be kept, :math:`h_\mathrm{limit} \ge h (1 + g)`, as its solve of h may move
#: it up. On the default collision (2 x 10^4, to 8 h) the solve moved h from its
#: prediction by 1.0% at the 99.99th percentile, 2.1% at most, more than 2% in 2 of 10^7
#: solves; one that needs more than its list covers widens it (a rebuild). Without the
#: room, the lists kept by the direct check (:data:`CHECK_FRACTION`) left particles just
#: under their limit, whose solves then set off 330 such rebuilds in 2790 steps.
GROWTH_ROOM = 0.02
#: Why the neighbour lists were built (:attr:`Hydrodynamics.list_causes`): the first
#: build; more than :data:`CHECK_FRACTION` of the particles failing the Verlet bound
#: (``bound``, or a non-finite h); a direct check that found a list missing a particle
#: (``check``); a solve of h that needed more than its list covers (``grow``); a re-sort
#: of the particles (``resort``).
LIST_CAUSES = ("first", "bound", "check", "grow", "resort")

#: Particles per cell, on average, of the first guess of h (:meth:`Hydrodynamics._initial_h`).
INITIAL_H_CELL = 16

#: SWIFT's per-particle material ids (``MaterialIDs``, its planetary numbering).
MATERIAL_FIELD = Field(
    "material_id",
    "MaterialIDs",
    "dimensionless",
    "Material IDs of the particles (SWIFT's planetary numbering)",
)


class Hydrodynamics(PhysicsModule):
    """SPH hydrodynamics (the Euler equations with artificial dissipation).

    Parameters
    ----------
    eos : IdealGas, Polytrope, Tillotson, Tabulated, Materials or float
        Equation of state (a number: the adiabatic index of an ideal gas). A
        :class:`~sphastro.eos.Materials` mixture picks each particle's EOS by its
        ``fields["material_id"]`` (SWIFT's ids, written to snapshots as
        ``MaterialIDs``).
    kernel : str
        Kernel name (see :data:`sphastro.core.kernels.KERNEL_IDS`).
    eta : float, optional
        :math:`h = \\eta (m/\\rho)^{1/d}`; defaults to the kernel's value for the
        dimension, :data:`sphastro.core.kernels.DEFAULT_ETA`.
    viscosity : ArtificialViscosity, optional
    courant : float
        Courant factor: :math:`\\Delta t \\le C h_i / \\max_j v_{sig,ij}`. With
        :math:`v_{sig} \\approx 2c` in gas at rest, the default 0.5 gives
        :math:`\\Delta t \\approx 0.25 h/c`, between SWIFT's (0.21) and Phantom's (0.3)
        defaults. On Sod (N = 1000) 0.4 -> 0.5 changes L1 by 0.25% and ``|dE/E|`` from
        3.2e-7 to 4.1e-7; 0.6 raises ``|dE/E|`` on Toro's test 2 to 9e-5.
    energy_factor : float
        :math:`\\Delta t \\le C_u u_i / |du_i/dt|` where u decreases, so u stays positive
        (not applied with a barotropic EOS, whose pressure ignores u).
    h_tolerance : float
        Relative tolerance of the Newton-Raphson solve for h.
    skin : float
        Fractional margin of the neighbour search radius over the kernel support
        (:data:`SKIN`): the lists hold about :math:`(1 + s)^d` times the neighbours
        inside the kernel, and are rebuilt when the particles have used up the margin.
    h_max : Quantity, optional
        Largest smoothing length (a length), as SWIFT's ``SPH:h_max``. A particle
        whose :math:`h = \\eta (m/\\rho)^{1/d}` would exceed it keeps
        :math:`h = h_\\max`: its density is the kernel sum at that h and its grad-h
        term :math:`\\Omega = 1` (h is then a constant, and the forces stay those of a
        Lagrangian, so energy is still conserved). Meant for sparse debris, whose h
        otherwise grows without bound: one particle with h of 19 planet radii lists
        every particle of a remnant as its neighbour. ``None``: no limit.
    density_estimate : {"summation", "evolved"}
        ``"summation"``: the density is the kernel sum (standard SPH, the default).
        ``"evolved"``: the density is evolved with the continuity equation, with the
        pressure force and P dV work of Colagrossi & Landrini (2003) for every pair,
        which keeps the jump between two materials sharp (as SWIFT's REMIX evolves its
        density, Sandnes et al. 2025), but is not tied to the particles' spacing (a
        shock leaves it a few percent off; the docs' "Planetary matter" page measures
        both; see :mod:`sphastro.core.sph`). The conductivity then acts only within a
        material. The evolved density starts from the particles' ``fields["density"]``
        where the scene gives one (e.g. a planet profile's density of each particle's
        own material), else
        :math:`m_i \\sum_j W_{ij}` at the start. h then follows the number density,
        :math:`\\sum_j W_{ij}(h_i) = (\\eta/h_i)^d`, as in SWIFT.
    parallel : bool
        Use the threaded loops.
    """

    name = "hydro"
    individual_steps = True
    reorderable = True
    per_particle = ("_rho_sum", "_shear")
    provides = ("density", "smoothing_length", "neighbour_lists", "kernel")
    fields = (
        Field(
            "density", "Densities", "density", "Co-moving mass densities of the particles", -3.0
        ),  # fmt: skip
        Field(
            "pressure",
            "Pressures",
            "pressure",
            "Co-moving pressures of the particles",
            -3.0 * SWIFT_GAMMA,
        ),  # fmt: skip
        Field(
            "sound_speed",
            "SoundSpeeds",
            "velocity",
            "Sound speeds of the particles",
            -1.5 * (SWIFT_GAMMA - 1.0),
        ),  # fmt: skip
        Field(
            "alpha",
            "ViscosityParameters",
            "dimensionless",
            "Artificial viscosity coefficients alpha",
        ),  # fmt: skip
        Field(
            "v_sig",
            "SignalVelocities",
            "velocity",
            "Maximal signal velocities",
            -1.5 * (SWIFT_GAMMA - 1.0),
        ),  # fmt: skip
        MATERIAL_FIELD,
    )
    #: The fields written to snapshots by default (v_sig on request; material_id is
    #: written whenever the particles have it).
    output_names = ("density", "pressure", "sound_speed", "alpha", "material_id")
    PARAMETERS = (
        Parameter(
            "eos",
            None,
            None,
            "equation of state (a number: ideal-gas gamma)",
            kind="object",
            convert=eos_from,
        ),  # fmt: skip
        Parameter(
            "kernel", None, "cubic", "SPH kernel", kind="choice", choices=tuple(kernels.KERNEL_IDS)
        ),  # fmt: skip
        Parameter(
            "eta",
            None,
            None,
            "h = eta (m/rho)^(1/d) (default: the kernel's)",
            minimum=0,
            strict=True,
        ),  # fmt: skip
        Parameter(
            "viscosity",
            None,
            None,
            "artificial viscosity and conductivity",
            kind="object",
            convert=_viscosity_from,
        ),  # fmt: skip
        Parameter("courant", None, 0.5, "Courant factor", minimum=0, strict=True, maximum=1),
        Parameter(
            "energy_factor",
            None,
            0.3,
            "limit on the relative change of u per step",
            minimum=0,
            strict=True,
            maximum=1,
        ),  # fmt: skip
        Parameter(
            "h_tolerance",
            None,
            1e-6,
            "relative tolerance of the h solve",
            minimum=0,
            strict=True,
            maximum=0.1,
        ),  # fmt: skip
        Parameter(
            "skin", None, SKIN, "neighbour search margin over the kernel support", minimum=0
        ),  # fmt: skip
        Parameter(
            "h_max",
            "length",
            None,
            "largest smoothing length (SWIFT's SPH:h_max)",
            minimum=0,
            strict=True,
        ),  # fmt: skip
        Parameter(
            "density_estimate",
            None,
            "summation",
            "density: the kernel sum, or evolved by the continuity equation",
            kind="choice",
            choices=DENSITY_ESTIMATES,
        ),  # fmt: skip
        Parameter("parallel", None, True, "threaded loops", kind="bool"),
    )

    def __init__(
        self,
        eos=None,
        kernel: str = "cubic",
        eta: float | None = None,
        viscosity: ArtificialViscosity | None = None,
        courant: float = 0.5,
        energy_factor: float = 0.3,
        h_tolerance: float = 1e-6,
        skin: float = SKIN,
        h_max=None,
        density_estimate: str = "summation",
        parallel: bool = True,
    ):
        self._set_parameters(eos=eos, kernel=kernel, eta=eta, viscosity=viscosity,
                             courant=courant, energy_factor=energy_factor,
                             h_tolerance=h_tolerance, skin=skin, h_max=h_max,
                             parallel=parallel,
                             density_estimate=density_estimate)  # fmt: skip
        if self.eos is None:
            raise TypeError("hydro: eos: required (e.g. IdealGas(5/3), or 1.4 for gamma)")
        self.viscosity = self.viscosity or ArtificialViscosity()
        self.kid = kernels.kernel_id(kernel)
        self.kappa = float(kernels.KERNEL_SUPPORT[self.kid])
        self._dim = 3
        self.evolves = ("internal_energy",)
        if self.viscosity.switch != "none":
            self.evolves = ("internal_energy", "alpha")
        self.evolved_density = self.density_estimate == "evolved"
        if self.evolved_density:
            self.evolves = (*self.evolves, "density")
        self._start = np.zeros(1, dtype=np.int64)

    def bind(self, units) -> None:
        """Convert the parameters, and a tabulated EOS, to the code units of ``units``
        (:meth:`Tabulated.bind <sphastro.eos.Tabulated.bind>`: a table rebuilt from its
        config, as a scene file or a checkpoint gives it, is in SI until then)."""
        super().bind(units)
        bind = getattr(self.eos, "bind", None)
        if bind is not None:
            bind(units)

    def config(self) -> dict:
        cfg = super().config()
        cfg["eos"] = self.eos.config()
        cfg["viscosity"] = asdict(self.viscosity)
        return cfg

    # -- set-up -----------------------------------------------------------------------
    def eta_for(self, dim: int) -> float:
        """eta in h = eta (m/rho)^(1/d) in ``dim`` dimensions (the kernel's default if unset)."""
        if self._eta is None:
            return kernels.DEFAULT_ETA[self.kernel][dim - 1]
        return self._eta

    @property
    def eta(self) -> float:
        """eta for the particles this module was set up with (3D before set-up)."""
        return self.eta_for(self._dim)

    @eta.setter
    def eta(self, value) -> None:
        self._eta = value

    def setup(self, particles, ctx: Context) -> None:
        n, dim = particles.n, particles.dim
        self._dim = dim
        if n < 2:
            raise ValueError("particles: hydrodynamics needs at least two particles")
        check_distinct_positions(particles)
        self.norm = float(kernels.KERNEL_NORM[self.kid, dim - 1])
        self._check_enough_particles(particles)
        f = particles.fields
        self._check_materials(particles)
        # An evolved density starts from the scene's where it gives a usable one; the
        # flag marks the start as still to do (it is checkpointed).
        given = f.get("density")
        self._density_from_sum = not (
            given is not None and np.shape(given) == (n,) and np.all(np.isfinite(given))
            and np.all(np.asarray(given) > 0)
        )  # fmt: skip
        # The number density and the unit masses it sums: only an evolved density's (the
        # summation's own sum is the density field).
        n_sum = n if self.evolved_density else 0
        self._rho_sum = np.zeros(n_sum)
        self._ones = np.ones(n_sum)
        self._no_ids = np.zeros(0, dtype=np.int64)  # one material (no array per particle)
        # The evolved density's floor, m_i sigma W(0) / h_i^d, without its h.
        self._w0 = self.norm * float(kernels.kernel_shape(0.0, self.kid, dim)[0])
        for name in ("density", "pressure", "sound_speed", "omega", "div_v", "v_sig"):
            f.setdefault(name, np.zeros(n))
        # The Balsara factors (none in 1D, which has no curl; empty: not limited).
        self._shear = np.ones(n if self.viscosity.balsara and dim > 1 else 0)
        if self._shear.size:
            f.setdefault("curl_v", np.zeros(n))
        if "alpha" not in f:
            start = (
                self.viscosity.alpha_max
                if self.viscosity.switch == "none"
                else self.viscosity.alpha_min
            )
            f["alpha"] = np.full(n, start)
        if particles.smoothing_length is None:
            particles.smoothing_length = self._initial_h(particles, ctx)
        signal = self.viscosity.conductivity_signal
        if signal == "auto":
            gravity = any("gravity" in mod.provides for mod in ctx.modules)
            signal = "velocity" if gravity else "pressure"
        self._cond_velocity = signal == "velocity"
        self._h_time = ctx.time
        self._lists = None
        self._x_build = None
        self._r_build = None
        #: Neighbour-list builds so far (checkpointed): the simulation re-sorts the
        #: particles after a number of them (:data:`sphastro.simulation.RESORT_BUILDS`).
        self.list_builds = 0
        #: Those builds by cause (:data:`LIST_CAUSES`; checkpointed).
        self.list_causes = dict.fromkeys(LIST_CAUSES, 0)
        #: Evaluations whose lists were kept because the particles failing the bound
        #: passed the direct check (:meth:`_failures_checked`; checkpointed).
        self.lists_kept_by_checks = 0
        self._refusal = "bound"

    def _check_materials(self, particles) -> None:
        """The particles' material ids (``fields["material_id"]``), stored as int64,
        must all be the EOS's: any of a :class:`~sphastro.eos.Materials` mixture's, or
        the one material of a single EOS (a mixture requires them)."""
        f = particles.fields
        ids = f.get("material_id")
        if isinstance(self.eos, Materials):
            f["material_id"] = np.ascontiguousarray(self.eos.check_ids(ids))
        elif ids is not None and hasattr(self.eos, "material_id"):
            ids = np.asarray(ids)
            wrong = np.unique(ids[ids != self.eos.material_id]).tolist()
            if wrong:
                raise ValueError(
                    f"particles.fields['material_id']: ids {wrong} are not the material of "
                    f"{self.eos!r}; use eos=Materials([...]) for several materials"
                )

    def compile_step(self, particles, ctx: Context) -> None:
        """Compile the per-step helpers on empty slices of the real arrays (same types)."""
        x = particles.positions
        empty = particles.smoothing_length[:0]
        predict_smoothing_length(empty.copy(), empty, 0.0, particles.dim)
        lo, size = ctx.box.search_box(x)
        verlet_h_limit(x[:2], x[:2], particles.smoothing_length[:2], self.kappa, lo, size,
                       ctx.box.periodic, 1.0, np.empty(2), self.parallel)  # fmt: skip
        # The direct check of a list (run only when the bound fails, mid-run).
        radius = self.kappa * particles.smoothing_length[:2]
        lists = neighbour_lists(x[:2], radius, lo, size, ctx.box.periodic, parallel=self.parallel)
        listed_within(x[:2], np.zeros(1, dtype=np.int64), radius[:1], *lists, lo, size,
                      ctx.box.periodic, parallel=self.parallel)  # fmt: skip

    def expected_neighbours(self, dim: int) -> float:
        r"""Particles inside a kernel support at uniform density: the volume of a
        ``dim``-ball of radius :math:`\kappa\eta` (in units of the spacing)."""
        r = self.kappa * self.eta_for(dim)
        return {1: 2.0 * r, 2: np.pi * r**2, 3: 4.0 / 3.0 * np.pi * r**3}[dim]

    def _check_enough_particles(self, particles) -> None:
        r"""Refuse too few particles for the density condition
        :math:`\sum_j m_j W(r_{ij}, h_i) = m_i (\eta/h_i)^d` to have a solution: the sum
        is at most :math:`\sigma W(0) \sum_j m_j / h^d` (every particle at the centre of
        the kernel), so there is none when :math:`\sigma W(0) \sum_j m_j \le m_i
        \eta^d`, and h would grow without end (unless capped by ``h_max``)."""
        if self.h_max is not None:  # h grows to the cap and stops
            return
        dim = particles.dim
        eta_d = self.eta_for(dim) ** dim
        reach = self.norm * kernels.kernel_shape(0.0, self.kid, dim)[0]
        m = particles.masses
        if reach * m.sum() <= m.max() * eta_d:
            least = math.floor(eta_d / reach * m.max() / m.mean()) + 1
            raise ValueError(
                f"particles: {particles.n} are too few for SPH in {dim}D: no smoothing "
                f"length meets the density condition with them all inside the kernel (a "
                f"kernel holds about {self.expected_neighbours(dim):.0f} at eta = "
                f"{self.eta_for(dim):g}); use at least {least}, or cap h with h_max"
            )

    def _initial_h(self, particles, ctx) -> np.ndarray:
        """A first guess of h from the local number density: the particles are binned in
        cells of about :data:`INITIAL_H_CELL` particles on average (from the mean spacing
        of the bounding box), and each gets :math:`\\eta (V_c / N_c)^{1/d}` of its cell
        c (in an open box; in a periodic one, and below 32 particles, the mean spacing
        alone). In a centrally concentrated body the mean spacing alone is far too large at
        the centre: on an 8 x 10^4-particle polytrope the first lists held 346 neighbours
        a particle where 140 were needed (5.7 kB a particle at the peak of that build).

        An axis along which the particles do not spread (all on a line or a plane) counts
        as the largest extent over N, which gives N particles on a line of length L the
        spacing L/N; the volume is formed in logarithms, which neither underflow nor
        overflow."""
        x = particles.positions
        n, dim = particles.n, particles.dim
        extent = np.ptp(x, axis=0)
        extent = np.where(ctx.box.periodic, ctx.box.size, extent)
        extent = np.maximum(extent, extent.max() / n)
        spacing = float(np.exp((np.sum(np.log(extent)) - np.log(n)) / dim))
        cells = np.maximum(np.floor(extent / (spacing * INITIAL_H_CELL ** (1 / dim))), 1)
        if (ctx.box.periodic.any() or n < 2 * INITIAL_H_CELL or not np.all(np.isfinite(cells))
                or cells.prod() > 4 * n):  # fmt: skip
            # A periodic box is filled (its gas near uniform, which a uniform guess keeps
            # exactly so); too few particles for cells: the mean spacing alone.
            return np.full(n, self.eta * spacing)
        side = extent / cells
        ijk = np.clip(((x - x.min(axis=0)) / side).astype(np.int64), 0, cells.astype(np.int64) - 1)
        _, inverse, counts = np.unique(ijk, axis=0, return_inverse=True, return_counts=True)
        volume = float(np.exp(np.sum(np.log(side))))
        return self.eta * (volume / counts[inverse.ravel()]) ** (1.0 / dim)

    # -- evaluation -------------------------------------------------------------------
    def compute(self, particles, derivs: Derivatives, ctx: Context) -> None:
        f = particles.fields
        x, v, m, u = (
            particles.positions,
            particles.velocities,
            particles.masses,
            particles.internal_energy,
        )
        h = particles.smoothing_length
        dim = particles.dim
        active = ctx.active  # individual time steps: those due now
        h_before = None if active is None else h.copy()
        # Predict h from the continuity equation for a close first Newton-Raphson guess.
        dt = ctx.time - self._h_time
        if dt > 0:
            predict_smoothing_length(h, f["div_v"], dt, dim)
        self._h_time = ctx.time
        h_cap = np.inf if self.h_max is None else self.h_max
        np.minimum(h, h_cap, out=h)
        evolved = self.evolved_density
        # An evolved density takes h from the number density, sum_j W_ij = (eta/h)^d
        # (as SWIFT does): a lattice of one spacing then has one h on both sides of a
        # contact of particles of unequal mass, where the mass sum would vary it.
        rho_sum = self._rho_sum if evolved else f["density"]
        m_sum = self._ones if evolved else m
        if active is None:
            active = np.ones(particles.n, dtype=np.bool_)
        elif not evolved:
            # The others keep the predicted h and drift their density with it,
            # rho h^d = const (as GADGET-2 drifts them), for the forces on the particles
            # due now; their Omega and div v stay those of their last solve.
            idle = ~active
            f["density"][idle] *= (h_before[idle] / h[idle]) ** dim
        status = np.zeros(particles.n, dtype=np.int64)
        start, index, h_limit = self._neighbours(x, h, ctx, rebuild=False)
        solve = active
        h_guess = h.copy()
        for _attempt in range(20):
            with ctx.timers("hydro/density"):
                density(
                    x, v, m_sum, h, start, index, ctx.box.size, ctx.box.periodic, self.kid,
                    self.norm, self.kappa, self.eta, self.h_tolerance, 50, h_limit, h_cap,
                    rho_sum, f["omega"], f["div_v"], self._curl(f), status, solve,
                    parallel=self.parallel,
                )  # fmt: skip
            grow = status == 1
            if not grow.any():
                break
            # Some particles need more neighbours than the list holds: widen and rebuild,
            # and solve again for those alone, from the same first guess. The others'
            # solves stand (their lists were complete up to their limits). Then the
            # result does not depend on whether the lists covered a root at the first
            # try: where they did not, the same Newton-Raphson iterations run with a
            # larger limit. (Solving again from where the first try stopped moved h
            # within the tolerance, and so did solving the others again from their
            # converged h: the collapse of tests/test_resort.py ended 3.6e-9 apart with
            # skins 0.3 and 0.15.) The old lists go first: held here while the new ones
            # were built, they would be two sets of lists at the build's peak.
            del start, index
            start, index, h_limit = self._neighbours(x, h, ctx, rebuild=True, grow=grow)
            solve = grow
            h[grow] = h_guess[grow]
        else:
            raise RuntimeError(
                "hydro: the smoothing length did not converge for "
                f"{int(grow.sum())} particle(s) after widening the search 20 times"
            )
        if np.any(status == 2):
            raise RuntimeError(
                f"hydro: Newton-Raphson for h did not converge for {int((status == 2).sum())} "
                "particle(s)"
            )
        self._start = start
        if evolved:
            self._prepare_evolved_density(particles)
        self.eos.update(f["density"], u, f["pressure"], f["sound_speed"], f.get("material_id"))
        visc = self.viscosity
        if self._shear.size:
            if self._shear.size != particles.n:
                self._shear = np.ones(particles.n)
            # Every particle's, from its last div v and curl v (those of the idle ones
            # stay from their last solve, as their alpha's source does).
            balsara_factor(f["div_v"], f["curl_v"], f["sound_speed"], h, self._shear)
        if "alpha" in derivs.rates:
            # Clipping alpha to [alpha_min, alpha_max] (which the switch keeps analytically)
            # guards against overshoot of the explicit kick.
            viscosity_switch_rate(
                f["alpha"], f["div_v"], h, f["sound_speed"], visc.alpha_min,
                visc.alpha_max, visc.decay, derivs.rates["alpha"],
            )  # fmt: skip
        with ctx.timers("hydro/forces"):
            forces(
                x, v, m, u, h, f["density"], f["omega"], f["pressure"], f["sound_speed"],
                f["alpha"], start, index, ctx.box.size, ctx.box.periodic, self.kid, self.norm,
                self.kappa, visc.beta, visc.conductivity, self._cond_velocity,
                derivs.acceleration,
                derivs.rates["internal_energy"], f["v_sig"], active, evolved,
                derivs.rates["density"] if evolved else f["v_sig"][:0],
                self._conduction_ids(particles), self._shear, parallel=self.parallel,
            )  # fmt: skip

    def _curl(self, f) -> np.ndarray:
        """Where the density loop stores |curl v| (empty: not wanted)."""
        return f["curl_v"] if self._shear.size else self._shear

    def _conduction_ids(self, particles) -> np.ndarray:
        """The material of each particle for the conductivity, which acts only within
        one: the ids with an evolved density, else an empty array, one material for all
        (summation keeps standard SPH's conductivity across contacts, as the stored runs
        measured it)."""
        ids = particles.fields.get("material_id")
        if self.evolved_density and ids is not None:
            return ids
        return self._no_ids

    def _prepare_evolved_density(self, particles) -> None:
        r"""The evolved density's start where the scene gave none,
        :math:`\rho_i = m_i \sum_j W_{ij}` (the number density times the particle's
        own mass, sharp at a contact of particles of unequal mass), and its floor, the
        particle's own kernel contribution :math:`m_i \sigma W(0)/h_i^d` (the
        continuity equation can drive an isolated, expanding particle's density to
        zero; SWIFT's REMIX floors it there too)."""
        rho = particles.fields["density"]
        if self._density_from_sum:
            rho[:] = particles.masses * self._rho_sum
            self._density_from_sum = False
        floor = self._w0 * particles.masses / particles.smoothing_length**particles.dim
        np.maximum(rho, floor, out=rho)

    @property
    def neighbour_count(self) -> np.ndarray:
        """Number of neighbours (self included) of each particle in the last list."""
        if self._lists is None:
            return np.diff(self._start)
        return row_lengths(*self._lists)

    @property
    def neighbour_lists(self) -> tuple[np.ndarray, np.ndarray]:
        """Packed CSR lists ``(start, words)`` of the last evaluation (read-only use):
        every pair closer than :math:`\\kappa \\max(h_i, h_j)` at the current positions is
        listed. Row ``i`` holds 16-bit offsets from ``i``, read with
        :func:`~sphastro.core.neighbours.next_neighbour`;
        :func:`~sphastro.core.neighbours.unpack_lists` gives plain 32-bit rows."""
        return self._lists

    def _neighbours(self, x, h, ctx: Context, *, rebuild: bool, grow=None):
        """Neighbour lists valid for the current positions, and the largest h they cover.

        Lists are built with search radius :math:`R_i = \\kappa h_i (1 + s)` and reused
        while every particle satisfies :math:`\\kappa h_i \\le R_i - s_i`, with
        :math:`s_i` the local spread of the displacements since the build:
        then no pair closer than :math:`\\kappa \\max(h_i, h_j)` can be missing (a Verlet
        list; see :func:`sphastro.core.sph.verlet_h_limit`).

        The few particles that fail this bound have their lists checked directly
        (:meth:`_failures_checked`).
        """
        cause = "first" if self._lists is None else "grow" if grow is not None else "resort"
        if self._lists is not None and not rebuild:
            h_limit = self._h_limit
            lo, size = ctx.box.search_box(x)
            with ctx.timers("hydro/verlet_test"):
                verlet_h_limit(x, self._x_build, self._r_build, self.kappa, lo, size,
                               ctx.box.periodic, self._cell_build, h_limit, self.parallel,
                               self._coarse_build)  # fmt: skip
                # The particles due now solve for h again: they need some room above it
                # (GROWTH_ROOM); the others keep theirs.
                due = ctx.active
                need = h * (1.0 + GROWTH_ROOM)
                if due is not None:
                    need = np.where(due, need, h)
                keep = bool(np.all(need <= h_limit))
                if not keep:
                    keep = self._failures_checked(x, need, h_limit, lo, size, ctx)
                    self.lists_kept_by_checks += keep
                    cause = self._refusal
            if keep:
                return (*self._lists, h_limit)
        radius = self.kappa * h * (1.0 + self.skin)
        lo, size = ctx.box.search_box(x)
        if grow is not None and self._r_build is not None:
            wide = np.maximum(1.5 * self._r_build, radius)
            periodic = ctx.box.periodic
            if periodic.any():
                # The widening stops at half the narrowest periodic side, the most the
                # search allows (a radius that itself needs more is still refused there).
                wide = np.maximum(np.minimum(wide, 0.5 * float(size[periodic].min())), radius)
            radius = np.where(grow, wide, radius)
        with ctx.timers("hydro/neighbour_search"):
            # The last lists' lengths, scaled by the change of the search volume, are a
            # close guess of the new ones: the build then takes one pass over the pairs
            # instead of two. Unscaled, the lists of a first guess of h twice too large
            # (a lattice's) gave every row room for 440 neighbours where 140 were found:
            # 3.5 KB per particle at the peak of the second build.
            room = None
            if self._lists is not None:
                room = np.diff(self._lists[0]).astype(np.int32)
                if self._r_build is not None and self._r_build.size == room.size:
                    scale = (radius / self._r_build) ** x.shape[1]
                    room = np.ceil(room * scale).astype(np.int32)
                self._lists = None  # (free before the new ones are built)
            # Likewise the last build's positions, radii and limits (40 bytes a particle
            # at the build's peak), all set again below.
            self._x_build = self._r_build = self._h_limit = None
            self._lists = neighbour_lists(x, radius, lo, size, ctx.box.periodic,
                                          parallel=self.parallel, room=room)  # fmt: skip
            self.list_builds += 1
            self.list_causes[cause] += 1
        self._x_build = x.copy()
        self._r_build = radius
        self._cell_build = choose_cell_size(radius, size)[0]
        # Fixed until the next build, like the radii: not recomputed per step.
        self._coarse_build = coarse_cell_size(radius, self._cell_build)
        self._h_limit = radius / self.kappa
        return (*self._lists, self._h_limit)

    def _failures_checked(self, x, need, h_limit, lo, size, ctx: Context) -> bool:
        r"""Whether the lists stand although some particles f fail the bound
        :math:`h_{\mathrm{need}, f} \le h_{\mathrm{limit}, f}` of
        :func:`~sphastro.core.sph.verlet_h_limit`, where :math:`h_\mathrm{need} = h (1 +
        g)` for a particle due now (room :math:`g` = :data:`GROWTH_ROOM` for its solve of
        h) and :math:`h` for the others (whose h stays as predicted).

        The bound is loose (it takes the box of the displacements of all particles in the
        cells around f, some 2.5 times the largest relative displacement of those actually
        within :math:`R_f`, measured on the default collision). So, when at most
        :data:`CHECK_FRACTION` of the particles fail it, their lists are checked
        directly (:func:`~sphastro.core.neighbours.listed_within`): a list that holds
        every particle now within :math:`\kappa h_{\mathrm{need}, f}` has
        :math:`h_{\mathrm{limit}, f} = h_{\mathrm{need}, f}`. This is the condition the
        bound stands in for (every pair of f closer than :math:`\kappa h_f` listed),
        checked, not bounded; so the lists stay complete for every pair, as with the bound
        alone.
        """
        failed = np.flatnonzero(~(need <= h_limit))  # (a NaN h counts as failed)
        self._refusal = "bound"  # (why the lists are rebuilt, if they are: list_causes)
        if failed.size > CHECK_FRACTION * need.size or not np.all(np.isfinite(need[failed])):
            return False
        self._refusal = "check"
        reach = self.kappa * need[failed]
        listed = listed_within(x, failed, reach, *self._lists, lo, size, ctx.box.periodic,
                               parallel=self.parallel)  # fmt: skip
        h_limit[failed[listed]] = need[failed[listed]]
        return bool(listed.all())

    def reorder(self, order, particles, ctx: Context) -> None:
        """Follow a re-sort of the particles (:meth:`PhysicsModule.reorder
        <sphastro.physics.base.PhysicsModule.reorder>`): permute the per-particle arrays
        and build the neighbour lists again in the new order, with room for each row
        from its last length. Permuting the old lists instead would hold two sets at
        once (the old rows and the renumbered ones), above the peak of a build; a build
        frees the old lists first. The new lists are as valid as any (every pair closer
        than :math:`\\kappa h_i (1 + s)` at the current positions), and a re-sort
        comes only every :data:`~sphastro.simulation.RESORT_BUILDS` builds.
        """
        super().reorder(order, particles, ctx)
        if self._lists is None:
            return
        lengths = np.diff(self._lists[0])[order]
        self._r_build = self._r_build[order]
        self._lists = None  # (free before the new ones are built)
        self._lists = (np.concatenate(([0], np.cumsum(lengths))), None)  # room for the rows
        start, _, _ = self._neighbours(particles.positions, particles.smoothing_length, ctx,
                                       rebuild=True)  # fmt: skip
        self._start = start

    def timesteps(self, particles, derivs: Derivatives, ctx: Context) -> np.ndarray:
        """Per-particle limits for individual time steps: :math:`C h_i / v_{sig,i}` and
        :math:`C_u u_i / |du_i/dt|` where u falls *or rises* (:meth:`timestep_limits`,
        element-wise minimum).

        With one global step, only a falling u needs the second limit (to stay
        positive): a particle heated fast sits next to hot gas whose own limits already
        set the step. With individual steps it takes its own, and its kick
        :math:`\\frac{\\Delta t}{2}(\\dot u^0 + \\dot u^1)` must resolve its heating:
        without the limit on a rising u, Sedov's blast gains 2.6% of its energy in the
        first four steps when steps may differ by only a factor of 2 (16^3, against
        -0.14% with one global step).
        """
        limits = self.timestep_limits(particles, derivs, ctx)
        dt = limits["hydro/courant"]
        if "hydro/energy" in limits:
            np.minimum(dt, limits["hydro/energy"], out=dt)
        return dt

    def timestep_limits(self, particles, derivs: Derivatives, ctx: Context) -> dict:
        """The two criteria of :meth:`timesteps`: ``hydro/courant``,
        :math:`C h_i / v_{sig,i}`, and ``hydro/energy``, :math:`C_u u_i / |du_i/dt|`
        (inf where u does not change; absent with a barotropic EOS, whose pressure
        ignores u)."""
        # In place, with few temporaries (this runs beside the run's largest arrays).
        courant = np.multiply(self.courant, particles.smoothing_length)
        courant /= particles.fields["v_sig"]
        if getattr(self.eos, "barotropic", False):
            return {"hydro/courant": courant}
        du = np.abs(derivs.rates["internal_energy"])
        changing = du > 0.0
        energy = np.multiply(self.energy_factor, particles.internal_energy)
        np.divide(energy, du, out=energy, where=changing)
        del du
        energy[~changing] = np.inf
        return {"hydro/courant": courant, "hydro/energy": energy}

    def timestep(self, particles, derivs: Derivatives, ctx: Context) -> float:
        # A barotropic EOS ignores u, so its changes set no limit.
        factor = 0.0 if getattr(self.eos, "barotropic", False) else self.energy_factor
        du = derivs.rates["internal_energy"]
        return hydro_timestep(
            particles.smoothing_length, particles.fields["v_sig"], particles.internal_energy,
            du if factor else np.zeros_like(du), self.courant, factor,
        )  # fmt: skip

    def parameters(self) -> dict:
        return {
            **self.config(),
            # What "auto" resolved to at set-up (the configured value before it).
            "conductivity_signal_used": (
                self.viscosity.conductivity_signal
                if not hasattr(self, "_cond_velocity")
                else ("velocity" if self._cond_velocity else "pressure")
            ),
        }

    _STATE = ("_x_build", "_r_build", "_cell_build", "_coarse_build", "_h_limit", "_h_time")

    def state(self) -> dict:
        if self._lists is None:
            return {"_h_time": self._h_time, "_density_from_sum": self._density_from_sum,
                    **self._list_counts()}  # fmt: skip
        out = {k: getattr(self, k) for k in self._STATE}
        out["lists_start"], out["lists_index"] = self._lists
        out["_start"] = self._start
        out["_density_from_sum"] = self._density_from_sum
        out.update(self._list_counts())
        return out

    def _list_counts(self) -> dict:
        """The counts of builds and kept lists, as :meth:`state` holds them."""
        return {"list_builds": self.list_builds, "list_causes": dict(self.list_causes),
                "lists_kept_by_checks": self.lists_kept_by_checks}  # fmt: skip

    def list_statistics(self) -> dict:
        """How the neighbour lists fared so far, for the run's metadata: ``builds`` (all
        of them), ``builds_<cause>`` for each of :data:`LIST_CAUSES`, and
        ``kept_by_checks`` (evaluations whose lists the direct check kept)."""
        return {"builds": self.list_builds,
                **{f"builds_{k}": int(v) for k, v in self.list_causes.items()},
                "kept_by_checks": self.lists_kept_by_checks}  # fmt: skip

    def load_state(self, state: dict) -> None:
        self._h_time = float(state["_h_time"])
        self._density_from_sum = bool(state.get("_density_from_sum", False))
        self.list_builds = int(state.get("list_builds", 0))  # (0 in older checkpoints)
        causes = state.get("list_causes", {})  # (none in older checkpoints)
        self.list_causes = {k: int(causes.get(k, 0)) for k in LIST_CAUSES}
        self.lists_kept_by_checks = int(state.get("lists_kept_by_checks", 0))
        if "lists_start" not in state:
            return
        for k in self._STATE:
            setattr(self, k, state[k])
        start, index = state["lists_start"], state["lists_index"]
        if index.dtype != WORD:
            # A checkpoint of 32-bit lists (before 2026-12-24): the same rows, packed.
            start, index = pack_lists(start, index)
        self._lists = (start, index)
        self._start = start

    def output_fields(self, particles) -> dict[str, np.ndarray]:
        f = particles.fields
        out = {
            "density": f["density"],
            "pressure": f["pressure"],
            "sound_speed": f["sound_speed"],
            "alpha": f["alpha"],
        }
        if "material_id" in f:
            out["material_id"] = f["material_id"]
        return out
