r"""The Navier-Stokes terms: physical viscosity and heat conduction.

The seed lecture writes the momentum and energy equations with the total stress tensor
:math:`\sigma^{\alpha\beta} = -P\delta^{\alpha\beta} + \sigma'^{\alpha\beta}` and a heat
term. :class:`~sphastro.physics.Hydrodynamics` supplies the pressure part (the Euler
equations); the two modules here add the rest, each only when a scene lists it:

- :class:`Viscosity`: the viscous stress :math:`\sigma'` of a Newtonian fluid,

  .. math::

      \frac{D\mathbf{v}}{Dt} \mathrel{+}= \frac{1}{\rho}\nabla\cdot\sigma', \quad
      \frac{Du}{Dt} \mathrel{+}= \frac{\sigma'^{\alpha\beta}}{\rho}
          \frac{\partial v^\alpha}{\partial x^\beta}, \quad
      \sigma' = \rho\nu\left(\nabla\mathbf{v} + \nabla\mathbf{v}^T
          - \tfrac{2}{d}(\nabla\cdot\mathbf{v})\mathbb{1}\right)
          + \rho\nu_b (\nabla\cdot\mathbf{v})\mathbb{1};

- :class:`HeatConduction`: :math:`Du/Dt \mathrel{+}= \rho^{-1}\nabla\cdot(\rho\kappa\nabla u)`
  (Fourier's law for an ideal gas, :math:`u \propto T`, with thermal diffusivity
  :math:`\kappa`).

The SPH equations as implemented are in :mod:`sphastro.core.navier_stokes`.

**Why these formulations.** Viscosity uses the velocity-gradient form of Flebbe et al.
(1994) and Watkins et al. (1996): it is the seed lecture's stress-tensor equation put in
the same symmetric SPH form as the pressure force, so momentum and total energy are
conserved by the same argument, and it gives the full compressible stress, shear and bulk,
in 1, 2 and 3 dimensions. Its viscous heating :math:`2\nu|\mathsf{S}^0|^2 +
\nu_b(\nabla\cdot\mathbf{v})^2` is non-negative particle by particle for every
:math:`\nu, \nu_b \ge 0`. The one-loop alternative, Morris et al. (1997) for the
Laplacian plus Español & Revenga (2003) for :math:`\nabla(\nabla\cdot\mathbf{v})`, smooths
less (a smoothing error :math:`k^2\sigma^2/4` against :math:`k^2\sigma^2`, with
:math:`\sigma^2` the kernel variance) and is cheaper, but its pair
dissipation turns negative for transverse motion when :math:`\nu_b > (1 + 2/d)\nu`, so it
can amplify particle noise at large bulk viscosity. The price of the gradient form: two
neighbour loops, and a velocity field alternating particle by particle has zero SPH
gradient, so physical viscosity does not damp it (the artificial viscosity of the hydro
module does). Heat conduction uses the second-derivative form of Brookshaw (1985) with the
pair conductivity of Cleary & Monaghan (1999): one loop, compact stencil, and it damps the
particle-scale noise that a gradient-of-gradient form would leave untouched.

**Units.** Coefficients are astropy Quantities of :math:`\mathrm{m^2\,s^{-1}}` (any
length²/time), converted once to code units when the module joins a scene
(:mod:`sphastro.parameters`); plain floats are accepted with a dimensionless unit system
(and then are in code units); a plain 0 is accepted with any unit system.

Both modules read the density, :math:`\Omega` and neighbour lists of this step from the
module that provides them (:class:`~sphastro.physics.Hydrodynamics`), which must come
earlier in the scene.
For tests of these terms alone, give the hydro module
``ArtificialViscosity(alpha_max=0, alpha_min=0, conductivity=0, switch="none")``: otherwise
its artificial viscosity (which acts on shearing pairs too) and artificial conductivity
add their own dissipation.
"""

from __future__ import annotations

import numpy as np

from ..core.navier_stokes import conduction, gradient_norm, viscous_forces, viscous_stress
from ..fields import Field
from ..parameters import REQUIRED, Parameter
from .base import Context, Derivatives, PhysicsModule


def _hydro_before(module: PhysicsModule, ctx: Context):
    """The module before ``module`` that provides its neighbour lists and densities."""
    hydro = ctx.provider("neighbour_lists", before=module)
    if hydro is None:
        raise ValueError(
            f"physics: {module.name} needs a module that provides neighbour lists and "
            "densities (Hydrodynamics) earlier in the scene's physics list; "
            f"got {[m.name for m in ctx.modules]}"
        )
    return hydro


class Viscosity(PhysicsModule):
    r"""Physical (Navier-Stokes) viscosity of a Newtonian fluid.

    Adds :math:`\rho^{-1}\nabla\cdot\sigma'` to the accelerations and the viscous heating
    :math:`\sigma' : \nabla\mathbf{v} / \rho \ge 0` to :math:`du/dt`, with the SPH form
    of Flebbe et al. (1994) / Watkins et al. (1996) (see
    :mod:`sphastro.core.navier_stokes` and :mod:`sphastro.physics.navier_stokes`).
    Momentum and total energy are conserved by the spatial discretisation.

    Parameters
    ----------
    kinematic : astropy.units.Quantity or float
        Kinematic shear viscosity :math:`\nu = \mu/\rho` (m²/s; a float with a
        dimensionless unit system), >= 0. In one dimension there is no shear and only
        ``bulk`` acts.
    bulk : astropy.units.Quantity or float
        Kinematic bulk viscosity :math:`\nu_b = \zeta/\rho`, >= 0 (0 for a monatomic gas).
    timestep_factor : float
        :math:`C` in :math:`\Delta t \le C \min_i h_i^2 / \nu_\mathrm{max}` with
        :math:`\nu_\mathrm{max} = \max(\nu, 2(1 - 1/d)\nu + \nu_b)`, the largest diffusion
        coefficient of any mode (transverse, longitudinal). On lattices the explicit
        integration is stable up to :math:`C \approx 1.7` (cubic spline) and 0.9
        (Wendland C6, 3D); the default 0.25 keeps a margin for disordered particles.
    parallel : bool, optional
        Threaded loops; by default as the hydro module.

    Notes
    -----
    The time step joins the others through :meth:`timestep`; the loop takes the minimum.

    References
    ----------
    Flebbe O., Münzel S., Herold H., Riffert H., Ruder H., 1994, ApJ 431, 754.
    Watkins S. J., Bhattal A. S., Francis N., Turner J. A., Whitworth A. P., 1996,
    A&AS 119, 177.
    """

    name = "viscosity"
    reorderable = True
    per_particle = ("_grad", "_stress", "_grad_norm")
    evolves = ("internal_energy",)
    requires = ("neighbour_lists", "density", "kernel")
    fields = (
        Field(
            "viscous_heating",
            "ViscousHeatingRates",
            "specific power",
            "Rates of viscous heating du/dt of the particles",
        ),  # fmt: skip
    )
    PARAMETERS = (
        Parameter(
            "kinematic",
            "kinematic viscosity",
            0.0,
            "kinematic shear viscosity nu",
            minimum=0,
            attribute="nu",
        ),  # fmt: skip
        Parameter(
            "bulk",
            "kinematic viscosity",
            0.0,
            "kinematic bulk viscosity nu_b",
            minimum=0,
            attribute="nu_bulk",
        ),  # fmt: skip
        Parameter(
            "timestep_factor", None, 0.25, "C of the diffusion time step", minimum=0, strict=True
        ),  # fmt: skip
        Parameter(
            "parallel", None, None, "threaded loops (default: as the hydro module)", kind="bool"
        ),  # fmt: skip
    )

    def __init__(self, kinematic=0.0, bulk=0.0, *, timestep_factor: float = 0.25,
                 parallel: bool | None = None):  # fmt: skip
        self._set_parameters(kinematic=kinematic, bulk=bulk, timestep_factor=timestep_factor,
                             parallel=parallel)  # fmt: skip
        self.kinematic, self.bulk = self._given["kinematic"], self._given["bulk"]

    def setup(self, particles, ctx: Context) -> None:
        self._hydro = _hydro_before(self, ctx)
        if self.parallel is None:
            self.parallel = self._hydro.parallel
        n, dim = particles.n, particles.dim
        self._grad = np.zeros((n, dim, dim))
        self._stress = np.zeros((n, dim, dim))
        self._grad_norm = np.zeros(n)
        particles.fields.setdefault("viscous_heating", np.zeros(n))
        # The fastest-decaying mode: transverse (nu) or longitudinal (2(1-1/d) nu + nu_b).
        longitudinal = 2.0 * (1.0 - 1.0 / dim) * self.nu + self.nu_bulk
        self._nu_max = longitudinal if dim == 1 else max(self.nu, longitudinal)

    def compute(self, particles, derivs: Derivatives, ctx: Context) -> None:
        hydro = self._hydro
        f = particles.fields
        x, v, m, h = (particles.positions, particles.velocities, particles.masses,
                      particles.smoothing_length)  # fmt: skip
        start, index = hydro.neighbour_lists
        box = ctx.box
        heating = f["viscous_heating"]
        with ctx.timers("viscosity/stress"):
            viscous_stress(
                x, v, m, h, f["density"], f["omega"], start, index, box.size, box.periodic,
                hydro.kid, hydro.norm, hydro.kappa, self.nu, self.nu_bulk, self._grad,
                self._stress, heating, parallel=self.parallel,
            )  # fmt: skip
        with ctx.timers("viscosity/forces"):
            gradient_norm(h, hydro.norm, particles.dim, self._grad_norm)
            viscous_forces(
                x, m, h, self._stress, start, index, box.size, box.periodic, hydro.kid,
                hydro.kappa, self._grad_norm, derivs.acceleration, parallel=self.parallel,
            )  # fmt: skip
        derivs.rates["internal_energy"] += heating

    def timestep(self, particles, derivs: Derivatives, ctx: Context) -> float:
        if self._nu_max <= 0:
            return np.inf
        h_min = float(np.min(particles.smoothing_length))
        return self.timestep_factor * h_min * h_min / self._nu_max

    @property
    def velocity_gradient(self) -> np.ndarray:
        """:math:`\\partial v^\\alpha / \\partial x^\\beta` of each particle, shape
        (N, d, d), at the last evaluation (code units)."""
        return self._grad

    def parameters(self) -> dict:
        return {
            **self.config(),
            "formulation": "Flebbe et al. 1994 / Watkins et al. 1996 (velocity gradient)",
        }

    def output_fields(self, particles) -> dict[str, np.ndarray]:
        return {"viscous_heating": particles.fields["viscous_heating"]}


class HeatConduction(PhysicsModule):
    r"""Heat conduction with a constant thermal diffusivity :math:`\kappa`.

    .. math::

        \frac{du_i}{dt} \mathrel{+}= \sum_j m_j\, \frac{4\kappa}{\rho_i + \rho_j}\,
            (u_i - u_j)\, \frac{\bar F_{ij}}{r_{ij}}
        \;\approx\; \frac{1}{\rho}\nabla\cdot(\rho\kappa\nabla u),

    the second-derivative form of Brookshaw (1985) with the pair conductivity of Cleary &
    Monaghan (1999) (:math:`4k_ik_j/(k_i + k_j)`, :math:`k = \rho\kappa`). Each pair
    exchanges energy antisymmetrically, so total energy is conserved to round-off by the
    spatial discretisation. For an ideal gas :math:`u \propto T`, so :math:`\kappa =
    K / (\rho c_v)` for a thermal conductivity :math:`K`.

    Parameters
    ----------
    diffusivity : astropy.units.Quantity or float
        :math:`\kappa` (m²/s; a float with a dimensionless unit system), >= 0.
    timestep_factor : float
        :math:`C` in :math:`\Delta t \le C \min_i h_i^2 / \kappa`. On lattices the explicit
        integration is stable up to :math:`C \approx 0.33` (cubic spline, 3D), 0.50
        (quintic) and 0.18 (Wendland C6); the default 0.1 keeps a margin.
    parallel : bool, optional
        Threaded loop; by default as the hydro module.

    References
    ----------
    Brookshaw L., 1985, Proc. Astron. Soc. Aust. 6, 207.
    Cleary P. W., Monaghan J. J., 1999, J. Comput. Phys. 148, 227.
    """

    name = "heat_conduction"
    reorderable = True
    per_particle = ("_grad_norm",)
    evolves = ("internal_energy",)
    requires = ("neighbour_lists", "density", "kernel")
    fields = (
        Field(
            "conductive_heating",
            "ConductiveHeatingRates",
            "specific power",
            "Rates of conductive heating du/dt of the particles",
        ),  # fmt: skip
    )
    PARAMETERS = (
        Parameter(
            "diffusivity",
            "diffusivity",
            REQUIRED,
            "thermal diffusivity kappa",
            minimum=0,
            attribute="kappa",
        ),  # fmt: skip
        Parameter(
            "timestep_factor", None, 0.1, "C of the diffusion time step", minimum=0, strict=True
        ),  # fmt: skip
        Parameter(
            "parallel", None, None, "threaded loop (default: as the hydro module)", kind="bool"
        ),  # fmt: skip
    )

    def __init__(self, diffusivity, *, timestep_factor: float = 0.1,
                 parallel: bool | None = None):  # fmt: skip
        self._set_parameters(diffusivity=diffusivity, timestep_factor=timestep_factor,
                             parallel=parallel)  # fmt: skip
        self.diffusivity = self._given["diffusivity"]

    def setup(self, particles, ctx: Context) -> None:
        self._hydro = _hydro_before(self, ctx)
        if self.parallel is None:
            self.parallel = self._hydro.parallel
        n = particles.n
        self._grad_norm = np.zeros(n)
        particles.fields.setdefault("conductive_heating", np.zeros(n))

    def compute(self, particles, derivs: Derivatives, ctx: Context) -> None:
        hydro = self._hydro
        h = particles.smoothing_length
        start, index = hydro.neighbour_lists
        box = ctx.box
        rate = particles.fields["conductive_heating"]
        rate[...] = 0.0
        with ctx.timers("heat_conduction/pairs"):
            gradient_norm(h, hydro.norm, particles.dim, self._grad_norm)
            conduction(
                particles.positions, particles.internal_energy, particles.masses, h,
                particles.fields["density"], start, index, box.size, box.periodic, hydro.kid,
                hydro.kappa, self.kappa, self._grad_norm, rate, parallel=self.parallel,
            )  # fmt: skip
        derivs.rates["internal_energy"] += rate

    def timestep(self, particles, derivs: Derivatives, ctx: Context) -> float:
        if self.kappa <= 0:
            return np.inf
        h_min = float(np.min(particles.smoothing_length))
        return self.timestep_factor * h_min * h_min / self.kappa

    def parameters(self) -> dict:
        return {
            **self.config(),
            "formulation": "Brookshaw 1985 / Cleary & Monaghan 1999 (second derivative)",
        }

    def output_fields(self, particles) -> dict[str, np.ndarray]:
        return {"conductive_heating": particles.fields["conductive_heating"]}
