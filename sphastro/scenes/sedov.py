r"""The Sedov-Taylor point blast in three dimensions.

Uniform gas of density 1 fills the periodic cube :math:`[-1/2, 1/2)^3` on a cubic
lattice (or a glass); an energy ``energy`` is put into the particles within
``blast_radius`` of the centre as internal energy, weighted by the cubic spline
:math:`W(r, h_b)` with :math:`\kappa h_b` = ``blast_radius`` (about 30 particles at the
defaults), while the rest of the gas holds ``contrast`` times less specific energy: a
cold ambient medium in which a strong shock runs out as
:math:`R(t) = \xi_0 (E t^2/\rho_0)^{1/5}` (:mod:`sphastro.reference.sedov`).

**Time steps.** The blast is the classic case for the time-step limiter of Saitoh &
Makino (2009): with individual time steps a cold particle asleep on a long step is hit by
the shock before it wakes, so a code must keep every particle's step within a factor of
a few of its neighbours'. The integrator of this code has one global step, the minimum
over all particles (:meth:`sphastro.Simulation.timestep`), so every particle's step
equals its neighbours' and the limiter's condition holds exactly at every step.
"""

from __future__ import annotations

import numpy as np

from ..core import kernels
from ..eos import IdealGas
from ..particles import Box, Particles
from ..physics.hydro import ArtificialViscosity, Hydrodynamics
from ..simulation import Scene
from ..units import UnitSystem
from .glass import glass

__all__ = ["sedov"]


def sedov(
    n_side: int = 24,
    *,
    energy: float = 1.0,
    gamma: float = 5.0 / 3.0,
    contrast: float = 1e6,
    blast_radius: float | None = None,
    initial: str = "lattice",
    t_end: float = 0.05,
    kernel: str = "cubic",
    eta: float | None = None,
    viscosity: ArtificialViscosity | None = None,
    courant: float = 0.5,
    parallel: bool = True,
) -> Scene:
    """A point blast in a periodic unit cube of uniform density 1.

    Parameters
    ----------
    n_side : int
        Particles along each side (``n_side**3`` in all; a glass has as many).
    energy : float
        Blast energy (code units, with :math:`\\rho_0 = 1` and box side 1).
    gamma : float
        Adiabatic index.
    contrast : float
        Ratio of the mean specific internal energy of the blast particles to that of
        the ambient gas (1e6: the ambient pressure is negligible behind a strong shock).
    blast_radius : float, optional
        Radius of the region that receives the energy; default 2.2 particle spacings.
    initial : {"lattice", "glass"}
    t_end : float
        Default end time; at 0.05 the shock is at R = 0.35 for E = 1 (the box half-side
        is 0.5, so it has not reached its periodic image).
    kernel, eta, viscosity, courant, parallel
        As in :class:`sphastro.Hydrodynamics`.
    """
    if isinstance(n_side, bool) or int(n_side) != n_side or n_side < 8:
        raise ValueError(f"n_side: must be an integer >= 8, got {n_side!r}")
    n_side = int(n_side)
    for name, val in (("energy", energy), ("contrast", contrast), ("t_end", t_end)):
        if not np.isfinite(val) or val <= 0:
            raise ValueError(f"{name}: must be a positive number, got {val!r}")
    if initial not in ("lattice", "glass"):
        raise ValueError(f"initial: choose 'lattice' or 'glass', got {initial!r}")
    eos = IdealGas(gamma)
    hydro = Hydrodynamics(
        eos, kernel=kernel, eta=eta, viscosity=viscosity, courant=courant, parallel=parallel
    )
    n = n_side**3
    spacing = 1.0 / n_side
    if initial == "glass":
        x = glass(n, dim=3) - 0.5
    else:
        g = (np.arange(n_side) + 0.5) * spacing - 0.5
        x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    mass = 1.0 / n
    rb = 2.2 * spacing if blast_radius is None else float(blast_radius)
    if not np.isfinite(rb) or not spacing <= rb < 0.25:
        raise ValueError(f"blast_radius: must lie in [{spacing:g}, 0.25), got {blast_radius!r}")
    r = np.sqrt(np.sum(x**2, axis=1))
    kid = kernels.kernel_id("cubic")
    kappa = float(kernels.KERNEL_SUPPORT[kid])
    norm = float(kernels.KERNEL_NORM[kid, 2])
    w = kernels.kernel_values(r, np.array([rb / kappa]), kid, 3, norm)[0]
    if np.count_nonzero(w) == 0:
        raise ValueError("blast_radius: no particle lies inside it")
    share = w / w.sum()
    u_blast = energy * share / mass
    in_blast = share > 0
    u_ambient = float(np.mean(u_blast[in_blast])) / contrast
    u = np.maximum(u_blast, u_ambient)
    particles = Particles(
        x,
        np.zeros_like(x),
        masses=mass,
        internal_energy=u,
        smoothing_length=np.full(n, hydro.eta_for(3) * spacing),
    )
    return Scene(
        particles=particles,
        physics=[hydro],
        units=UnitSystem.dimensionless(),
        box=Box.periodic_box([-0.5, -0.5, -0.5], [1.0, 1.0, 1.0]),
        name="sedov",
        t_end=float(t_end),
        parameters={
            "n_side": n_side,
            "n_particles": n,
            "energy": float(energy),
            "total_energy": float(np.sum(mass * u)),
            "gamma": float(gamma),
            "contrast": float(contrast),
            "blast_radius": rb,
            "blast_particles": int(np.count_nonzero(in_blast)),
            "ambient_internal_energy": u_ambient,
            "initial": initial,
            "kernel": kernel,
            "t_end": float(t_end),
        },
    )


def shock_radius(particles: Particles, *, bins: int = 40, r_max: float = 0.5) -> float:
    """Radius of the peak of the spherically averaged SPH density (from the origin).

    The peak of the mass-weighted density in thin shells; the shock front of the exact
    solution is where the density jumps, and SPH puts its smoothed peak a fraction of a
    smoothing length behind it.
    """
    r = np.sqrt(np.sum(particles.positions**2, axis=1))
    rho = particles.fields["density"]
    edges = np.linspace(0.0, r_max, bins + 1)
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < bins)
    num = np.bincount(idx[ok], weights=rho[ok], minlength=bins)
    cnt = np.bincount(idx[ok], minlength=bins)
    mean = np.where(cnt > 0, num / np.maximum(cnt, 1), 0.0)
    k = int(np.argmax(mean))
    # A parabola through the peak bin and its neighbours: sub-bin position.
    centres = 0.5 * (edges[1:] + edges[:-1])
    if 0 < k < bins - 1:
        y0, y1, y2 = mean[k - 1], mean[k], mean[k + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            return float(centres[k] + 0.5 * (y0 - y2) / den * (edges[1] - edges[0]))
    return float(centres[k])
