r"""The collision of two planets: hydrodynamics and self-gravity, nothing else.

The two relaxed planets are placed on the two-body (point-mass) orbit that brings their
surfaces into contact with the requested impact parameter and speed. With
:math:`\mu = G(M_t + M_i)`, contact distance :math:`r_c = R_t + R_i`, impact parameter
:math:`b` (the distance of closest approach of the straight line along the velocity at
contact) and contact speed :math:`v_c`, the orbit has specific energy and angular
momentum

.. math::

    \varepsilon = \tfrac{1}{2} v_c^2 - \frac{\mu}{r_c}, \qquad \ell = b\, v_c,

so at the initial separation :math:`r_0` the relative speed is
:math:`v_0 = \sqrt{2(\varepsilon + \mu/r_0)}`, with tangential part :math:`\ell/r_0` and
the rest radial and inward. The impactor starts on the :math:`+x` axis, the orbit lies
in the :math:`xy` plane, and both bodies are placed in the centre-of-mass frame.

Before contact, each planet is outside the other, so (up to tides) their centres of mass
follow this point-mass orbit exactly: :func:`sphastro.reference.rebound_gravity` integrates
it for comparison.
"""

from __future__ import annotations

import math

import astropy.units as u
import numpy as np

from ..diagnostics import centre_of_mass
from ..eos import Materials
from ..parameters import Parameter
from ..particles import Particles
from ..physics.hydro import ArtificialViscosity
from ..physics.self_gravity import SelfGravity
from ..simulation import Scene
from ..units import UnitSystem
from .planets import Planet, rescale_particles

__all__ = [
    "collision",
    "check_geometry",
    "contact_orbit",
    "escape_velocity",
    "planet_separation",
    "PARAMETERS",
]


def escape_velocity(target: Planet, impactor: Planet) -> u.Quantity:
    """Mutual escape velocity :math:`v_\\mathrm{esc} = \\sqrt{2G(M_t + M_i)/(R_t + R_i)}`."""
    import astropy.constants as const

    return np.sqrt(
        2 * const.G * (target.mass + impactor.mass) / (target.radius + impactor.radius)
    ).to(u.km / u.s)


def contact_orbit(
    mu: float,
    contact_distance: float,
    impact_parameter: float,
    contact_speed: float,
    separation: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Relative position and velocity (impactor minus target) at ``separation`` on the
    two-body orbit with the given contact geometry (any consistent units).

    Raises
    ------
    ValueError
        If the orbit never reaches ``separation`` (bound orbits with a smaller apocentre)
        or never reaches contact.
    """
    eps = 0.5 * contact_speed**2 - mu / contact_distance
    ell = impact_parameter * contact_speed
    v0_sq = 2.0 * (eps + mu / separation)
    vt = ell / separation
    if v0_sq < vt**2:
        raise ValueError(
            "separation: the orbit with this impact speed and parameter does not reach "
            f"{separation:g} (code units); start closer or faster"
        )
    vr = -math.sqrt(v0_sq - vt**2)
    return np.array([separation, 0.0, 0.0]), np.array([vr, vt, 0.0])


def time_to_contact(
    mu: float,
    contact_distance: float,
    impact_parameter: float,
    contact_speed: float,
    separation: float,
) -> float:
    r"""The time the two-body orbit of :func:`contact_orbit` takes from ``separation``
    to contact (any consistent units): along the inbound branch,

    .. math::

        t_c = \int_{r_c}^{d_0} \frac{dr}{|\dot r|}, \qquad
        \dot r^2 = 2\left(\varepsilon + \frac{\mu}{r}\right) - \frac{\ell^2}{r^2},

    by Gauss-Kronrod quadrature (a grazing contact, :math:`\dot r = 0` at
    :math:`r_c`, is an integrable inverse-square-root end point)."""
    from scipy.integrate import quad

    eps = 0.5 * contact_speed**2 - mu / contact_distance
    ell = impact_parameter * contact_speed

    def inverse_speed(r):
        vr2 = 2.0 * (eps + mu / r) - (ell / r) ** 2
        return 1.0 / math.sqrt(max(vr2, 1e-300))

    t, _ = quad(inverse_speed, contact_distance, separation, limit=200)
    return float(t)


#: The collision builder's parameters, declared once (YAML scenes, the CLI, metadata).
PARAMETERS = (
    Parameter(
        "impact_parameter",
        "length",
        0.0,
        "impact parameter b at contact",
        minimum=0,
        plain="a fraction of R_t + R_i (0 head-on, 1 grazing)",
        example="0.5 * u.R_jup",
    ),  # fmt: skip
    Parameter(
        "velocity",
        "velocity",
        1.0,
        "relative speed at contact",
        minimum=0,
        strict=True,
        plain="a multiple of the mutual escape speed",
    ),  # fmt: skip
    Parameter(
        "separation",
        "length",
        2.0,
        "initial distance of the centres",
        minimum=0,
        strict=True,
        plain="a multiple of R_t + R_i",
    ),  # fmt: skip
    Parameter("t_end", "time", 20.0 * u.h, "default end time", minimum=0, strict=True),
    Parameter(
        "opening_angle",
        None,
        1.0,
        "gravity tree opening angle (with --force-accuracy: the largest)",
        minimum=0,
        strict=True,
        maximum=1.5,
    ),  # fmt: skip
    Parameter(
        "force_accuracy",
        None,
        1e-3,
        "gravity tree relative opening criterion alpha (None: the opening angle alone)",
        minimum=0,
        strict=True,
        maximum=1,
        nullable=True,
    ),  # fmt: skip
    Parameter(
        "courant",
        None,
        0.7,
        "Courant factor (None: the hydro default, 0.5)",
        minimum=0,
        strict=True,
        maximum=1,
        nullable=True,
    ),  # fmt: skip
    Parameter(
        "h_tolerance", None, 1e-4, "tolerance of the h solve", minimum=0, strict=True, maximum=0.1
    ),  # fmt: skip
    Parameter(
        "max_softening",
        "length",
        0.4,
        "largest gravitational softening (None: h)",
        minimum=0,
        strict=True,
        nullable=True,
        plain="a multiple of the largest h of the relaxed planets",
    ),  # fmt: skip
    Parameter(
        "max_smoothing_length",
        "length",
        None,
        "largest smoothing length (h_max)",
        minimum=0,
        strict=True,
        plain="a multiple of the largest h of the relaxed planets",
    ),  # fmt: skip
    Parameter(
        "balsara", None, False, "Balsara shear limiter on the artificial viscosity", kind="bool"
    ),  # fmt: skip
    Parameter("parallel", None, True, "threaded loops", kind="bool"),
)
_SPEC = {p.name: p for p in PARAMETERS}


def planet_separation(sim):
    """Distance between the centres of mass of the target's and the impactor's
    particles (a diagnostics column of collision scenes)."""
    p, n_t = sim.particles, int(sim.scene.parameters["n_target"])
    target = p.ids < n_t
    xt, _ = centre_of_mass(p, target)
    xi, _ = centre_of_mass(p, ~target)
    return sim.units.from_code_display(float(np.linalg.norm(xi - xt)), "length")


def _geometry(units: UnitSystem, mu: float, ri: float, impact_parameter, velocity, separation):
    """The contact geometry in code units (target radius 1, ``ri`` the impactor's, ``mu``
    = G(M_t + M_i)), checked: ``(R_t + R_i, v_esc, b, v_contact, d_0)``."""
    r_c = 1.0 + ri
    v_esc = math.sqrt(2.0 * mu / r_c)
    b = _SPEC["impact_parameter"].to_code_or_scaled(impact_parameter, units, r_c, "collision")
    v_c = _SPEC["velocity"].to_code_or_scaled(velocity, units, v_esc, "collision")
    d0 = _SPEC["separation"].to_code_or_scaled(separation, units, r_c, "collision")
    if not 0 <= b <= r_c:
        raise ValueError(
            f"impact_parameter: must lie in [0, R_t + R_i] for a collision, got {b:g} R_t"
        )
    if v_c <= 0:
        raise ValueError(f"velocity: the contact speed must be > 0, got {velocity!r}")
    if d0 <= r_c:
        raise ValueError(f"separation: the planets overlap at {d0:g} R_t < R_t + R_i")
    return r_c, v_esc, b, v_c, d0


def check_geometry(
    masses: tuple[u.Quantity, u.Quantity],
    radii: tuple[u.Quantity, u.Quantity],
    impact_parameter=0.0,
    velocity=1.0,
    separation=2.0,
) -> None:
    """Check the contact geometry of :func:`collision` from the planets' masses and radii
    alone, before they are built (``sphastro collide`` does, before relaxing them).

    Raises
    ------
    TypeError, ValueError, astropy.units.UnitsError
        As :func:`collision` would, naming the argument.
    """
    units = UnitSystem(length=radii[0], mass=masses[0])
    mu = units.G * (1.0 + float(units.to_code(masses[1], "mass", "impactor mass")))
    ri = float(units.to_code(radii[1], "length", "impactor radius"))
    _geometry(units, mu, ri, impact_parameter, velocity, separation)


def collision(
    target: Planet,
    impactor: Planet,
    *,
    impact_parameter=0.0,
    velocity=1.0,
    separation=2.0,
    t_end=20.0 * u.h,
    opening_angle: float = 1.0,
    force_accuracy: float | None = 1e-3,
    courant: float | None = 0.7,
    h_tolerance: float = 1e-4,
    max_softening=0.4,
    max_smoothing_length=None,
    balsara: bool = False,
    density_estimate: str = "summation",
    parallel: bool = True,
) -> Scene:
    """Two planets set on a collision course.

    Parameters
    ----------
    target, impactor : Planet or LayeredPlanet
        Relaxed planets with the same kernel: polytropes (:func:`sphastro.scenes.planet`)
        of the same index, or layered planets (:func:`sphastro.scenes.planet_from_woma`),
        whose materials then make the scene's :class:`~sphastro.eos.Materials`. The
        target's unit system becomes the scene's.
    impact_parameter : Quantity or float
        A length, or a fraction of :math:`R_t + R_i` (0 = head-on, 1 = grazing).
    velocity : Quantity or float
        The relative speed at contact, or a multiple of the mutual escape velocity.
    separation : Quantity or float
        Initial distance between the centres, or a multiple of :math:`R_t + R_i`
        (> 1: the planets must not overlap).
    t_end : Quantity
        Default end time of the scene.
    opening_angle : float
        Gravity tree opening angle: with ``force_accuracy``, the largest allowed.
    force_accuracy : float or None
        :math:`\\alpha` of the tree's relative opening criterion
        (:class:`~sphastro.physics.SelfGravity`; SWIFT's ``epsilon_fmm`` 0.001 is the
        same number for its own error estimate), with ``opening_angle`` 1.0 the largest
        angle: in the compact, strongly accelerated planets it takes larger nodes whole
        where their error is small against the force. ``None``: the geometric criterion
        at ``opening_angle`` alone (0.5 was the default). The docs' "Accuracy and cost"
        page compares the two on the default collision (walk time, energy error,
        remnant, ejecta, orbit).
    courant : float or None
        Courant factor of the hydro module (``None``: its default, 0.5). 0.7 is a little
        below SWIFT's time step for this problem: its ``CFL_condition`` 0.2 is
        :math:`\\Delta t = 0.4 H/v_\\mathrm{sig}`, H the kernel support, which at
        SWIFT's 48 neighbours against our 58 is a Courant factor of 0.75 in
        :math:`\\Delta t = C h/v_\\mathrm{sig}`. Measured on the default collision
        (``benchmarks/step_criteria.py``): the Courant criterion sets 99% of the particle
        steps, so the steps scale as 1/C (3739 at 0.5, 2637 at 0.75); with the softening
        at h, 0.75 raised ``|dE/E|`` at 20 h from 3.0e-3 to 5.0e-3, but with the fixed
        softening below (the default) 0.7 gives 2.5e-3 in 2779 steps.
    h_tolerance : float
        Relative tolerance of the smoothing-length solve. 1e-4 (SWIFT's and Phantom's
        value) rather than the hydro default 1e-6: on the default collision it takes a
        quarter off the density loop, and ``|dE/E|`` at 3 h is unchanged (3.47e-3 against
        3.48e-3).
    max_softening : Quantity or float or None
        Largest gravitational softening (:class:`~sphastro.physics.SelfGravity`): a
        length, or a multiple of the largest smoothing length in the two relaxed planets
        (their surface). Particles whose h is smaller keep the softening at h; the others
        get this fixed softening. ``None``: softening at h everywhere. The default, 0.4,
        is below every h of a relaxed n = 1 polytrope (whose h spans a factor of about
        2.1 from centre to surface), so that the softening is one fixed length, as in
        SWIFT, that follows the resolution: at 2 x 10^4 particles 0.05 R_J (kernel
        support 0.10 R_J; SWIFT's parameter file for this run has a Plummer-equivalent
        0.05 R_J, support 0.14 R_J). A softening at h that changes in time does not conserve
        energy (the equations of motion lack the :math:`\\partial\\phi/\\partial h`
        terms of Price & Monaghan 2007): compressed at contact, the default collision
        had gained 2.7e-3 of its energy by 3 h with the former default (a cap at twice
        the surface h), 5e-5 with this one (``benchmarks/step_criteria.py``). Capping
        the softening of ejecta and of the expanded envelope, whose h reaches many
        planet radii, is also what keeps the gravity cheap.
    max_smoothing_length : Quantity or float or None
        Largest smoothing length (the hydro module's ``h_max``, SWIFT's ``SPH:h_max``): a
        length, or a multiple of the largest smoothing length in the two relaxed planets.
        Debris whose h would grow beyond it keeps this h (with fewer neighbours than the
        kernel's target number). Without it, one ejected particle with h of 19 R_J lists
        every particle of the remnant as a neighbour (measured 13 h into the default
        collision: the largest list held 19 844 entries, the mean 281 against a median of
        222). ``None`` (default): no limit. Not on by default because, measured on the
        default collision with one global step, a cap of 2 (0.26 R_J) cut the run from
        722 s to 512 s but held 25% of the particles at 13 h (the hot envelope of the
        remnant, not only debris), moved the bound remnant from 1.972 to 1.987 M_J and
        the ejected mass from 1.4% to 0.7%, and let ``|dE/E|`` drift to 6.4e-3 by 20 h
        (2.3e-3 uncapped).
    balsara : bool
        The Balsara (1995) shear limiter on the artificial viscosity
        (``ArtificialViscosity(balsara=True)``, as SWIFT's planetary scheme): less
        viscosity in shear flows, such as an impact's disk (the docs' "Planetary matter"
        page measures it on a Kelvin-Helmholtz test). Off by default: the stored runs
        were made without it.
    density_estimate : {"summation", "evolved"}
        The hydro module's density (:class:`~sphastro.Hydrodynamics`): ``"evolved"``
        avoids the kernel sum's pressure blip at contacts of two materials, at a cost in
        shocks (the docs' "Planetary matter" page measures both).
    parallel : bool

    Returns
    -------
    Scene
        Physics: the target's hydro module (ideal gas of the planets' gamma, started on
        the polytrope's adiabat; or each layer's material, with ``material_id`` per
        particle) and self-gravity softened at h. Particles of the target
        have ids ``0 .. N_t - 1``, those of the impactor ``N_t ..``; ``scene.parameters``
        records the orbit.
    """
    from .layered import LayeredPlanet, material_eos

    for name, pl in (("target", target), ("impactor", impactor)):
        if not isinstance(pl, (Planet, LayeredPlanet)):
            raise TypeError(f"{name}: expected a Planet (sphastro.scenes.planet) or a "
                            "LayeredPlanet (sphastro.scenes.planet_from_woma), got "
                            f"{pl!r}")  # fmt: skip
    layered = isinstance(target, LayeredPlanet)
    if layered != isinstance(impactor, LayeredPlanet):
        raise ValueError("impactor: a polytrope cannot hit a layered planet (one is an ideal "
                         "gas, the other has material ids); build both alike")  # fmt: skip
    if not layered and target.polytropic_index != impactor.polytropic_index:
        raise ValueError(
            "impactor: both planets need the same polytropic index (one equation of state),"
            f" got {target.polytropic_index} and {impactor.polytropic_index}"
        )
    if target.kernel != impactor.kernel:
        raise ValueError(f"impactor: kernel {impactor.kernel!r} differs from {target.kernel!r}")
    units = target.units
    pt = rescale_particles(target.particles, target.units, units)
    pi = rescale_particles(impactor.particles, impactor.units, units)
    mt, mi = pt.masses.sum(), pi.masses.sum()
    ri = float(units.to_code(impactor.radius, "length", "impactor radius"))
    mu = units.G * (mt + mi)
    r_c, v_esc, b, v_c, d0 = _geometry(units, mu, ri, impact_parameter, velocity, separation)
    for name, value in (("t_end", t_end), ("opening_angle", opening_angle),
                        ("force_accuracy", force_accuracy), ("courant", courant),
                        ("h_tolerance", h_tolerance), ("parallel", parallel)):  # fmt: skip
        _SPEC[name].check(value, "collision")
    x_rel, v_rel = contact_orbit(mu, r_c, b, v_c, d0)
    ft, fi = mi / (mt + mi), mt / (mt + mi)
    x = np.concatenate([pt.positions - ft * x_rel, pi.positions + fi * x_rel])
    v = np.concatenate([pt.velocities - ft * v_rel, pi.velocities + fi * v_rel])
    n_t = pt.n
    particles = Particles(
        x,
        v,
        np.concatenate([pt.masses, pi.masses]),
        np.concatenate([pt.internal_energy, pi.internal_energy]),
        np.concatenate([pt.smoothing_length, pi.smoothing_length]),
        np.arange(n_t + pi.n, dtype=np.int64),
    )
    if "density" in pt.fields and "density" in pi.fields:
        # The relaxed densities: the start of an evolved density (a kernel sum
        # overwrites them at the first evaluation).
        particles.fields["density"] = np.concatenate([pt.fields["density"],
                                                      pi.fields["density"]])  # fmt: skip
    eos = None
    if layered:  # the materials of both, in the scene's units
        ids = np.concatenate([pt.fields["material_id"], pi.fields["material_id"]])
        particles.fields["material_id"] = ids
        eos = Materials([material_eos(i, units) for i in sorted(set(ids.tolist()))])
    h_surface = max(float(pt.smoothing_length.max()), float(pi.smoothing_length.max()))
    eps_max = _SPEC["max_softening"].to_code_or_scaled(max_softening, units, h_surface)
    h_max = _SPEC["max_smoothing_length"].to_code_or_scaled(max_smoothing_length, units, h_surface)
    length = units.unit_of("length")
    kwargs = {
        "h_tolerance": float(h_tolerance),
        "h_max": None if h_max is None else h_max * length,
        "density_estimate": density_estimate,
    }
    if courant is not None:
        kwargs["courant"] = courant
    if _SPEC["balsara"].check(balsara, "collision"):
        kwargs["viscosity"] = ArtificialViscosity(balsara=True)
    physics = [
        target.hydro(eos=eos, parallel=parallel, **kwargs),
        SelfGravity(
            softening="smoothing_length",
            kernel=target.kernel,
            opening_angle=opening_angle,
            force_accuracy=force_accuracy,
            max_softening=None if eps_max is None else eps_max * length,
            parallel=parallel,
        ),
    ]
    q = units.from_code_display
    params = {
        "target": dict(target.parameters),
        "impactor": dict(impactor.parameters),
        "n_target": int(n_t),
        "n_impactor": int(pi.n),
        "impact_parameter_contact": float(b / r_c),
        "contact_speed": q(v_c, "velocity"),
        "contact_speed_escape": float(v_c / v_esc),
        "escape_velocity": q(v_esc, "velocity"),
        "initial_separation": q(d0, "length"),
        "contact_time": q(time_to_contact(mu, r_c, b, v_c, d0), "time"),
        "initial_relative_position": q(x_rel, "length"),
        "initial_relative_velocity": q(v_rel, "velocity"),
        "contact_distance": q(r_c, "length"),
        "mass_target": q(mt, "mass"),
        "mass_impactor": q(mi, "mass"),
        "max_softening": None if eps_max is None else q(eps_max, "length"),
        "max_smoothing_length": None if h_max is None else q(h_max, "length"),
    }
    return Scene(particles, physics, units, name="collision", t_end=t_end, parameters=params,
                 diagnostics={"separation": planet_separation})  # fmt: skip
