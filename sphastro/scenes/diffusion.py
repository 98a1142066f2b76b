r"""Decaying waves with analytic decay rates: tests of viscosity and heat conduction.

Both scenes are a periodic lattice of equal-mass particles in uniform gas, one wavelength
long along x, with a single Fourier mode that an explicit diffusion term damps at an
exactly known rate:

- :func:`shear_wave` (2D): :math:`v_y = A\sin(kx)`. The flow is divergence-free and the
  pressure uniform, so only the shear viscosity acts:
  :math:`\partial_t v_y = \nu\,\partial_x^2 v_y`, i.e. :math:`A(t) = A e^{-\nu k^2 t}`.
- :func:`temperature_wave` (1D or 2D): :math:`u = u_0 + A\sin(kx)`, decaying as
  :math:`A e^{-\kappa k^2 t}`.

On a lattice a Fourier mode is an eigenvector of every translation-invariant linear SPH
operator, so the measured rate is the discrete operator's own: the difference from the
analytic rate is the discretisation error, with no initial transient to wait out.

**The hydro module is on** (it supplies densities and neighbours) with no artificial
dissipation: ``ArtificialViscosity(alpha_max=0, alpha_min=0, conductivity=0,
switch="none")``. Otherwise artificial viscosity, which acts on shearing pairs that
approach each other, would add :math:`\nu_\mathrm{AV} \sim \alpha c_s h` to the shear
wave, and artificial conductivity would diffuse the temperature wave.

**Lattice elasticity.** SPH pressure forces on a lattice are central pair forces, and a
lattice of them resists shear like a crystal: without viscosity the shear wave oscillates
at a transverse speed :math:`c_t = 0.147\,c_s` (cubic spline, :math:`h = 1.2\,\Delta x`)
or grows slowly (quintic at :math:`h = \Delta x`, where the square lattice is
shear-unstable). The defaults (:math:`\nu = 1`, :math:`c_s = 1`, :math:`k = 2\pi`) make
viscosity dominate, :math:`\nu k / c_s = 2\pi`, so this changes the rate by
:math:`(c_t/\nu k)^2 \approx 5\times10^{-4}`.

**Coupling to sound.** A temperature wave in uniform density is also a pressure wave.
When conduction is fast compared with sound crossing, :math:`\kappa k \gg c_s`, the gas has
no time to move and the mode decays at :math:`\kappa k^2`; the linearised equations give a
thermal-mode rate lower by a fraction :math:`(1 - 1/\gamma)(c_s/\kappa k)^2`
(recorded in the scene parameters as ``acoustic_bias``; :math:`10^{-4}` with the
defaults). In the opposite limit the mode is isobaric and decays at :math:`\kappa k^2 /
\gamma`, which is not what this scene tests.

**Kernel.** The scenes default to the quintic spline. On a lattice the SPH sums that
normalise the conduction operator match their continuum values only approximately, by an
amount set by :math:`h/\Delta x`: with the cubic spline the conduction rate plateaus about
1% off at every resolution, while with the quintic it converges to a few :math:`10^{-4}`
(the shear-wave rate converges with both; see :doc:`/navier_stokes`).

Arguments are plain floats (code units) with the default dimensionless unit system, or
astropy Quantities with ``units=UnitSystem(...)``: then every dimensional argument must be
a Quantity, converted once here (the diffusion coefficients are passed on as Quantities
and converted by their module at set-up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..eos import IdealGas
from ..outputs import Monitor
from ..parameters import REQUIRED, Parameter
from ..particles import Box, Particles
from ..physics.hydro import ArtificialViscosity, Hydrodynamics
from ..physics.navier_stokes import HeatConduction, Viscosity
from ..simulation import Scene, Simulation
from ..units import UnitSystem

__all__ = [
    "shear_wave",
    "temperature_wave",
    "mode_amplitude",
    "measure_decay",
    "DecayFit",
    "no_artificial_dissipation",
]

_DENSITY = {1: "linear density", 2: "surface density", 3: "density"}


def no_artificial_dissipation() -> ArtificialViscosity:
    """Artificial viscosity and conductivity switched off, so that only the physical
    terms dissipate."""
    return ArtificialViscosity(alpha_max=0.0, alpha_min=0.0, conductivity=0.0, switch="none")


def _count(value, name: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise ValueError(f"{name}: must be an integer >= {least}, got {value!r}")
    return int(value)


def _positive(units: UnitSystem, value, physical: str, name: str) -> float:
    """A positive builder argument in code units, by the one rule of
    :mod:`sphastro.parameters` (a Quantity; a plain number in a dimensionless scene)."""
    spec = Parameter(name, physical, REQUIRED, minimum=0, strict=True)
    return float(spec.to_code(spec.check(value, ""), units, ""))


def _lattice(n: int, rows: int, dim: int, spacing: float) -> np.ndarray:
    g = (np.arange(n) + 0.5) * spacing
    if dim == 1:
        return g[:, None]
    gy = (np.arange(rows) + 0.5) * spacing
    return np.stack(np.meshgrid(g, gy, indexing="ij"), -1).reshape(-1, 2)


def _hydro(gamma, kernel, eta, parallel, dim, rows) -> Hydrodynamics:
    hydro = Hydrodynamics(IdealGas(gamma), kernel=kernel, eta=eta,
                          viscosity=no_artificial_dissipation(), parallel=parallel)  # fmt: skip
    if dim > 1:
        # The periodic width must hold two search radii, kappa h (1 + skin), with room for
        # the 1.5x widening of a neighbour-list rebuild.
        need = math.ceil(2 * 1.5 * hydro.kappa * hydro.eta_for(dim) * (1 + hydro.skin))
        if rows < need:
            raise ValueError(
                f"rows: the periodic box must be at least {need} particles wide for the "
                f"{kernel} kernel, got {rows}"
            )
    return hydro


def shear_wave(
    n_per_wavelength: int = 64,
    *,
    rows: int = 12,
    wavelength=1.0,
    density=1.0,
    sound_speed=1.0,
    amplitude=1e-3,
    kinematic=1.0,
    bulk=0.0,
    gamma: float = 5.0 / 3.0,
    kernel: str = "quintic",
    eta: float | None = None,
    t_end=None,
    units: UnitSystem | None = None,
    parallel: bool = True,
) -> Scene:
    r"""A decaying shear wave :math:`v_y = A\sin(kx)` in a 2D periodic box.

    Parameters
    ----------
    n_per_wavelength : int
        Particles per wavelength along x (the resolution).
    rows : int
        Particles across the periodic width along y (the flow does not depend on y; the
        width only has to hold the kernel).
    wavelength : float or Quantity
        :math:`\lambda = 2\pi/k`, the box length along x.
    density : float or Quantity
        Surface density (2D).
    sound_speed : float or Quantity
        Adiabatic sound speed of the uniform gas (sets :math:`u_0`).
    amplitude : float or Quantity
        :math:`A`, a velocity; keep :math:`A \ll c_s` (linear) and :math:`A t \ll
        \Delta x` (the lattice columns barely slide).
    kinematic, bulk : float or Quantity
        Kinematic shear and bulk viscosity, passed to :class:`~sphastro.physics.Viscosity`.
    gamma, kernel, eta, parallel
        Passed to :class:`~sphastro.physics.Hydrodynamics`.
    t_end : float or Quantity, optional
        End time; default one e-folding time :math:`1/(\nu k^2)`.
    units : UnitSystem, optional
        Dimensionless by default.

    Returns
    -------
    Scene
        Physics: hydrodynamics (no artificial dissipation), viscosity. Its parameters hold
        ``wavenumber``, ``decay_rate`` (:math:`\nu k^2`, code units) and ``mode_field``.
    """
    units = UnitSystem.dimensionless() if units is None else units
    n = _count(n_per_wavelength, "n_per_wavelength", 8)
    rows = _count(rows, "rows", 1)
    lam = _positive(units, wavelength, "length", "wavelength")
    rho = _positive(units, density, _DENSITY[2], "density")
    cs = _positive(units, sound_speed, "velocity", "sound_speed")
    amp = float(units.to_code(amplitude, "velocity", "amplitude"))
    viscosity = Viscosity(kinematic, bulk)
    nu = float(units.to_code(kinematic, "kinematic viscosity", "kinematic"))
    hydro = _hydro(gamma, kernel, eta, parallel, 2, rows)
    dx = lam / n
    k = 2.0 * math.pi / lam
    x = _lattice(n, rows, 2, dx)
    v = np.zeros_like(x)
    v[:, 1] = amp * np.sin(k * x[:, 0])
    u0 = cs * cs / (hydro.eos.gamma * (hydro.eos.gamma - 1.0))
    particles = Particles(x, v, masses=rho * dx * dx, internal_energy=u0,
                          smoothing_length=hydro.eta_for(2) * dx)  # fmt: skip
    rate = nu * k * k
    t_end = _end_time(units, t_end, rate)
    return Scene(
        particles=particles,
        physics=[hydro, viscosity],
        units=units,
        box=Box.periodic_box([0.0, 0.0], [lam, rows * dx]),
        name="shear_wave",
        t_end=t_end,
        parameters={
            "n_per_wavelength": n,
            "rows": rows,
            "wavelength": lam,
            "wavenumber": k,
            "density": rho,
            "sound_speed": cs,
            "amplitude": amp,
            "kinematic_viscosity": nu,
            "decay_rate": rate,
            "mode_field": "velocity_y",
            "gamma": hydro.eos.gamma,
            "kernel": kernel,
            "t_end": t_end,
        },
    )


def temperature_wave(
    n_per_wavelength: int = 64,
    *,
    dim: int = 1,
    rows: int = 12,
    wavelength=1.0,
    density=1.0,
    internal_energy=0.01,
    amplitude=1e-3,
    diffusivity=1.0,
    gamma: float = 5.0 / 3.0,
    kernel: str = "quintic",
    eta: float | None = None,
    t_end=None,
    units: UnitSystem | None = None,
    parallel: bool = True,
) -> Scene:
    r"""A decaying temperature perturbation :math:`u = u_0 + A\sin(kx)` in 1D or 2D.

    Parameters
    ----------
    n_per_wavelength : int
        Particles per wavelength along x.
    dim : {1, 2}
    rows : int
        Particles across the periodic width along y (2D only).
    wavelength : float or Quantity
    density : float or Quantity
        Linear (1D) or surface (2D) density.
    internal_energy : float or Quantity
        :math:`u_0`, a specific energy.
    amplitude : float or Quantity
        :math:`A`, a specific energy, :math:`|A| < u_0`.
    diffusivity : float or Quantity
        Thermal diffusivity, passed to :class:`~sphastro.physics.HeatConduction`. The
        defaults give :math:`c_s/(\kappa k) = 0.017`: conduction outruns sound (see the
        module notes).
    gamma, kernel, eta, parallel
        Passed to :class:`~sphastro.physics.Hydrodynamics`.
    t_end : float or Quantity, optional
        End time; default one e-folding time :math:`1/(\kappa k^2)`.
    units : UnitSystem, optional
        Dimensionless by default.

    Returns
    -------
    Scene
        Physics: hydrodynamics (no artificial dissipation), heat conduction. Parameters
        hold ``wavenumber``, ``decay_rate`` (:math:`\kappa k^2`), ``acoustic_bias`` and
        ``mode_field``.
    """
    if dim not in (1, 2):
        raise ValueError(f"dim: must be 1 or 2, got {dim!r}")
    units = UnitSystem.dimensionless() if units is None else units
    n = _count(n_per_wavelength, "n_per_wavelength", 8)
    rows = _count(rows, "rows", 1)
    lam = _positive(units, wavelength, "length", "wavelength")
    rho = _positive(units, density, _DENSITY[dim], "density")
    u0 = _positive(units, internal_energy, "specific energy", "internal_energy")
    amp = float(units.to_code(amplitude, "specific energy", "amplitude"))
    if abs(amp) >= u0:
        raise ValueError(f"amplitude: |A| must be below internal_energy, got {amplitude!r}")
    conduction = HeatConduction(diffusivity)
    kappa = float(units.to_code(diffusivity, "diffusivity", "diffusivity"))
    hydro = _hydro(gamma, kernel, eta, parallel, dim, rows)
    dx = lam / n
    k = 2.0 * math.pi / lam
    x = _lattice(n, rows, dim, dx)
    u = u0 + amp * np.sin(k * x[:, 0])
    particles = Particles(x, np.zeros_like(x), masses=rho * dx**dim, internal_energy=u,
                          smoothing_length=hydro.eta_for(dim) * dx)  # fmt: skip
    rate = kappa * k * k
    t_end = _end_time(units, t_end, rate)
    g = hydro.eos.gamma
    cs = math.sqrt(g * (g - 1.0) * u0)
    bias = (1.0 - 1.0 / g) * (cs / (kappa * k)) ** 2 if kappa > 0 else math.inf
    size = [lam] if dim == 1 else [lam, rows * dx]
    return Scene(
        particles=particles,
        physics=[hydro, conduction],
        units=units,
        box=Box.periodic_box(np.zeros(dim), size),
        name=f"temperature_wave_{dim}d",
        t_end=t_end,
        parameters={
            "dim": dim,
            "n_per_wavelength": n,
            "rows": rows if dim > 1 else 1,
            "wavelength": lam,
            "wavenumber": k,
            "density": rho,
            "internal_energy": u0,
            "amplitude": amp,
            "diffusivity": kappa,
            "decay_rate": rate,
            "sound_speed": cs,
            "acoustic_bias": bias,
            "mode_field": "internal_energy",
            "gamma": g,
            "kernel": kernel,
            "t_end": t_end,
        },
    )


def _end_time(units: UnitSystem, t_end, rate: float):
    """The end time as the scene takes it (a Quantity; a float when dimensionless)."""
    if t_end is None:
        if not rate > 0:
            raise ValueError("t_end: give an end time when the diffusion coefficient is 0")
        return units.from_code_display(1.0 / rate, "time")
    return units.from_code_display(_positive(units, t_end, "time", "t_end"), "time")


def mode_amplitude(particles: Particles, wavenumber: float, field: str) -> float:
    r"""The :math:`\sin(kx)` Fourier amplitude of a field, :math:`2\langle q\sin(kx)\rangle`
    over the particles (exact for a lattice of whole wavelengths).

    Parameters
    ----------
    field : {"velocity_y", "internal_energy"}
        :math:`v_y`, or :math:`u` minus its mean.
    """
    x = particles.positions[:, 0]
    if field == "velocity_y":
        q = particles.velocities[:, 1]
    elif field == "internal_energy":
        q = particles.internal_energy - particles.internal_energy.mean()
    else:
        raise ValueError(f"field: choose 'velocity_y' or 'internal_energy', got {field!r}")
    return float(2.0 * np.mean(q * np.sin(wavenumber * x)))


@dataclass
class DecayFit:
    """A measured decay: samples, the fitted rate and the analytic one (code units)."""

    times: np.ndarray
    amplitudes: np.ndarray
    rate: float
    analytic_rate: float
    simulation: Simulation

    @property
    def relative_error(self) -> float:
        """measured / analytic - 1."""
        return self.rate / self.analytic_rate - 1.0


def measure_decay(scene: Scene, *, samples: int = 8, t_end=None) -> DecayFit:
    r"""Run a :func:`shear_wave` or :func:`temperature_wave` scene and fit its decay rate.

    The mode amplitude (:func:`mode_amplitude`) is sampled at ``samples`` equal intervals
    up to ``t_end`` (a Quantity, or a plain number in a dimensionless scene; default:
    the scene's) and :math:`\ln A` is fitted by least squares
    with a straight line, whose slope is the rate.
    """
    samples = _count(samples, "samples", 1)
    p = scene.parameters
    k, which = p["wavenumber"], p["mode_field"]
    sim = Simulation(scene, progress=False)
    monitor = Monitor(lambda s: mode_amplitude(s.particles, k, which), count=samples + 1)
    sim.run(scene.t_end if t_end is None else t_end, outputs=[monitor])
    times = np.array(monitor.times_written)
    amps = np.array(monitor.values)
    slope = np.polyfit(times, np.log(np.abs(amps)), 1)[0]
    return DecayFit(times, amps, float(-slope), float(p["decay_rate"]), sim)
