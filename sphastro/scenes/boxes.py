"""Uniform gas on a cubic lattice: the plain box the neighbour-search hard cases use."""

from __future__ import annotations

import numpy as np

from ..eos import IdealGas
from ..particles import Box, Particles
from ..physics.hydro import Hydrodynamics
from ..simulation import Scene
from ..units import UnitSystem

__all__ = ["lattice_gas"]


def lattice_gas(n_side: int = 12, *, eta: float | None = None, extra=None,
                periodic: bool = True, jitter: float = 0.01, seed: int = 1) -> Scene:  # fmt: skip
    """Uniform gas (rho = 1, u = 1, gamma = 5/3) on an ``n_side``^3 lattice in the unit
    cube, with random velocities of rms ``jitter`` (something to compute).

    Parameters
    ----------
    n_side : int
        Lattice points per side.
    eta : float, optional
        The hydro module's eta (its default if omitted).
    extra : (k, 3) array, optional
        More particles, at rest, of the same mass (e.g. one far from the cube).
    periodic : bool
        A periodic unit box, or open boundaries.
    jitter, seed
        The velocity dispersion and its random seed.
    """
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    v = jitter * rng.standard_normal(x.shape)
    if extra is not None:
        x = np.vstack([x, extra])
        v = np.vstack([v, np.zeros((len(extra), 3))])
    box = Box.periodic_box([0, 0, 0], [1, 1, 1]) if periodic else None
    p = Particles(x, v, masses=1.0 / n_side**3, internal_energy=1.0)
    return Scene(p, [Hydrodynamics(IdealGas(5 / 3), eta=eta)], UnitSystem.dimensionless(),
                 box=box)  # fmt: skip
