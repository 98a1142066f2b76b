r"""Diagnostics of a run: momenta, angular momentum, and the largest bound remnant.

All functions take and return code units (plain floats and arrays).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .particles import Particles

__all__ = [
    "angular_momentum",
    "bound_remnant",
    "BoundRemnant",
    "centre_of_mass",
    "disk_mass",
    "disk_properties",
    "projected_density",
]


def centre_of_mass(particles: Particles, select=None) -> tuple[np.ndarray, np.ndarray]:
    """Centre-of-mass position and velocity of all particles, or of ``select`` (a mask or
    index array)."""
    x, v, m = particles.positions, particles.velocities, particles.masses
    if select is not None:
        x, v, m = x[select], v[select], m[select]
    mt = m.sum()
    return (m[:, None] * x).sum(0) / mt, (m[:, None] * v).sum(0) / mt


def angular_momentum(particles: Particles) -> np.ndarray:
    r"""Total angular momentum about the origin, :math:`\sum_i m_i\,\mathbf{x}_i \times
    \mathbf{v}_i` (3D particles)."""
    return np.cross(particles.positions, particles.masses[:, None] * particles.velocities).sum(0)


@dataclass
class BoundRemnant:
    """The largest gravitationally bound remnant.

    Attributes
    ----------
    mass : float
        Its mass (code units).
    members : ndarray of bool
        Which particles belong to it.
    position, velocity : ndarray
        Its centre of mass and centre-of-mass velocity.
    iterations : int
    """

    mass: float
    members: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    iterations: int


def bound_remnant(
    particles: Particles,
    G: float,
    potential=None,
    *,
    seed_fraction: float = 0.1,
    max_iterations: int = 100,
) -> BoundRemnant:
    r"""Find the largest gravitationally bound remnant, iteratively.

    The remnant is seeded with the particles nearest the most bound particle (the
    minimum of ``potential``, or of the point-mass potential if none is given) holding
    ``seed_fraction`` of the total mass. Then, as in Marcus et al. (2009) and Carter et
    al. (2018), with :math:`M_b`, :math:`\mathbf{x}_b`, :math:`\mathbf{v}_b` the mass,
    centre of mass and velocity of the current remnant, a particle is bound when

    .. math::

        \tfrac{1}{2}|\mathbf{v}_i - \mathbf{v}_b|^2 - \frac{G M_b}{|\mathbf{x}_i -
        \mathbf{x}_b|} < 0,

    and the set is updated until it stops changing. The point-mass potential overstates
    the binding of particles deep inside the remnant (they are bound anyway) and is
    exact outside it, where the question matters.

    Parameters
    ----------
    particles : Particles
        3D particles in code units.
    G : float
        Gravitational constant in code units.
    potential : ndarray, optional
        Per-particle gravitational potential (e.g. the self-gravity module's output), used
        only to pick the seed.
    seed_fraction : float
        Mass fraction of the seed, in (0, 1].
    max_iterations : int

    Returns
    -------
    BoundRemnant
    """
    x, v, m = particles.positions, particles.velocities, particles.masses
    if not 0 < seed_fraction <= 1:
        raise ValueError(f"seed_fraction: must lie in (0, 1], got {seed_fraction!r}")
    if potential is None:
        potential = _tree_potential(x, m, G)
    centre = int(np.argmin(potential))
    r = np.sqrt(np.sum((x - x[centre]) ** 2, axis=1))
    order = np.argsort(r)
    cum = np.cumsum(m[order])
    k = int(np.searchsorted(cum, seed_fraction * cum[-1])) + 1
    members = np.zeros(m.size, dtype=bool)
    members[order[:k]] = True
    it = 0
    while it < max_iterations:
        it += 1
        mb = m[members].sum()
        xb, vb = centre_of_mass(particles, members)
        dist = np.sqrt(np.sum((x - xb) ** 2, axis=1))
        kin = 0.5 * np.sum((v - vb) ** 2, axis=1)
        with np.errstate(divide="ignore"):
            new = kin < G * mb / dist
        if not new.any() or np.array_equal(new, members):
            break
        members = new
    mb = float(m[members].sum())
    xb, vb = centre_of_mass(particles, members)
    return BoundRemnant(mb, members, xb, vb, it)


def disk_mass(particles, G: float, remnant, radius: float) -> float:
    r"""Mass bound to the remnant in orbits that stay outside ``radius``: particles of
    the bound remnant whose Kepler orbit about its centre of mass (point mass
    :math:`M_b`) has its periapsis :math:`q = a(1 - e) > R` (Canup 2004's disk).

    With :math:`\mathbf{r}, \mathbf{v}` relative to the remnant, :math:`\mu = G M_b`,
    :math:`\ell = |\mathbf{r}\times\mathbf{v}|`, :math:`\varepsilon = v^2/2 - \mu/r`:
    :math:`e = \sqrt{1 + 2\varepsilon\ell^2/\mu^2}` and :math:`q = \ell^2 / (\mu (1 + e))`.
    See :func:`disk_properties` for its angular momentum and composition.
    """
    return disk_properties(particles, G, remnant, radius)["mass"]


#: Material ids of iron (Tillotson, SESAME, ANEOS iron and Fe85Si15), for the disk's
#: iron fraction.
IRON_IDS = (100, 300, 401, 402)


def disk_properties(particles, G: float, remnant, radius: float,
                    satellite_density: float | None = None) -> dict:  # fmt: skip
    r"""The disk of :func:`disk_mass` and the satellite it may make (Canup 2004).

    Returns the disk's mass :math:`M_D`, the magnitude of its angular momentum about the
    remnant :math:`L_D`, its iron mass fraction (by ``fields["material_id"]`` in
    :data:`IRON_IDS`; NaN without material ids or without a disk), and the satellite
    mass predicted by the scaling of Ida, Canup & Stewart (1997) as Canup (2004) uses
    it (her eq. 1, with no mass escaping from the disk):

    .. math::

        M_S \approx 1.9\,\frac{L_D}{\sqrt{G M_b a_R}} - 1.1\,M_D, \qquad
        a_R = 2.456\,R\left(\frac{\bar\rho}{\rho_S}\right)^{1/3},

    the Roche radius of a satellite of density :math:`\rho_S` (default: the Moon's,
    3.34 g/cm^3, in code units only where ``satellite_density`` is given; otherwise
    :math:`a_R = 2.9 R`, Canup's value for the Earth) about the remnant of mass
    :math:`M_b`, radius R and mean density :math:`\bar\rho = 3M_b/(4\pi R^3)`.
    The prediction is floored at 0.
    """
    r = particles.positions - remnant.position
    v = particles.velocities - remnant.velocity
    mu = G * remnant.mass
    rn = np.maximum(np.linalg.norm(r, axis=1), 1e-300)
    ell = np.cross(r, v)
    ell2 = np.sum(ell**2, axis=1)
    eps = 0.5 * np.sum(v**2, axis=1) - mu / rn
    e = np.sqrt(np.maximum(1.0 + 2.0 * eps * ell2 / mu**2, 0.0))
    q = ell2 / (mu * (1.0 + e))
    disk = remnant.members & (q > radius) & (rn > radius)
    m = particles.masses
    m_d = float(m[disk].sum())
    l_d = float(np.linalg.norm((m[disk, None] * ell[disk]).sum(axis=0)))
    ids = particles.fields.get("material_id")
    iron = float("nan")
    if ids is not None and m_d > 0:
        iron = float(m[disk & np.isin(ids, IRON_IDS)].sum() / m_d)
    if satellite_density is None:
        a_roche = 2.9 * radius
    else:
        rho_bar = 3.0 * remnant.mass / (4.0 * np.pi * radius**3)
        a_roche = 2.456 * radius * (rho_bar / satellite_density) ** (1.0 / 3.0)
    m_s = max(0.0, 1.9 * l_d / np.sqrt(mu * a_roche) - 1.1 * m_d) if m_d > 0 else 0.0
    return {"mass": m_d, "angular_momentum": l_d, "iron_fraction": iron,
            "satellite_mass": m_s, "roche_radius": a_roche}  # fmt: skip


def _tree_potential(x, m, G) -> np.ndarray:
    """Unsoftened tree potential (theta = 0.7), only to find the most bound particle."""
    from .core import gravity as core
    from .core import softening as soft

    eps = np.zeros(m.size)
    tree = core.build_tree(x, m, eps, core.LEAF_SIZE)
    acc, pot = np.zeros_like(x), np.zeros(m.size)
    core.walk_parallel(
        x,
        m,
        eps,
        soft.PLUMMER,
        0.0,
        soft.MASS_TABLE,
        soft.PHI_TABLE,
        soft.DMASS_TABLE,
        soft.CENTRAL,
        G,
        0.7,
        *tree,
        acc,
        pot,
        np.ones(m.size, dtype=np.bool_),
        0.0,
        np.zeros((0, 3)),
        True,
    )
    return pot


def projected_density(
    particles: Particles, *, extent: float, pixels: int = 200, centre=(0.0, 0.0),
    kernel_id: int = 0,
) -> np.ndarray:  # fmt: skip
    r"""Column density :math:`\Sigma(x, y) = \int \rho\, dz` (code units) seen along z
    over a square of side ``2 extent`` (code units) centred on ``centre``: each
    particle's kernel integrated along the line of sight through each pixel."""
    from .core.render import project

    x, h = particles.positions, particles.smoothing_length
    pixel = 2.0 * extent / pixels
    return project(
        np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]), particles.masses, h,
        kernel_id, centre[0] - extent, centre[1] - extent, pixel, pixels, pixels,
    )  # fmt: skip
