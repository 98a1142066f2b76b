"""Two materials in pressure equilibrium across a contact: the interface test scene."""

from __future__ import annotations

import astropy.units as u
import numpy as np

from ..eos import Materials, Tillotson
from ..particles import Box, Particles
from ..physics.hydro import Hydrodynamics
from ..simulation import Scene
from ..units import UnitSystem

__all__ = ["two_material_box", "density_at_pressure"]


def density_at_pressure(eos, pressure: float, internal_energy: float, lo: float,
                        hi: float) -> float:  # fmt: skip
    """The density in [lo, hi] where ``eos`` has ``pressure`` at ``internal_energy``
    (bisection; the pressure must rise with density there)."""
    if not (eos.pressure(lo, internal_energy)[0] < pressure < eos.pressure(hi, internal_energy)[0]):
        raise ValueError(f"pressure: {pressure:g} is not bracketed by [{lo:g}, {hi:g}]")
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if eos.pressure(mid, internal_energy)[0] < pressure else (lo, mid)
    return 0.5 * (lo + hi)


def two_material_box(n_side: int = 12, *, pressure: float = 1.5e11,
                     internal_energy=(2.8e6, 7.8e6), eos=None,
                     parallel: bool = False):  # fmt: skip
    """A periodic box of 1 m (code units m, kg, s), Tillotson iron for x < 1/2 and
    granite beyond, at one pressure (Pa): the two-material hydrostatic test.

    The defaults are the state at the core-mantle boundary of the layered Earth of
    :func:`~sphastro.scenes.layered_planet` (WoMa: 150 GPa, u = 2.8e6 J/kg in the iron
    and 7.8e6 J/kg in the granite; densities about 11 700 and 6 500 kg/m^3). Particles lie
    on one cubic lattice of ``n_side``^3 points, of mass rho dx^3, at rest.

    Returns
    -------
    scene, rho_iron, rho_granite
    """
    units = UnitSystem(1 * u.m, 1 * u.kg, 1 * u.s)
    iron, granite = Tillotson("iron", units=units), Tillotson("granite", units=units)
    e_fe, e_gr = internal_energy
    rho_fe = density_at_pressure(iron, pressure, e_fe, 0.5 * 7800.0, 3.0 * 7800.0)
    rho_gr = density_at_pressure(granite, pressure, e_gr, 0.5 * 2680.0, 4.0 * 2680.0)
    dx = 1.0 / n_side
    g = (np.arange(n_side) + 0.5) * dx
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    left = x[:, 0] < 0.5
    particles = Particles(x, np.zeros_like(x), np.where(left, rho_fe, rho_gr) * dx**3,
                          np.where(left, e_fe, e_gr),
                          fields={"material_id": np.where(left, 100, 101)})  # fmt: skip
    hydro = Hydrodynamics(eos or Materials([iron, granite]), parallel=parallel)
    box = Box.periodic_box([0, 0, 0], [1, 1, 1])
    scene = Scene(particles, [hydro], units, box=box,
                  name="two_material_box", parameters={"pressure": pressure})  # fmt: skip
    return scene, rho_fe, rho_gr
