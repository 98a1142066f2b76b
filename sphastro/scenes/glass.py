"""Glass initial conditions: particles relaxed in a periodic box to near-uniform density.

A lattice is an exact SPH equilibrium, but under strong anisotropic deformation (a planar
rarefaction stretching it along one axis) its discrete layers bias the density sum: on a
cubic lattice stretched 2.35x along x (the plateau of 3D Sod) the cubic-spline density
is 10% high, at every resolution. A glass has no preferred direction and no layers, so
the bias is gone; this is why SWIFT's and Gadget's planar tests start from glass files.

The glass is made the usual way: random positions in the unit cube, then SPH pressure
forces (isothermal gas, sound speed 1) with velocity damping push the particles apart
until the density scatter falls below a tolerance.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..eos import IdealGas
from ..outputs import Monitor
from ..particles import Box, Particles
from ..physics.damping import Damping
from ..physics.hydro import Hydrodynamics
from ..simulation import Scene, Simulation
from ..units import UnitSystem

__all__ = ["glass"]


def glass(n: int, *, dim: int = 3, seed: int = 0, tolerance: float = 0.01,
          max_time: float = 10.0) -> np.ndarray:  # fmt: skip
    """Positions of ``n`` particles forming a glass in the periodic unit cube [0, 1)^dim.

    Parameters
    ----------
    n : int
        Number of particles (>= 64 in 3D so the box spans two kernel supports).
    dim : int
        2 or 3.
    seed : int
        Seed of the random start.
    tolerance : float
        Stop when the relative standard deviation of the SPH density is below this.
    max_time : float
        Give up (RuntimeError) after this many sound-crossing times of the box.

    Returns
    -------
    (n, dim) float64 array (a copy; results are cached per arguments).
    """
    return _glass(int(n), int(dim), int(seed), float(tolerance), float(max_time)).copy()


@lru_cache(maxsize=16)
def _glass(n, dim, seed, tolerance, max_time):
    if dim not in (2, 3):
        raise ValueError(f"dim: a glass is made in 2 or 3 dimensions, got {dim!r}")
    if n < 4**dim:
        raise ValueError(f"n: at least {4**dim} particles are needed, got {n!r}")
    rng = np.random.default_rng(seed)
    x = rng.random((n, dim))
    gamma = 5.0 / 3.0
    u0 = 1.0 / (gamma * (gamma - 1.0))  # sound speed 1
    spacing = n ** (-1.0 / dim)
    particles = Particles(x, np.zeros_like(x), masses=1.0 / n, internal_energy=u0)
    scene = Scene(
        particles,
        [Hydrodynamics(IdealGas(gamma)), Damping(2.0 * spacing)],
        UnitSystem.dimensionless(),
        box=Box.periodic_box(np.zeros(dim), np.ones(dim)),
        name="glass",
    )
    sim = Simulation(scene, progress=False)

    def settle(sim):
        rho = sim.particles.fields["density"]
        scatter = rho.std() / rho.mean()
        if scatter < tolerance:
            sim.stop("settled")
        # Isothermal: put back the heat the damping and viscosity made, so the gas
        # keeps its stiffness while it settles.
        sim.particles.internal_energy[:] = u0
        return scatter

    monitor = Monitor(settle, every=0.1)
    sim.run(max_time + 0.1, outputs=[monitor])
    if sim.stop_reason is None:
        raise RuntimeError(
            f"glass: density scatter still {monitor.values[-1]:.3g} after t = {max_time:g}"
        )
    return sim.particles.positions.copy()
