r"""The Moon-forming giant impact (Canup 2004's canonical case), with real materials.

A target of 0.887 Earth masses and an impactor ("Theia") of 0.133, both 30% iron core
and 70% rock mantle by mass (ANEOS iron and forsterite, Stewart et al. 2019/2020; or
Tillotson iron and granite, the cheap alternative), built by WoMa and relaxed by
:func:`~sphastro.scenes.planet_from_woma`, collide at the mutual escape speed with
impact parameter b = 0.7 (an impact angle of about 45 degrees), and run to 24 h.

Besides the collision diagnostics (energies, momenta, bound mass, separation), each row
of the diagnostics table has the **disk** (:func:`sphastro.diagnostics.disk_properties`):
the bound mass whose orbit about the remnant stays outside the target's radius, its
angular momentum and iron fraction, and the satellite mass predicted from them
(Ida, Canup & Stewart 1997; Canup 2004, eq. 1). Canup (2004) and Kegerreis et al. (2022)
find disks of 1-2 lunar masses for this case at 10^5-10^7 particles.
"""

from __future__ import annotations

import astropy.units as u

from ..diagnostics import bound_remnant, disk_properties
from .collision import collision
from .layered import layered_planet

__all__ = ["moon_forming_impact", "IMPACT_MATERIALS", "DISK_COLUMNS"]

#: The core and mantle materials of each choice of ``eos``.
IMPACT_MATERIALS = {"ANEOS": ("ANEOS_iron", "ANEOS_forsterite"),
                    "Tillotson": ("Til_iron", "Til_granite")}  # fmt: skip

#: :func:`~sphastro.scenes.collision` settings of the impact where they differ from the
#: gas giants' defaults: the Courant factor 0.5, the softening at h capped at twice the
#: surface h and the geometric tree criterion at opening angle 0.5, as the stored impact
#: runs used. The gas giants' fixed softening (0.4 times
#: the surface h) and Courant 0.7 were measured on n = 1 polytropes only; a layered
#: planet's h spans a dense iron core, below such a softening.
IMPACT_COLLISION_DEFAULTS = {"courant": 0.5, "max_softening": 2.0, "opening_angle": 0.5,
                             "force_accuracy": None}  # fmt: skip

#: The Moon's mean density, the satellite density of the Roche radius.
MOON_DENSITY = 3.344 * u.g / u.cm**3


def moon_forming_impact(
    n_particles: int = 10_000,
    *,
    eos: str = "ANEOS",
    target_mass=0.887 * u.M_earth,
    impactor_mass=0.133 * u.M_earth,
    iron_fraction: float = 0.3,
    impact_parameter=0.7,
    velocity=1.0,
    separation=1.6,
    t_end=24.0 * u.h,
    surface_temperature=2000 * u.K,
    density_estimate: str = "summation",
    parallel: bool = True,
    progress=None,
    **collision_options,
):
    """The canonical Moon-forming impact scene (see the module notes).

    Parameters
    ----------
    n_particles : int
        Particles of both bodies together, shared in proportion to mass (equal
        particle masses).
    eos : {"ANEOS", "Tillotson"}
        Core and mantle materials (:data:`IMPACT_MATERIALS`).
    target_mass, impactor_mass : Quantity
    iron_fraction : float
        Core mass fraction of both bodies.
    impact_parameter, velocity, separation, t_end
        As :func:`~sphastro.scenes.collision` (fractions of R_t + R_i, multiples of
        the mutual escape speed). The default separation, 1.6 (R_t + R_i), starts the
        bodies about 20 minutes before contact.
    surface_temperature : Quantity
        Of both bodies, isothermal (WoMa's ``power=0``).
    density_estimate : {"summation", "evolved"}
        The density of the relaxations and of the impact
        (:class:`~sphastro.Hydrodynamics`).
    parallel, progress
    **collision_options
        Further :func:`~sphastro.scenes.collision` parameters.

    Returns
    -------
    Scene
        A collision scene with the disk columns :data:`DISK_COLUMNS` in its diagnostics;
        ``scene.parameters`` also holds the bodies' layers and the relaxation times.
    """
    if eos not in IMPACT_MATERIALS:
        raise ValueError(f"eos: choose one of {sorted(IMPACT_MATERIALS)}, got {eos!r}")
    if not 0 < iron_fraction < 1:
        raise ValueError(f"iron_fraction: must lie in (0, 1), got {iron_fraction!r}")
    m_t = u.Quantity(target_mass).to(u.M_earth)
    m_i = u.Quantity(impactor_mass).to(u.M_earth)
    if not (m_t > 0 and m_i > 0):
        raise ValueError("target_mass, impactor_mass: must be positive")
    n = int(n_particles)
    n_t = int(round(n * float(m_t / (m_t + m_i))))
    if min(n_t, n - n_t) < 100:
        raise ValueError(f"n_particles: {n} gives the impactor {n - n_t} particles (< 100)")
    layers = IMPACT_MATERIALS[eos]
    fractions = [iron_fraction, 1.0 - iron_fraction]
    bodies = []
    for mass, count in ((m_t, n_t), (m_i, n - n_t)):
        bodies.append(layered_planet(layers, fractions, mass, count,
                                     surface_temperature=surface_temperature,
                                     density_estimate=density_estimate,
                                     parallel=parallel, progress=progress))  # fmt: skip
    target, impactor = bodies
    for name, value in IMPACT_COLLISION_DEFAULTS.items():
        collision_options.setdefault(name, value)
    scene = collision(target, impactor, impact_parameter=impact_parameter, velocity=velocity,
                      separation=separation, t_end=t_end, parallel=parallel,
                      density_estimate=density_estimate, **collision_options)  # fmt: skip
    scene.name = "moon-forming impact"
    scene.parameters.update({
        "eos": eos,
        "target_radius": target.radius,
        "impactor_radius": impactor.radius,
        "relaxation_wall_time": sum(float(b.relaxation.meta["wall_time_s"]) for b in bodies)
        * u.s,
    })  # fmt: skip
    scene.diagnostics.update({name: DISK_COLUMNS[name] for name in DISK_COLUMNS})
    return scene


def _disk(sim) -> dict:
    """The disk at the current state (computed once per step, for all its columns)."""
    cache = getattr(sim, "_disk_cache", None)
    key = (sim.steps, sim.t)
    if cache is None or cache[0] != key:
        p, units = sim.particles, sim.units
        gravity = sim.ctx.provider("potential")
        pot = None if gravity is None else gravity.output_fields(p)["potential"]
        remnant = bound_remnant(p, units.G, pot)
        radius = float(units.to_code(sim.scene.parameters["target_radius"], "length",
                                     "target_radius"))  # fmt: skip
        rho_s = float(units.to_code(MOON_DENSITY, "density", "satellite density"))
        cache = (key, disk_properties(p, units.G, remnant, radius, satellite_density=rho_s))
        sim._disk_cache = cache
    return cache[1]


def disk_mass_column(sim):
    """Disk mass (a diagnostics column of the impact scene)."""
    return sim.units.from_code_display(_disk(sim)["mass"], "mass")


def disk_angular_momentum_column(sim):
    """Disk angular momentum about the remnant."""
    return sim.units.from_code_display(_disk(sim)["angular_momentum"], "angular momentum")


def disk_iron_fraction_column(sim):
    """Iron mass fraction of the disk (NaN without a disk)."""
    return _disk(sim)["iron_fraction"]


def satellite_mass_column(sim):
    """Predicted satellite mass (Canup 2004, eq. 1)."""
    return sim.units.from_code_display(_disk(sim)["satellite_mass"], "mass")


#: The impact scene's diagnostics columns, by name (registered for checkpoints).
DISK_COLUMNS = {
    "disk_mass": disk_mass_column,
    "disk_angular_momentum": disk_angular_momentum_column,
    "disk_iron_fraction": disk_iron_fraction_column,
    "satellite_mass": satellite_mass_column,
}


def lunar_masses(q) -> float:
    """A mass in lunar masses (7.342e22 kg)."""
    return float(u.Quantity(q).to_value(u.kg) / 7.342e22)
