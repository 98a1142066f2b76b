r"""Layered planets of real materials, from WoMa's hydrostatic profiles.

WoMa (Ruiz-Bonilla et al. 2021, ``pip install "sphastro[planets]"``; GPL-3, imported
only here and only when called) solves the hydrostatic structure of a planet of
several layers, each of one material with its own temperature-density relation
(isothermal, adiabatic or fixed entropy). :func:`planet_from_woma` turns such a profile
into relaxed SPH particles, the way :func:`~sphastro.scenes.planet` turns a Lane-Emden
polytrope into them:

1. **Placement.** The stretched lattice of :func:`~sphastro.scenes.planets.stretched_lattice`
   moves the point of radius rank :math:`k` to the radius enclosing the mass fraction
   :math:`(k + 1/2)/N` of the profile; point k takes the material of the layer that
   holds that mass fraction, so each layer has its mass to within one particle.
2. **Relaxation.** SPH with each layer's own equation of state
   (:class:`~sphastro.eos.Materials`) evaluated *on the layer's profile*
   :math:`u(\rho)` (the entropy or temperature profile WoMa built it with), softened
   self-gravity and :class:`~sphastro.physics.Damping`, until the RMS density error
   against the profile (inside :math:`0.8R`, away from the layer boundaries) and
   :math:`E_\mathrm{kin}/|E_\mathrm{pot}|` are below their tolerances.
3. **The real material.** Each particle's u is set to its layer's :math:`u(\rho)` at
   its relaxed density; the planet then evolves with u as its own variable
   (:meth:`LayeredPlanet.scene`), so shocks heat it.

Code units are :math:`R` and :math:`M` with :math:`G = 1` (the time unit is the
dynamical time :math:`\sqrt{R^3/GM}`, 14 min for the Earth).

Layer boundaries: the SPH density of a particle within a kernel support of a density
jump is a kernel average across it (standard SPH), so the density error is measured
away from the boundaries; the docs page "Planetary matter" shows what it does there.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import astropy.units as u
import numpy as np
from astropy.table import QTable

from ..budget import check_memory
from ..eos import Materials, Tabulated, Tillotson, material_name
from ..particles import Particles
from ..physics.damping import Damping
from ..physics.hydro import Hydrodynamics
from ..simulation import Scene
from ..units import UnitSystem
from .planets import (
    PROFILE_RADIUS,
    _count,
    _radii,
    at_rest,
    copy_particles,
    planet_gravity,
    relax,
    stretched_lattice,
)

__all__ = ["LayeredPlanet", "WomaProfile", "planet_from_woma", "layered_planet",
           "material_eos"]  # fmt: skip


def material_eos(material_id: int, units=None):
    """sphastro's EOS for one of SWIFT's (and WoMa's) material ids (not the ideal gas,
    whose gamma an id does not give)."""
    try:
        name = material_name(material_id)
    except ValueError:
        name = None
    if name is None or name == "idg_def":
        raise ValueError(
            f"material_id: {int(material_id)} is not a material sphastro has (Tillotson "
            "100-104, HM80 200-202, SESAME-like 300-307, ANEOS 400-402)"
        )
    if name.startswith("Til_"):
        return Tillotson(name[4:], units=units)
    return Tabulated(name, units=units)


@dataclass
class WomaProfile:
    """A planet's radial profile (SI, increasing radius), as WoMa solved it.

    Attributes
    ----------
    r, m_enc, rho, u, P, T : ndarray
        Radius [m], enclosed mass [kg], density [kg/m^3], specific internal energy
        [J/kg], pressure [Pa] and temperature [K].
    material_id : ndarray of int
        Each point's material.
    layer_ids : tuple of int
        The layers' materials, from the centre out.
    layer_masses, layer_radii : ndarray
        Each layer's mass [kg] and outer radius [m].
    """

    r: np.ndarray
    m_enc: np.ndarray
    rho: np.ndarray
    u: np.ndarray
    P: np.ndarray
    T: np.ndarray
    material_id: np.ndarray
    layer_ids: tuple
    layer_masses: np.ndarray
    layer_radii: np.ndarray

    @classmethod
    def from_woma(cls, planet) -> WomaProfile:
        """The profile of a solved ``woma.Planet`` (any number of layers)."""
        try:
            r, m, rho = (np.asarray(getattr(planet, k), dtype=np.float64)
                         for k in ("A1_r", "A1_m_enc", "A1_rho"))  # fmt: skip
            e, p, t = (np.asarray(getattr(planet, k), dtype=np.float64)
                       for k in ("A1_u", "A1_P", "A1_T"))  # fmt: skip
            mat = np.asarray(planet.A1_mat_id, dtype=np.int64)
        except (AttributeError, TypeError):
            raise TypeError(
                f"woma_planet: expected a woma.Planet with its profile solved (e.g. after "
                f"gen_prof_L2_find_R_R1_given_M1_M2), got {planet!r}"
            ) from None
        if r.size < 10 or not np.all(np.isfinite(rho)) or not np.all(rho > 0):
            raise ValueError("woma_planet: the profile is empty or has non-positive densities")
        order = np.argsort(r)
        r, m, rho, e, p, t, mat = (a[order] for a in (r, m, rho, e, p, t, mat))
        # Each layer's last point (outwards): its material, outer radius and, from the
        # enclosed mass there, its mass.
        last = np.flatnonzero(np.diff(mat) != 0).tolist() + [mat.size - 1]
        ids = tuple(int(i) for i in mat[last])
        masses = np.diff(np.concatenate([[0.0], m[last]]))
        return cls(r, m, rho, e, p, t, mat, ids, masses, r[last].copy())

    @property
    def mass(self) -> float:
        return float(self.m_enc[-1])

    @property
    def radius(self) -> float:
        return float(self.r[-1])

    def radius_of_mass_fraction(self, q):
        """Radius [code units: R] enclosing the mass fraction ``q``."""
        m = np.concatenate([[0.0], self.m_enc]) / self.mass
        r = np.concatenate([[0.0], self.r]) / self.radius
        return np.interp(q, m, r)

    def density(self, r_code, units: UnitSystem, layer=None):
        """The profile's density at radii in code units, in code units; with ``layer``
        (each radius's layer index), that layer's density, held at its value at the
        layer's edge beyond it (the jump at a boundary then falls where the layers do,
        not at the radius of the lattice point nearest to it)."""
        rho_unit = float((1.0 * u.kg / u.m**3).to_value(units.unit_of("density")))
        r = np.asarray(r_code, dtype=np.float64) * self.radius
        if layer is None:
            return np.interp(r, self.r, self.rho) * rho_unit
        out = np.empty_like(r)
        layer = np.broadcast_to(layer, r.shape)
        for k, mid in enumerate(self.layer_ids):
            own, sel = layer == k, self.material_id == mid
            out[own] = np.interp(r[own], self.r[sel], self.rho[sel])
        return out * rho_unit

    def layer_of_mass_fraction(self, q) -> np.ndarray:
        """The layer index holding each mass fraction ``q``."""
        edges = np.cumsum(self.layer_masses)[:-1] / self.layer_masses.sum()
        return np.searchsorted(edges, q, side="right")

    def layer_profile(self, layer: int, units: UnitSystem):
        """(density, u) of one layer in code units, density increasing (its u(rho))."""
        sel = self.material_id == self.layer_ids[layer]
        rho_unit = float((1.0 * u.kg / u.m**3).to_value(units.unit_of("density")))
        u_unit = float((1.0 * u.J / u.kg).to_value(units.unit_of("specific energy")))
        rho, e = self.rho[sel] * rho_unit, self.u[sel] * u_unit
        rho, index = np.unique(rho, return_index=True)
        return rho, e[index]

    def table(self) -> QTable:
        """The layers: material, id, mass and outer radius."""
        return QTable({"material": [material_name(i) for i in self.layer_ids],
                       "material_id": np.array(self.layer_ids),
                       "mass": (self.layer_masses * u.kg).to(u.M_earth),
                       "outer_radius": (self.layer_radii * u.m).to(u.R_earth)})  # fmt: skip


@dataclass
class LayeredPlanet:
    """A relaxed layered planet: particles at rest at the origin, in code units.

    Attributes
    ----------
    particles : Particles
        Positions, velocities (zero), masses, smoothing lengths, internal energy (each
        layer's :math:`u(\\rho)` at the relaxed SPH density), ``fields["density"]`` and
        ``fields["material_id"]``.
    units : UnitSystem
        Code units: length R, mass M, G = 1.
    mass, radius : Quantity
    profile : WomaProfile
        The WoMa profile it samples (SI).
    eos : Materials
        Each layer's equation of state (at the particles' own u).
    kernel : str
    relaxation : QTable
        One row per check (as :attr:`sphastro.scenes.Planet.relaxation`).
    """

    particles: Particles
    units: UnitSystem
    mass: u.Quantity
    radius: u.Quantity
    profile: WomaProfile
    eos: Materials
    kernel: str = "cubic"
    relaxation: QTable | None = None
    parameters: dict = field(default_factory=dict)

    @property
    def dynamical_time(self) -> u.Quantity:
        """:math:`t_\\mathrm{dyn} = \\sqrt{R^3/(GM)}`, the code unit of time."""
        return (1.0 * self.units.time).to(u.h)

    @property
    def layers(self) -> QTable:
        """The layers of the profile (material, id, mass, outer radius)."""
        return self.profile.table()

    def density_error(self, particles: Particles | None = None) -> float:
        """RMS relative SPH density error against the profile over r < 0.8 R, away
        (by a kernel support) from layer boundaries; radii from the centre of mass."""
        return layered_density_error(particles or self.particles, self.profile, self.units,
                                     _support(self.kernel))  # fmt: skip

    def structure(self, particles: Particles | None = None) -> dict:
        """How well particles (default: the planet's own) keep the profile.

        Returns
        -------
        dict
            ``density_error`` (:meth:`density_error`); ``radius_error``, the relative
            error of the radius enclosing 90% of the mass (as the polytropes' radius);
            ``surface_radius_error``, the same at 99%; ``boundary_shift``, the largest
            relative error of the radius enclosing each inner layer's mass fraction
            :math:`\\pm 0.01` (where the layers meet: standard SPH leaves a gap there);
            ``core_mass_fraction_error``, the relative error of the innermost material's
            mass fraction; ``inner_layer_mixing``, the fraction of the
            innermost material's mass outside its layer's radius in the profile.
        """
        p = particles or self.particles
        prof = self.profile
        edges = np.cumsum(prof.layer_masses)[:-1] / prof.mass
        # 1% of the mass inside and outside each boundary: where the layers meet.
        shifts = [abs(radius_error(p, prof, q + dq)) for q in edges for dq in (-0.01, 0.01)]
        ids = p.fields["material_id"]
        core = ids == prof.layer_ids[0]
        frac = float(p.masses[core].sum() / p.masses.sum())
        outside = _radii(p)[core] > prof.layer_radii[0] / prof.radius
        return {
            "density_error": self.density_error(p),
            "radius_error": radius_error(p, prof, 0.9),
            "surface_radius_error": radius_error(p, prof, 0.99),
            "boundary_shift": max(shifts) if shifts else 0.0,
            "core_mass_fraction_error": frac / (prof.layer_masses[0] / prof.mass) - 1.0,
            "inner_layer_mixing": float(p.masses[core][outside].sum() / p.masses[core].sum()),
        }

    def material_mass_fraction(self, material_id: int) -> float:
        """Mass fraction of the particles of one material."""
        p = self.particles
        return float(p.masses[p.fields["material_id"] == material_id].sum() / p.masses.sum())

    def hydro(self, eos=None, **kwargs) -> Hydrodynamics:
        """The hydro module for this planet (its materials, at the particles' own u)."""
        return Hydrodynamics(eos or self.eos, kernel=self.kernel, **kwargs)

    def scene(self, *, t_end=None, opening_angle: float = 0.5, parallel: bool = True,
              **hydro_options) -> Scene:  # fmt: skip
        """The planet on its own, with hydrodynamics and self-gravity.

        Parameters
        ----------
        t_end : Quantity, optional
        opening_angle : float
            Gravity tree opening angle.
        parallel : bool
        **hydro_options
            Further :class:`~sphastro.Hydrodynamics` parameters.
        """
        physics = [self.hydro(parallel=parallel, **hydro_options),
                   planet_gravity(self.kernel, opening_angle, parallel)]  # fmt: skip
        return Scene(copy_particles(self.particles), physics, self.units, name="planet",
                     t_end=t_end, parameters=dict(self.parameters))  # fmt: skip

    def to_table(self) -> QTable:
        """The planet's particles as a QTable with units (material ids included)."""
        return self.particles.to_table(self.units)

    def write(self, path, *, overwrite: bool = True):
        """Write the particles as a SWIFT-style snapshot (with ``MaterialIDs``) and the
        WoMa profile beside it as ``<stem>_profile.ecsv`` (both atomically)."""
        from pathlib import Path

        from ..io.snapshots import write_snapshot
        from ..io.tables import write_table

        path = Path(path)
        meta = {k: str(v) for k, v in self.parameters.items()}
        out = write_snapshot(path, self.particles, self.units,
                             parameters={"LayeredPlanet": meta},
                             fields={"density": self.particles.fields["density"],
                                     "material_id": self.particles.fields["material_id"]},
                             overwrite=overwrite)  # fmt: skip
        prof = self.profile
        table = QTable({"radius": prof.r * u.m, "enclosed_mass": prof.m_enc * u.kg,
                        "density": prof.rho * u.kg / u.m**3,
                        "internal_energy": prof.u * u.J / u.kg, "pressure": prof.P * u.Pa,
                        "temperature": prof.T * u.K, "material_id": prof.material_id},
                       meta={"layers": [int(i) for i in prof.layer_ids]})  # fmt: skip
        write_table(table, path.with_name(path.stem + "_profile.ecsv"))
        return out


def _support(kernel: str) -> float:
    from ..core import kernels

    return float(kernels.KERNEL_SUPPORT[kernels.kernel_id(kernel)])


def layered_density_error(particles: Particles, profile: WomaProfile, units: UnitSystem,
                          kappa: float) -> float:  # fmt: skip
    """RMS relative SPH density error against a layered profile (code units), over
    r < 0.8 R and farther than kappa h from every layer boundary (over all of r < 0.8 R
    in a body so coarse that no particle is that far from a boundary)."""
    r = _radii(particles)
    h = particles.smoothing_length
    inner = r < PROFILE_RADIUS
    keep = inner.copy()
    for boundary in profile.layer_radii[:-1] / profile.radius:
        keep &= np.abs(r - boundary) > kappa * h
    if not keep.any():  # a body so coarse that every particle is near a boundary
        keep = inner
    ref = profile.density(r[keep], units)
    err = particles.fields["density"][keep] / ref - 1.0
    return float(np.sqrt(np.mean(err**2)))


def radius_error(particles: Particles, profile: WomaProfile, fraction: float = 0.9) -> float:
    """Relative difference between the radius enclosing ``fraction`` of the particles'
    mass (each particle's mass centred on its radius) and that of the profile."""
    m = particles.masses
    r = _radii(particles)
    order = np.argsort(r)
    cum = (np.cumsum(m[order]) - 0.5 * m[order]) / m.sum()
    r_sph = np.interp(fraction, cum, r[order])
    return float(r_sph / profile.radius_of_mass_fraction(fraction) - 1.0)


def planet_from_woma(
    woma_planet,
    n_particles: int = 10_000,
    *,
    kernel: str = "cubic",
    tolerance: float | None = None,
    kinetic_tolerance: float = 1e-5,
    damping_time: float = 0.3,
    check_every: float = 0.5,
    min_time: float = 2.0,
    max_time: float = 30.0,
    opening_angle: float = 0.5,
    parallel: bool = True,
    progress=None,
    density_estimate: str = "summation",
) -> LayeredPlanet:
    """Relaxed SPH particles of a layered WoMa planet (see the module notes).

    Parameters
    ----------
    woma_planet : woma.Planet or WomaProfile
        A planet whose profile WoMa has solved, any number of layers of Tillotson,
        HM80, SESAME-like or ANEOS materials.
    n_particles : int
        Number of equal-mass particles (>= 100).
    kernel : str
    tolerance : float, optional
        Stop when the RMS density error (:meth:`LayeredPlanet.density_error`) is below
        it... By default :func:`~sphastro.scenes.planets.default_tolerance` of
        ``n_particles`` plus 1%: the discrete equilibrium's error floor is that of a
        polytrope at this N, plus the profile's own steeper gradients.
    kinetic_tolerance, damping_time, check_every, min_time, max_time, opening_angle
        As :func:`~sphastro.scenes.planet` (times in dynamical times).
    parallel, progress
    density_estimate : {"summation", "evolved"}
        The relaxation's density (:class:`~sphastro.Hydrodynamics`): ``"evolved"``
        starts each particle at the profile's density of its own layer, so the jump
        at a layer boundary stays a jump; pass the same to :meth:`LayeredPlanet.scene`
        or :func:`~sphastro.scenes.collision` to keep it. The evolved density is tied
        to the particles only through the continuity equation, and the rearrangement
        of the lattice leaves it a few percent off the profile (measured: 6% at 2000
        particles), so without a ``tolerance`` its relaxation stops on the kinetic
        criterion alone.

    Returns
    -------
    LayeredPlanet
    """
    from .planets import default_tolerance

    profile = woma_planet if isinstance(woma_planet, WomaProfile) else (
        WomaProfile.from_woma(woma_planet))  # fmt: skip
    n = _count(n_particles, "n_particles", minimum=100)
    check_memory(n, "hydro_3d", "n_particles")
    if tolerance is None:
        # An evolved density's error is not the equilibrium's (see above): no gate.
        tolerance = np.inf if density_estimate == "evolved" else default_tolerance(n) + 0.01
    units = UnitSystem(length=profile.radius * u.m, mass=profile.mass * u.kg)
    members = [material_eos(i, units) for i in profile.layer_ids]
    if len(set(profile.layer_ids)) != len(profile.layer_ids):
        raise ValueError(f"woma_planet: a material appears in two layers {profile.layer_ids}")
    layer_profiles = {mid: profile.layer_profile(k, units)
                      for k, mid in enumerate(profile.layer_ids)}  # fmt: skip
    relax_eos = Materials(members, profiles=layer_profiles)

    x = stretched_lattice(n, profile)
    r = np.sqrt(np.sum(x**2, axis=1))
    q = (np.arange(n) + 0.5) / n
    layer = profile.layer_of_mass_fraction(q)
    ids = np.asarray(profile.layer_ids, dtype=np.int64)[layer]
    rho = profile.density(r, units)
    u_unit = float((1.0 * u.J / u.kg).to_value(units.unit_of("specific energy")))
    e = np.interp(r * profile.radius, profile.r, profile.u) * u_unit
    hydro = Hydrodynamics(relax_eos, kernel=kernel, parallel=parallel,
                          density_estimate=density_estimate)  # fmt: skip
    h0 = hydro.eta_for(3) * (1.0 / n / rho) ** (1.0 / 3.0)
    fields = {"material_id": ids}
    if hydro.evolved_density:
        fields["density"] = profile.density(r, units, layer)
    particles = Particles(x, np.zeros_like(x), masses=1.0 / n, internal_energy=e,
                          smoothing_length=h0, fields=fields)  # fmt: skip
    physics = [hydro, planet_gravity(kernel, opening_angle, parallel),
               Damping(damping_time * units.time)]  # fmt: skip
    scene = Scene(particles, physics, units, name="layered planet relaxation")
    kappa = _support(kernel)
    t_wall = _time.perf_counter()
    table = relax(
        scene, None, tolerance=tolerance, kinetic_tolerance=kinetic_tolerance,
        check_every=check_every, min_time=min_time, max_time=max_time, progress=progress,
        error=lambda p: layered_density_error(p, profile, units, kappa),
    )  # fmt: skip
    p = scene.particles
    # Each layer back on its profile's u at the relaxed density.
    for mid in profile.layer_ids:
        sel = p.fields["material_id"] == mid
        lr, lu = layer_profiles[mid]
        p.internal_energy[sel] = np.interp(np.log(p.fields["density"][sel]), np.log(lr), lu)
    at_rest(p, keep=("density", "material_id"))
    table.meta["damping_time_dynamical"] = damping_time
    table.meta["wall_time_s"] = _time.perf_counter() - t_wall
    params = {
        "mass": (profile.mass * u.kg).to(u.M_earth),
        "radius": (profile.radius * u.m).to(u.R_earth),
        "n_particles": n,
        "materials": ",".join(material_name(i) for i in profile.layer_ids),
        "layer_masses": ",".join(f"{m:.6g}" for m in profile.layer_masses / profile.mass),
        "kernel": kernel,
        "relaxation_tolerance": tolerance,
    }
    return LayeredPlanet(p, units, params["mass"], params["radius"], profile,
                         Materials(members), kernel, table, params)  # fmt: skip


def layered_planet(
    materials,
    mass_fractions,
    mass=0.887 * u.M_earth,
    n_particles: int = 10_000,
    *,
    surface_pressure=1e5 * u.Pa,
    surface_temperature=2000 * u.K,
    temperature_profile: str | list = "power=0",
    num_prof: int = 1000,
    **relax_options,
) -> LayeredPlanet:
    """Build a layered planet with WoMa and relax it (:func:`planet_from_woma`).

    Parameters
    ----------
    materials : sequence of str
        WoMa/SWIFT material names, from the centre out (``["Til_iron",
        "Til_granite"]``, ``["ANEOS_iron", "ANEOS_forsterite"]``, ``["HM80_rock",
        "HM80_HHe"]``); one to three layers.
    mass_fractions : sequence of float
        Each layer's fraction of the mass (summing to 1).
    mass : Quantity
        Total mass.
    n_particles : int
    surface_pressure, surface_temperature : Quantity
    temperature_profile : str or list of str
        WoMa's temperature-density relation of each layer (``"power=0"``: isothermal;
        ``"adiabatic"``; ``"entropy=s"``).
    num_prof : int
        WoMa's number of profile steps.
    **relax_options
        Passed to :func:`planet_from_woma`.
    """
    profile = woma_profile(materials, mass_fractions, mass,
                           surface_pressure=surface_pressure,
                           surface_temperature=surface_temperature,
                           temperature_profile=temperature_profile,
                           num_prof=num_prof)  # fmt: skip
    return planet_from_woma(profile, n_particles, **relax_options)


def woma_profile(materials, mass_fractions, mass, *, surface_pressure=1e5 * u.Pa,
                 surface_temperature=2000 * u.K, temperature_profile="power=0",
                 num_prof: int = 1000) -> WomaProfile:  # fmt: skip
    """Solve a layered planet's hydrostatic profile with WoMa (see :func:`layered_planet`).

    One layer: WoMa's bisection below the radius of the planet uncompressed (at its
    surface density; doubled where WoMa finds it too small). Two layers: WoMa's
    bisection below the radius of the planet made all of the outer material, its lower
    end lowered until WoMa's radius lies inside the bracket.
    """
    from ..units import _convert

    materials = list(materials)
    fractions = np.asarray(mass_fractions, dtype=np.float64)
    if not 1 <= len(materials) <= 3 or fractions.shape != (len(materials),):
        raise ValueError(
            f"mass_fractions: expected one fraction for each of 1-3 materials, got "
            f"{len(materials)} materials and {fractions.tolist()}"
        )
    if np.any(fractions <= 0) or not math.isclose(fractions.sum(), 1.0, rel_tol=1e-9):
        raise ValueError(f"mass_fractions: must be positive and sum to 1, got {fractions}")
    m = _convert(mass, u.kg, "mass", "a mass Quantity")
    p_s = _convert(surface_pressure, u.Pa, "surface_pressure", "a pressure Quantity")
    t_s = _convert(surface_temperature, u.K, "surface_temperature", "a temperature Quantity")
    for name, v in (("mass", m), ("surface_pressure", p_s), ("surface_temperature", t_s)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name}: must be positive and finite, got {v}")
    types = [temperature_profile] * len(materials) if isinstance(temperature_profile, str) \
        else list(temperature_profile)  # fmt: skip
    try:
        import woma
    except ImportError:
        raise ImportError(
            "layered_planet needs WoMa (GPL-3): pip install 'sphastro[planets]'"
        ) from None
    from woma.misc import glob_vars

    unknown = [name for name in materials if name not in glob_vars.Di_mat_id]
    if unknown:
        raise ValueError(f"materials: unknown {unknown}; WoMa's are {sorted(glob_vars.Di_mat_id)}")
    for name in materials:
        material_eos(glob_vars.Di_mat_id[name])  # sphastro has it (raises otherwise)
    layer_masses = list(fractions * m)
    woma.load_eos_tables(materials)

    def new_planet(mats, masses):
        kinds = [types[materials.index(name)] for name in mats]
        return woma.Planet(A1_mat_layer=mats, A1_T_rho_type=kinds, P_s=p_s,
                           T_s=t_s, M=sum(masses), A1_M_layer=masses, num_prof=num_prof,
                           verbosity=0)  # fmt: skip

    def one_layer(name):
        # The planet at its surface density is an upper bound on R where the table
        # gives that density; where it does not (a rock table clamped at low T), WoMa
        # says so and the bound doubles.
        r_max = 1.05 * _uncompressed_radius([name], [m], p_s, t_s)
        for _attempt in range(12):
            planet = new_planet([name], [m])
            try:
                planet.gen_prof_L1_find_R_given_M(R_max=r_max, verbosity=0)
                return planet
            except ValueError as exc:
                if "increase R_max" not in str(exc):
                    raise
                r_max *= 2.0
        raise RuntimeError(f"woma: no one-layer {name} planet below R = {r_max:.3g} m")

    if len(materials) == 1:
        return WomaProfile.from_woma(one_layer(materials[0]))
    if len(materials) == 3:
        raise ValueError(
            "materials: WoMa finds the radii of one or two layers given their masses; for "
            "three, solve a woma.Planet yourself and pass it to planet_from_woma"
        )
    # A denser core makes the planet smaller than one all of the outer material, so R
    # lies below that radius. WoMa bisects R in [R_min, R_max] and needs both ends to
    # admit the two layers: R_min is lowered from just below it until WoMa's R lies
    # inside (not at R_min); an R_min too low to admit them is raised half way back.
    hi = 0.999 * one_layer(materials[1]).R
    good, bad, last = hi, None, None
    lo = 0.85 * hi
    for _attempt in range(40):
        planet = new_planet(materials, layer_masses)
        try:
            planet.gen_prof_L2_find_R_R1_given_M1_M2(R_min=lo, R_max=hi, verbosity=0)
            return WomaProfile.from_woma(planet)
        except ValueError as exc:
            last = exc
            text = str(exc)
        if "build a planet with R=R_min" in text:  # no two-layer planet that small
            bad = lo
        elif "tends to R_min" in text:  # WoMa's R sits at R_min: R lies lower
            good = lo
        else:  # at or beyond R_max: the outer material's radius is no upper bound
            break
        lo = good - 0.1 * hi if bad is None else 0.5 * (bad + good)
    raise RuntimeError(f"woma: could not solve the two-layer profile ({last})")


def _uncompressed_radius(materials, layer_masses, p_s: float, t_s: float) -> float:
    """Radius [m] of the planet with each layer at its density at the surface conditions
    (an upper bound: the interior is compressed)."""
    from woma.eos import eos
    from woma.misc import glob_vars

    volume = 0.0
    for name, mass in zip(materials, layer_masses, strict=True):
        rho = eos.rho_P_T(p_s, t_s, glob_vars.Di_mat_id[name])
        volume += mass / max(rho, 1e-3)
    return (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)
