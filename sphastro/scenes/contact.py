"""Two materials in pressure equilibrium across a contact: the interface test scene."""

from __future__ import annotations

import astropy.units as u
import numpy as np

from ..eos import Materials, Tillotson
from ..particles import Box, Particles
from ..physics.hydro import Hydrodynamics
from ..simulation import Scene
from ..units import UnitSystem

__all__ = ["two_material_box", "density_at_pressure", "contact_test"]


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


def _lattice(counts, spacing, x0=0.0) -> np.ndarray:
    """Points at the centres of a block of ``counts`` cubic cells of ``spacing``, from
    x = ``x0`` (and 0 in y and z)."""
    axes = [(np.arange(c) + 0.5) * spacing for c in counts]
    axes[0] = axes[0] + x0
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def two_material_box(n_side: int = 12, *, pressure: float = 1.5e11,
                     internal_energy=(2.8e6, 7.8e6), eos=None, parallel: bool = False,
                     density_estimate: str = "summation",
                     equal_mass: bool = False):  # fmt: skip
    """A periodic box (code units m, kg, s), Tillotson iron against granite at one
    pressure (Pa): the two-material hydrostatic test.

    The defaults are the state at the core-mantle boundary of the layered Earth of
    :func:`~sphastro.scenes.layered_planet` (WoMa: 150 GPa, u = 2.8e6 J/kg in the iron
    and 7.8e6 J/kg in the granite; densities about 11 700 and 6 500 kg/m^3). The
    particles are at rest and carry their material's density (the start of an evolved
    density, ``density_estimate="evolved"``: see
    :class:`~sphastro.physics.hydro.Hydrodynamics`).

    ``equal_mass=False``: a box of 1 m, iron for x < 1/2; both halves on one cubic
    lattice of ``n_side``^3 points, of mass rho dx^3. ``equal_mass=True``: as the
    particles of a planet, each material on its own lattice, of the spacing that gives
    nearly equal masses: ``n_side`` points per metre in the granite and
    ``round(n_side (rho_iron/rho_granite)^(1/3))`` in the iron, across y and z (1 m);
    along x, ``n_side // 2`` granite layers and as many iron layers as fill about as
    long, so the lattices meet, mismatched, at the two contacts.

    Returns
    -------
    scene, rho_iron, rho_granite
    """
    if int(n_side) < 2:
        raise ValueError(f"n_side: need at least 2 points per side, got {n_side!r}")
    units = UnitSystem(1 * u.m, 1 * u.kg, 1 * u.s)
    iron, granite = Tillotson("iron", units=units), Tillotson("granite", units=units)
    e_fe, e_gr = internal_energy
    rho_fe = density_at_pressure(iron, pressure, e_fe, 0.5 * 7800.0, 3.0 * 7800.0)
    rho_gr = density_at_pressure(granite, pressure, e_gr, 0.5 * 2680.0, 4.0 * 2680.0)
    if equal_mass:
        n_gr = int(n_side)
        n_fe = int(round(n_gr * (rho_fe / rho_gr) ** (1.0 / 3.0)))
        d_fe, d_gr = 1.0 / n_fe, 1.0 / n_gr
        layers_gr = n_gr // 2
        layers_fe = int(round(layers_gr * d_gr / d_fe))
        x_fe = _lattice((layers_fe, n_fe, n_fe), d_fe)
        x_gr = _lattice((layers_gr, n_gr, n_gr), d_gr, layers_fe * d_fe)
        extent = layers_fe * d_fe
        size = [extent + layers_gr * d_gr, 1.0, 1.0]
    else:
        d_fe = d_gr = 1.0 / n_side
        g = _lattice((n_side, n_side, n_side), d_fe)
        x_fe, x_gr = g[g[:, 0] < 0.5], g[g[:, 0] >= 0.5]
        extent = 0.5
        size = [1.0, 1.0, 1.0]
    x = np.concatenate([x_fe, x_gr])
    left = np.arange(len(x)) < len(x_fe)
    rho = np.where(left, rho_fe, rho_gr)
    particles = Particles(x, np.zeros_like(x), rho * np.where(left, d_fe, d_gr) ** 3,
                          np.where(left, e_fe, e_gr),
                          fields={"material_id": np.where(left, 100, 101),
                                  "density": rho.copy()})  # fmt: skip
    hydro = Hydrodynamics(eos or Materials([iron, granite]), parallel=parallel,
                          density_estimate=density_estimate)  # fmt: skip
    box = Box.periodic_box([0, 0, 0], size)
    scene = Scene(particles, [hydro], units, box=box, name="two_material_box",
                  parameters={"pressure": pressure, "iron_extent": extent})  # fmt: skip
    return scene, rho_fe, rho_gr


def contact_test(n_side: int = 12, *, equal_mass: bool = False,
                 density_estimate: str = "summation", crossings: float = 1.5,
                 parallel: bool = False, **box_options) -> dict:  # fmt: skip
    """Run :func:`two_material_box` for ``crossings`` times (1 m)/c (c: the granite's
    sound speed; one time is two crossings of the 1/2 m granite half) and measure how
    standard SPH (or the evolved density) holds the contact.

    Returns
    -------
    dict
        ``ratio`` (iron over granite density), ``blip0`` and ``blip`` (largest
        :math:`|P/P_0 - 1|` at the start and the end), ``speed`` (largest speed over the
        run, sampled every half crossing, over the granite's sound speed),
        ``penetration`` (how far the outermost iron particle got beyond its half, in
        iron lattice spacings; negative: a gap), ``energy_error``, ``steps``, and the
        ``simulation``.
    """
    from ..simulation import Simulation

    scene, rho_fe, rho_gr = two_material_box(n_side, equal_mass=equal_mass,
                                             density_estimate=density_estimate,
                                             parallel=parallel, **box_options)  # fmt: skip
    p0 = scene.parameters["pressure"]
    sim = Simulation(scene, progress=False)
    p = scene.particles
    blip0 = float(np.abs(p.fields["pressure"] / p0 - 1.0).max())
    e_gr = box_options.get("internal_energy", (2.8e6, 7.8e6))[1]
    c_gr = float(Tillotson("granite").sound_speed(rho_gr, e_gr)[0])
    speed = 0.0
    half_crossings = max(1, int(round(2 * crossings)))
    for k in range(1, half_crossings + 1):
        sim.run(k * crossings / half_crossings / c_gr * u.s)  # code units: m, kg, s
        speed = max(speed, float(np.linalg.norm(p.velocities, axis=1).max()) / c_gr)
    iron = p.fields["material_id"] == 100
    length, extent = scene.box.size[0], scene.parameters["iron_extent"]
    # x of the iron, unwrapped about the middle of its slab (the box is periodic).
    x = np.mod(p.positions[iron, 0] - extent / 2 + length / 2, length) - length / 2
    spacing = float(np.cbrt(p.masses[iron][0] / rho_fe))
    return {
        "ratio": rho_fe / rho_gr,
        "blip0": blip0,
        "blip": float(np.abs(p.fields["pressure"] / p0 - 1.0).max()),
        "speed": speed,
        "penetration": float((np.abs(x).max() - extent / 2) / spacing),
        "energy_error": float(sim.conservation()["energy_relative_change"]),
        "steps": sim.steps,
        "simulation": sim,
    }
