r"""Gas giant planets: polytropes in hydrostatic equilibrium, made of SPH particles.

A planet of mass :math:`M` and radius :math:`R` follows the Lane-Emden profile of index
:math:`n` (:mod:`sphastro.reference.lane_emden`; :math:`n = 1`, :math:`P = K\rho^2`, is
the classic model of Jupiter's interior). It is built in three steps:

1. **Placement.** A cubic lattice cut to a sphere gives ``n_particles`` equal-mass points
   sorted by radius; the point of rank :math:`k` is moved along its direction to the
   radius that encloses the mass fraction :math:`(k + 1/2)/N` of the polytrope (a
   *stretched lattice*), so the number density follows :math:`\rho(r)` smoothly from the
   start.
2. **Relaxation.** SPH with the barotropic :class:`~sphastro.eos.Polytrope` EOS
   (:math:`P = K\rho^\gamma` with the Lane-Emden :math:`K`), self-gravity softened with the
   SPH kernel at :math:`h`, and :class:`~sphastro.physics.Damping` settle the particles
   into the discrete equilibrium. Every ``check_every`` (in dynamical times) the
   relaxation records the RMS relative density error against Lane-Emden over
   :math:`r < 0.8R` and :math:`E_\mathrm{kin}/|E_\mathrm{pot}|`, and stops once both are
   below their tolerances.
3. **Adiabatic gas.** The relaxed planet evolves as an :class:`~sphastro.eos.IdealGas`
   of the same :math:`\gamma`, started with :math:`u = K\rho^{\gamma-1}/(\gamma-1)`, the
   polytrope's entropy, so that it stays in equilibrium but shocks heat it
   (:meth:`Planet.scene`).

Code units are :math:`R` and :math:`M` with :math:`G = 1`, so the time unit is the
dynamical time :math:`t_\mathrm{dyn} = \sqrt{R^3/(GM)}` (27.9 min for Jupiter).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import astropy.units as u
import numpy as np
from astropy.table import QTable

from ..budget import check_memory
from ..diagnostics import centre_of_mass
from ..eos import IdealGas, Polytrope
from ..outputs import Monitor
from ..particles import Particles, check_distinct_positions
from ..physics.damping import Damping
from ..physics.hydro import Hydrodynamics
from ..physics.self_gravity import SelfGravity
from ..reference import lane_emden
from ..simulation import Scene, Simulation
from ..units import UnitSystem, _convert
from .arguments import check_arguments

__all__ = ["Planet", "planet", "stretched_lattice", "default_tolerance", "PROFILE_RADIUS"]

#: Density errors are measured inside this fraction of the radius: outside it the SPH
#: density of the last kernel-width shell is biased low by the missing neighbours beyond
#: the vacuum surface (a resolution effect of every SPH surface, not of the equilibrium).
PROFILE_RADIUS = 0.8


def stretched_lattice(n_particles: int, profile: lane_emden.Polytrope) -> np.ndarray:
    """Positions (code units) of ``n_particles`` that sample the polytrope's density.

    A cubic lattice, offset by half a cell so no point sits at the centre, is cut to the
    ``n_particles`` points nearest the centre; the point of radius rank :math:`k` is moved
    radially to :math:`r_k` with :math:`M(<r_k)/M = (k + 1/2)/N`.
    """
    n = int(n_particles)
    side = int(math.ceil((6.0 * n / math.pi) ** (1.0 / 3.0))) + 2
    g = np.arange(-side, side) + 0.5
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    r = np.sqrt(np.sum(x**2, axis=1))
    # Ties in radius are broken by a fixed order, so the result is deterministic.
    order = np.lexsort((x[:, 2], x[:, 1], x[:, 0], r))[:n]
    x, r = x[order], r[order]
    q = (np.arange(n) + 0.5) / n
    r_new = profile.radius_of_mass_fraction(q)
    return x * (r_new / r)[:, None]


@dataclass
class Planet:
    """A relaxed polytropic planet: particles at rest at the origin, in code units.

    Attributes
    ----------
    particles : Particles
        Positions, velocities (zero), masses, smoothing lengths and internal energy
        :math:`u = K\\rho^{\\gamma-1}/(\\gamma-1)`; ``fields["density"]`` is the SPH density.
    units : UnitSystem
        Code units: length R, mass M, G = 1.
    mass, radius : Quantity
    polytropic_index : float
    K : Quantity
        Polytropic constant in SI.
    kernel : str
    relaxation : QTable
        One row per check: time (dynamical times and hours), RMS density error,
        :math:`E_\\mathrm{kin}/|E_\\mathrm{pot}|`, wall time.
    """

    particles: Particles
    units: UnitSystem
    mass: u.Quantity
    radius: u.Quantity
    polytropic_index: float
    K: u.Quantity
    kernel: str = "cubic"
    relaxation: QTable | None = None
    parameters: dict = field(default_factory=dict)

    @property
    def gamma(self) -> float:
        """:math:`\\gamma = 1 + 1/n`."""
        return 1.0 + 1.0 / self.polytropic_index

    @property
    def profile(self) -> lane_emden.Polytrope:
        """The Lane-Emden reference in code units (M = R = G = 1)."""
        return lane_emden.polytrope(1.0, 1.0, self.polytropic_index, 1.0)

    @property
    def dynamical_time(self) -> u.Quantity:
        """:math:`t_\\mathrm{dyn} = \\sqrt{R^3/(GM)}`, the code unit of time."""
        return (1.0 * self.units.time).to(u.h)

    def density_error(self, particles: Particles | None = None) -> float:
        """RMS relative error of the SPH density against Lane-Emden over r < 0.8 R.

        Radii are measured from the centre of mass.
        """
        return density_error(particles or self.particles, self.profile)

    def hydro(self, eos=None, **kwargs) -> Hydrodynamics:
        """The hydro module for this planet (ideal gas of the polytrope's gamma)."""
        return Hydrodynamics(eos or IdealGas(self.gamma), kernel=self.kernel, **kwargs)

    def write(self, path, *, overwrite: bool = True):
        """Write the planet as a SWIFT-style HDF5 snapshot (atomically); the planet's
        parameters go to the ``Parameters`` group under ``Planet:``, so that
        :meth:`read` can rebuild it."""
        from ..io.snapshots import write_snapshot

        meta = {
            "mass_kg": repr(float(self.mass.to_value(u.kg))),
            "radius_m": repr(float(self.radius.to_value(u.m))),
            "polytropic_index": repr(self.polytropic_index),
            "kernel": self.kernel,
            "K_SI": repr(float(self.K.value)),
        }
        if self.relaxation is not None:
            last = self.relaxation[-1]
            meta["relaxation_density_error"] = repr(float(last["density_error"]))
            meta["relaxation_time_dynamical"] = repr(float(last["time_dynamical"]))
        return write_snapshot(
            path,
            self.particles,
            self.units,
            parameters={"Planet": meta, "Build": dict(self.parameters)},
            fields={"density": self.particles.fields["density"]},
            overwrite=overwrite,
        )

    @classmethod
    def read(cls, path) -> Planet:
        """A planet written by :meth:`write` (see :func:`sphastro.io.read_snapshot`)."""
        from ..io.snapshots import read_snapshot

        snap = read_snapshot(path)
        par = snap.parameters
        try:
            mass = float(par["Planet:mass_kg"]) * u.kg
            radius = float(par["Planet:radius_m"]) * u.m
            n = float(par["Planet:polytropic_index"])
            kernel = par["Planet:kernel"]
            K = float(par["Planet:K_SI"])
        except (KeyError, ValueError) as exc:
            raise ValueError(f"{path}: not a planet snapshot (missing {exc})") from None
        particles = snap.to_particles()
        if "density" not in particles.fields:
            raise ValueError(f"{path}: the planet snapshot has no Densities")
        try:
            check_distinct_positions(particles)
        except ValueError as exc:
            raise ValueError(f"{path}: {exc}") from None
        # Code units M = R = G = 1, as built; the snapshot's own units are the same up to
        # the cgs round trip, so rescale exactly to them.
        units = UnitSystem(length=radius.to(u.R_jup), mass=mass.to(u.M_jup))
        particles = rescale_particles(particles, snap.units, units)
        gamma = 1.0 + 1.0 / n
        K = K * u.Pa / (u.kg / u.m**3) ** gamma
        params = {
            k.split(":", 1)[1]: _value_of(v) for k, v in par.items() if k.startswith("Build:")
        }
        return cls(
            particles, units, mass.to(u.M_jup), radius.to(u.R_jup), n, K, kernel, None, params
        )

    def scene(
        self,
        *,
        t_end: u.Quantity | None = None,
        opening_angle: float = 0.5,
        parallel: bool = True,
        **hydro_options,
    ) -> Scene:
        """The planet on its own, as an adiabatic ideal gas with self-gravity.

        Parameters
        ----------
        t_end : Quantity, optional
            Default end time.
        opening_angle : float
            Gravity tree opening angle.
        parallel : bool
        **hydro_options
            Further :class:`~sphastro.Hydrodynamics` parameters (``courant=0.3``).
        """
        physics = [self.hydro(parallel=parallel, **hydro_options),
                   planet_gravity(self.kernel, opening_angle, parallel)]  # fmt: skip
        return Scene(copy_particles(self.particles), physics, self.units, name="planet",
                     t_end=t_end, parameters=dict(self.parameters))  # fmt: skip

    def to_table(self) -> QTable:
        """The planet's particles as a QTable with units (see
        :meth:`sphastro.Particles.to_table`)."""
        return self.particles.to_table(self.units)


def _value_of(text: str):
    """A build parameter read back from a snapshot's text: a number, a Quantity (a
    number with a unit) or the text itself."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    try:
        q = u.Quantity(text)
    except (TypeError, ValueError):
        return text
    return q if q.unit != u.dimensionless_unscaled else float(q.value)


def copy_particles(p: Particles) -> Particles:
    """An independent copy of a particle set (arrays and fields)."""
    return Particles(
        p.positions.copy(),
        p.velocities.copy(),
        p.masses.copy(),
        p.internal_energy.copy(),
        None if p.smoothing_length is None else p.smoothing_length.copy(),
        p.ids.copy(),
        {k: v.copy() for k, v in p.fields.items()},
    )


def rescale_particles(p: Particles, old: UnitSystem, new: UnitSystem) -> Particles:
    """Particles in ``old`` code units re-expressed in ``new`` ones (one factor per
    quantity; of the fields only ``density`` and ``material_id`` are kept)."""

    def f(physical):
        return float((1.0 * old.unit_of(physical)).to_value(new.unit_of(physical)))

    fl = f("length")
    return Particles(
        p.positions * fl,
        p.velocities * f("velocity"),
        p.masses * f("mass"),
        p.internal_energy * f("specific energy"),
        p.smoothing_length * fl,
        p.ids,
        {
            k: v * (f("density") if k == "density" else 1)
            for k, v in p.fields.items()
            if k in ("density", "material_id")
        },
    )


def _radii(particles: Particles) -> np.ndarray:
    """Distances of the particles from their centre of mass."""
    centre, _ = centre_of_mass(particles)
    return np.sqrt(np.sum((particles.positions - centre) ** 2, axis=1))


def density_error(particles: Particles, profile: lane_emden.Polytrope) -> float:
    """RMS relative SPH density error against ``profile`` inside 0.8 R (code units)."""
    r = _radii(particles)
    inner = r < PROFILE_RADIUS * profile.radius
    ref = profile.density(r[inner])
    err = particles.fields["density"][inner] / ref - 1.0
    return float(np.sqrt(np.mean(err**2)))


def mass_radius(particles: Particles, fraction: float = 0.9) -> float:
    """Radius (from the centre of mass) enclosing ``fraction`` of the mass."""
    m = particles.masses
    r = _radii(particles)
    order = np.argsort(r)
    cum = np.cumsum(m[order]) / m.sum()
    return float(np.interp(fraction, cum, r[order]))


def planet(
    mass=1.0 * u.M_jup,
    radius=1.0 * u.R_jup,
    n_particles: int = 10_000,
    polytropic_index: float = 1.0,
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
) -> Planet:
    """Build and relax a polytropic planet.

    Parameters
    ----------
    mass, radius : Quantity
        Mass and radius (defaults: Jupiter).
    n_particles : int
        Number of equal-mass SPH particles (>= 100).
    polytropic_index : float
        n in :math:`P = K\\rho^{1+1/n}`, in (0, 5). 1 gives Jupiter's classic model.
    kernel : str
        SPH kernel.
    tolerance : float, optional
        Stop when the RMS density error inside 0.8 R is below this... By default
        :func:`default_tolerance` of ``n_particles``: the discrete SPH equilibrium has an
        error floor set by resolution (measured 6% at N = 600, 3.1% at 2000, 1.7% at 5000,
        1.15% at 10^4), so one fixed tolerance is either loose at high N or never met at
        low N.
    kinetic_tolerance : float
        ...and :math:`E_\\mathrm{kin}/|E_\\mathrm{pot}|` is below this.
    damping_time : float
        Damping time scale, in dynamical times :math:`\\sqrt{R^3/GM}`. 0.3 damps the
        fundamental radial mode (period about 2 t_dyn for n = 1) within a period.
    check_every, min_time, max_time : float
        Interval between checks, the shortest relaxation (the stretched lattice must
        first settle into the SPH equilibrium, which a check at t = 0 cannot see) and the
        longest (RuntimeError past it), in dynamical times.
    opening_angle : float
        Gravity tree opening angle.
    parallel : bool
        Threaded loops.
    progress : bool or None
        Progress bar (see :class:`~sphastro.Simulation`).

    Returns
    -------
    Planet

    Examples
    --------
    >>> import astropy.units as u
    >>> from sphastro.scenes import planet
    >>> jupiter = planet(1 * u.M_jup, 1 * u.R_jup, n_particles=2000)  # doctest: +SKIP
    >>> jupiter.relaxation["density_error"][-1]  # doctest: +SKIP
    """
    check_arguments("planet", locals())
    n = _count(n_particles, "n_particles", minimum=100)
    check_memory(n, "hydro_3d", "n_particles")
    if tolerance is None:
        tolerance = default_tolerance(n)
    if not polytropic_index < 5:  # the declaration's bound is closed
        raise ValueError(f"polytropic_index: must lie in (0, 5), got {polytropic_index!r}")
    for name, value, unit in (("mass", mass, u.kg), ("radius", radius, u.m)):
        if not isinstance(value, u.Quantity):
            raise u.UnitTypeError(
                f"{name}: expected a Quantity (e.g. 1 * u.M_jup, 1 * u.R_jup), got {value!r}"
            )
        q = _convert(value, unit, name, f"a {unit.physical_type} Quantity")
        if not np.isfinite(q) or q <= 0:
            raise ValueError(f"{name}: must be positive and finite, got {value}")
    units = UnitSystem(length=radius, mass=mass)
    scene, profile, eos = relaxation_scene(
        n, polytropic_index, units, kernel=kernel, opening_angle=opening_angle,
        damping_time=damping_time, parallel=parallel,
    )  # fmt: skip
    table = relax(
        scene,
        profile,
        tolerance=tolerance,
        kinetic_tolerance=kinetic_tolerance,
        check_every=check_every,
        min_time=min_time,
        max_time=max_time,
        progress=progress,
    )
    p = scene.particles
    # Back on the polytrope's adiabat at the relaxed density (damping and viscosity
    # heated the gas; the barotropic EOS ignored it).
    p.internal_energy[:] = eos.internal_energy(p.fields["density"])
    at_rest(p, keep=("density",))
    table.meta["damping_time_dynamical"] = damping_time
    params = {
        "mass": mass,
        "radius": radius,
        "n_particles": n,
        "polytropic_index": float(polytropic_index),
        "kernel": kernel,
        "K": eos.K_quantity,
        "relaxation_tolerance": tolerance,
    }
    return Planet(
        p, units, mass, radius, float(polytropic_index), eos.K_quantity, kernel, table, params
    )


def relaxation_scene(n: int, polytropic_index: float, units: UnitSystem, *,
                     kernel: str = "cubic", opening_angle: float = 0.5,
                     damping_time: float = 0.3, parallel: bool = True):  # fmt: skip
    """The scene :func:`planet` relaxes: ``n`` equal masses on the stretched lattice of the
    polytrope of index ``polytropic_index`` (radius and mass 1 in ``units``), h from the
    local Lane-Emden density, hydro, self-gravity and damping of ``damping_time``
    dynamical times. Returns ``(scene, profile, eos)``; ``benchmarks/memory.py``
    measures this scene's memory."""
    profile = lane_emden.polytrope(1.0, 1.0, polytropic_index, 1.0)
    eos = Polytrope(profile.K, profile.gamma, units=units)
    x = stretched_lattice(n, profile)
    r = np.sqrt(np.sum(x**2, axis=1))
    rho = profile.density(r)
    # h from the local Lane-Emden density: a close first guess for Newton-Raphson.
    h0 = Hydrodynamics(eos, kernel=kernel).eta_for(3) * (1.0 / n / np.maximum(rho, 1e-3)) ** (1 / 3)
    particles = Particles(
        x,
        np.zeros_like(x),
        masses=1.0 / n,
        internal_energy=eos.internal_energy(np.maximum(rho, 1e-12)),
        smoothing_length=h0,
    )
    physics = [Hydrodynamics(eos, kernel=kernel, parallel=parallel),
               planet_gravity(kernel, opening_angle, parallel),
               Damping(damping_time * units.time)]  # fmt: skip
    return Scene(particles, physics, units, name="planet relaxation"), profile, eos


def planet_gravity(kernel: str, opening_angle: float, parallel: bool) -> SelfGravity:
    """A planet's self-gravity: the tree, softened with the SPH kernel at h."""
    return SelfGravity(softening="smoothing_length", kernel=kernel,
                       opening_angle=opening_angle, parallel=parallel)  # fmt: skip


def at_rest(p: Particles, keep=("density",)) -> None:
    """A relaxed planet's particles at rest with their centre of mass at the origin,
    keeping only the fields named in ``keep`` (in place)."""
    p.velocities[:] = 0.0
    p.positions -= (p.masses[:, None] * p.positions).sum(0) / p.masses.sum()
    kept = {k: p.fields[k] for k in keep}
    p.fields.clear()
    p.fields.update(kept)


def relax(
    scene: Scene,
    profile: lane_emden.Polytrope,
    *,
    tolerance: float,
    kinetic_tolerance: float = 1e-5,
    check_every: float = 0.5,
    min_time: float = 2.0,
    max_time: float = 30.0,
    progress=None,
    error=None,
) -> QTable:
    r"""Relax a damped planet scene until it matches its Lane-Emden profile.

    The scene runs (one :meth:`Simulation.run <sphastro.Simulation.run>` with a
    :class:`~sphastro.outputs.Monitor`) until, at a check every ``check_every``
    dynamical times after ``min_time``, the RMS density error inside 0.8 R is below
    ``tolerance`` and :math:`E_\mathrm{kin}/|E_\mathrm{pot}|` below
    ``kinetic_tolerance``. Its particles are then the relaxed ones (in place).
    ``error(particles)``, if given, is the density error to use instead (a layered
    planet's, against its own profile; ``profile`` is then unused).

    Returns
    -------
    QTable
        One row per check (see :attr:`Planet.relaxation`).

    Raises
    ------
    RuntimeError
        If the tolerances are not met by ``max_time`` dynamical times.
    """
    sim = Simulation(scene, progress=progress)
    units = scene.units
    t_wall = _time.perf_counter()

    def check(sim):
        e = sim._energy_code()
        err = error(sim.particles) if error else density_error(sim.particles, profile)
        ratio = e["kinetic"] / abs(e["potential"])
        if err < tolerance and ratio < kinetic_tolerance and sim.t >= min_time * (1 - 1e-9):
            sim.stop("relaxed")
        return (sim.t, err, ratio, sim.steps, _time.perf_counter() - t_wall)

    monitor = Monitor(check, every=check_every * units.time)
    sim.run(max_time * units.time, outputs=[monitor])
    rows = monitor.values
    if sim.stop_reason is None:
        raise RuntimeError(
            f"planet: relaxation did not reach density error < {tolerance:g} and "
            f"E_kin/|E_pot| < {kinetic_tolerance:g} within {max_time:g} dynamical times "
            f"(last: {rows[-1][1]:.3g}, {rows[-1][2]:.3g}); raise max_time or n_particles"
        )
    t_dyn = (1.0 * units.time).to(u.h)
    return QTable(
        {
            "iteration": np.arange(len(rows)),
            "time": np.array([row[0] for row in rows]) * t_dyn,
            "time_dynamical": np.array([row[0] for row in rows]),
            "steps": np.array([row[3] for row in rows]),
            "density_error": np.array([row[1] for row in rows]),
            "kinetic_to_potential": np.array([row[2] for row in rows]),
            "wall_time": np.array([row[4] for row in rows]) * u.s,
        },
        meta={"tolerance": tolerance, "kinetic_tolerance": kinetic_tolerance},
    )


def default_tolerance(n_particles: int) -> float:
    r"""Default relaxation tolerance: :math:`0.015\,(10^4/N)^{2/3}`, at least 1.2%.

    The error floor of the relaxed SPH planet falls with the smoothing length,
    :math:`h \propto N^{-1/3}`, roughly as :math:`h^2`; this keeps a margin above the
    floor measured at every N (1.15% at 10^4, 1.7% at 5000, 3.1% at 2000, 6% at 600).
    """
    return max(0.012, 0.015 * (1e4 / n_particles) ** (2.0 / 3.0))


def _count(value, name: str, *, minimum: int) -> int:
    if isinstance(value, bool) or not float(value).is_integer() or value < minimum:
        raise ValueError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    return int(value)
