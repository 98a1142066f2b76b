r"""Riemann problems in one dimension: Sod's shock tube and Toro's tests.

The tube of interest is :math:`-1/2 \le x \le 1/2` with the diaphragm at ``diaphragm``.
Particles have equal masses and sit on a lattice of spacing :math:`m/\rho` on each side.

**Boundaries.** The domain is *periodic* and longer than the tube: beyond each end the
tube's left and right states continue, so the domain holds a second discontinuity (the
periodic image, right state | left state). Its length is chosen from the exact wave speeds
of both Riemann problems, so that by ``t_end`` neither fan of waves has reached the other
nor the tube :math:`|x| \le 1/2`, with a margin of ten kernel supports plus
:math:`0.4\, c_s t_\mathrm{end}` for the wave train that runs ahead of an SPH
rarefaction. The solution in
the tube is therefore that of the isolated Riemann problem, with no boundary particles,
and mass, momentum and energy are conserved exactly by the periodic domain.

The problem is dimensionless: states and times are plain floats.
"""

from __future__ import annotations

import math

import numpy as np
from astropy.table import QTable

from ..budget import check_memory
from ..eos import IdealGas
from ..particles import Box, Particles
from ..physics.hydro import ArtificialViscosity, Hydrodynamics
from ..reference.riemann import RiemannSolution, solve
from ..simulation import Scene, Simulation
from ..units import UnitSystem
from .arguments import check_arguments
from .glass import glass

__all__ = [
    "shock_tube",
    "shock_tube_3d",
    "exact_solution",
    "results_table",
    "l1_errors",
    "SOD_LEFT",
    "SOD_RIGHT",
]

SOD_LEFT = (1.0, 0.0, 1.0)
SOD_RIGHT = (0.125, 0.0, 0.1)
#: Half-width of the region over which L1 errors are measured (the tube is |x| <= 1/2).
L1_HALF_WIDTH = 0.4


def _state(value, name: str) -> tuple[float, float, float]:
    try:
        rho, vel, p = (float(c) for c in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected (density, velocity, pressure), got {value!r}") from None
    for what, val in (("density", rho), ("velocity", vel), ("pressure", p)):
        if not math.isfinite(val):
            raise ValueError(f"{name} {what}: must be finite, got {val!r}")
    if rho <= 0:
        raise ValueError(f"{name} density: must be > 0, got {rho!r}")
    if p <= 0:
        raise ValueError(f"{name} pressure: must be > 0, got {p!r}")
    return rho, vel, p


def _check_tube(diaphragm, t_end) -> None:
    if not math.isfinite(diaphragm) or not -0.5 < diaphragm < 0.5:
        raise ValueError(f"diaphragm: must lie in (-0.5, 0.5), got {diaphragm!r}")
    if not math.isfinite(t_end) or t_end <= 0:
        raise ValueError(f"t_end: must be a positive finite time, got {t_end!r}")


def shock_tube(
    left=SOD_LEFT,
    right=SOD_RIGHT,
    *,
    gamma: float = 1.4,
    diaphragm: float = 0.0,
    n_particles: int = 1000,
    t_end: float = 0.2,
    kernel: str = "cubic",
    eta: float | None = None,
    viscosity: ArtificialViscosity | None = None,
    courant: float = 0.5,
    parallel: bool = True,
) -> Scene:
    """A 1D Riemann problem; by default Sod's shock tube.

    Parameters
    ----------
    left, right : (density, velocity, pressure)
        The two states (dimensionless floats). Defaults: Sod (1, 0, 1) | (0.125, 0, 0.1).
    gamma : float
        Adiabatic index of the ideal gas.
    diaphragm : float
        Position of the initial discontinuity, inside (-0.5, 0.5).
    n_particles : int
        Number of particles in -0.5 <= x <= 0.5 (the domain holds more, see above).
    t_end : float
        End time; also sets the length of the periodic domain.
    kernel, eta, viscosity, courant, parallel
        Passed to :class:`sphastro.Hydrodynamics`.

    Returns
    -------
    Scene
        Physics: hydrodynamics only.
    """
    check_arguments("shock_tube", locals())
    left = _state(left, "left")
    right = _state(right, "right")
    eos = IdealGas(gamma)
    if isinstance(n_particles, bool) or int(n_particles) != n_particles or n_particles < 2:
        raise ValueError(f"n_particles: must be an integer >= 2, got {n_particles!r}")
    n_particles = int(n_particles)
    _check_tube(diaphragm, t_end)
    hydro = Hydrodynamics(
        eos, kernel=kernel, eta=eta, viscosity=viscosity, courant=courant, parallel=parallel
    )

    x0 = float(diaphragm)
    mass = (left[0] * (x0 + 0.5) + right[0] * (0.5 - x0)) / n_particles
    sampled = _state_particles(left, right, x0, mass, n_particles)
    dx_l, dx_r = mass / left[0], mass / right[0]
    eta = hydro.eta_for(1)
    n_l, n_r = _periodic_layers(left, right, gamma, x0, t_end, dx_l, dx_r, hydro.kappa * eta)
    # The domain grows with t_end (and the particle count with n_particles): refuse one
    # that cannot fit in memory before allocating it.
    check_memory(n_l + n_r, "hydro_1d", "n_particles and t_end (the periodic domain grows "
                 "with t_end)", advice="use fewer particles or a shorter t_end")  # fmt: skip
    x = np.concatenate(
        [x0 - (np.arange(n_l)[::-1] + 0.5) * dx_l, x0 + (np.arange(n_r) + 0.5) * dx_r]
    )
    is_left = x < x0
    rho = np.where(is_left, left[0], right[0])
    vel = np.where(is_left, left[1], right[1])
    pres = np.where(is_left, left[2], right[2])
    particles = Particles(
        positions=x[:, None],
        velocities=vel[:, None],
        masses=np.full(x.size, mass),
        internal_energy=eos.internal_energy(rho, pres),
        smoothing_length=eta * mass / rho,
    )
    box = Box.periodic_box([x0 - n_l * dx_l], [n_l * dx_l + n_r * dx_r])
    in_tube = int(np.count_nonzero(np.abs(x) <= 0.5))
    return Scene(
        particles=particles,
        physics=[hydro],
        units=UnitSystem.dimensionless(),
        box=box,
        name="shock_tube",
        t_end=float(t_end),
        parameters={
            "left": list(left),
            "right": list(right),
            "gamma": float(gamma),
            "diaphragm": x0,
            "n_particles": n_particles,
            "n_in_tube": in_tube,
            "n_total": int(x.size),
            "state_particles": sampled,
            "particle_mass": mass,
            "domain": [float(box.lo[0]), float(box.lo[0] + box.size[0])],
            "kernel": kernel,
            "t_end": float(t_end),
        },
    )


def _state_particles(left, right, x0, mass, n_particles) -> list[float]:
    """Particles of each initial state inside the tube, ``rho (1/2 -+ x0) / m`` (equal
    masses): a state with fewer than one is not represented at all (an "empty half", as
    for a density ratio of 10^12 at any practical N), and is refused."""
    counts = [left[0] * (x0 + 0.5) / mass, right[0] * (0.5 - x0) / mass]
    for name, state, count, width in (("left", left, counts[0], x0 + 0.5),
                                      ("right", right, counts[1], 0.5 - x0)):  # fmt: skip
        if count < 1:
            need = n_particles / count
            raise ValueError(
                f"{name}: the {name} state (density {state[0]:g}) gets {count:.2g} particles "
                f"of the tube's {n_particles} (equal masses: rho x {width:g} / m); SPH cannot "
                f"represent it: raise n_particles to at least {need:.2g}, or bring the "
                "densities closer"
            )
    return counts


def _periodic_layers(left, right, gamma, x0, t_end, dx_l, dx_r, support):
    """Numbers of lattice layers left and right of the diaphragm in the periodic domain."""
    x_left, x_right = _periodic_extent(left, right, gamma, x0, t_end, dx_l, dx_r, support)
    return math.ceil((x0 - x_left) / dx_l), math.ceil((x_right - x0) / dx_r)


def _periodic_extent(left, right, gamma, x0, t_end, dx_l, dx_r, support):
    """Ends of the periodic domain; ``dx_l, dx_r`` are the particle spacings.

    The domain is long enough that by ``t_end`` neither the tube's wave fan nor its
    periodic image's (right | left) has reached the other or the tube |x| <= 1/2.
    Margins beyond the exact wave fronts: SPH smears a front over a few h, and a
    rarefaction head is preceded by a dispersive wave train that runs up to ~0.34 c t
    ahead of it (measured on Sod: 2% in P within 0.01, 0.2% at 0.05, below 1e-5 at 0.1 for
    t = 0.2); 0.4 c t plus ten kernel supports keeps the tube clean.
    """
    smin, smax = solve(left, right, gamma).wave_speeds()
    wmin, wmax = solve(right, left, gamma).wave_speeds()
    c_l = math.sqrt(gamma * left[2] / left[0])
    c_r = math.sqrt(gamma * right[2] / right[0])
    margin_l = 10 * support * dx_l + 0.4 * c_l * t_end
    margin_r = 10 * support * dx_r + 0.4 * c_r * t_end
    x_right = max(0.5, x0 + smax * t_end) + margin_r - min(wmin, 0.0) * t_end
    x_left = min(-0.5, x0 + smin * t_end) - margin_l - max(wmax, 0.0) * t_end
    return x_left, x_right


def shock_tube_3d(
    left=SOD_LEFT,
    right=SOD_RIGHT,
    *,
    gamma: float = 1.4,
    diaphragm: float = 0.0,
    layers: int = 100,
    cross_section: int = 8,
    initial: str = "glass",
    t_end: float = 0.2,
    kernel: str = "cubic",
    eta: float | None = None,
    viscosity: ArtificialViscosity | None = None,
    courant: float = 0.5,
    parallel: bool = True,
) -> Scene:
    """A Riemann problem in three dimensions: a tube along x, periodic in y and z.

    Particles of equal mass fill the tube with tiles of a periodic glass
    (:func:`sphastro.scenes.glass.glass`, ``cross_section**3`` particles) or of a cubic
    lattice (``initial="lattice"``): one tile across on the right, and
    ``k = round((rho_L/rho_R)^(1/3))`` across on the left over the same width, stretched
    along x by ``rho_L / (k^3 rho_R)`` for equal masses (1 for Sod, whose density ratio
    is 2^3). The domain along x is periodic and lengthened exactly as in
    :func:`shock_tube`.

    A lattice is biased here: the rarefaction stretches it 2.35x along x only, and the
    isotropic kernel then over-estimates the density of its layers by 10%, at every
    resolution (the plateau pressure comes out 29% high); use the glass for validation.

    Parameters
    ----------
    layers : int
        Left-state lattice layers per unit length along x: the resolution.
    cross_section : int
        Right-state particles across the square cross-section (>= 4; the box must be at
        least two kernel supports wide).
    initial : {"glass", "lattice"}
        Initial particle arrangement.
    left, right, gamma, diaphragm, t_end, kernel, eta, viscosity, courant, parallel
        As in :func:`shock_tube`.
    """
    check_arguments("shock_tube_3d", locals())
    left = _state(left, "left")
    right = _state(right, "right")
    eos = IdealGas(gamma)
    for label, val, least in (("layers", layers, 10), ("cross_section", cross_section, 4)):
        if isinstance(val, bool) or int(val) != val or val < least:
            raise ValueError(f"{label}: must be an integer >= {least}, got {val!r}")
    _check_tube(diaphragm, t_end)
    hydro = Hydrodynamics(
        eos, kernel=kernel, eta=eta, viscosity=viscosity, courant=courant, parallel=parallel
    )
    if initial not in ("glass", "lattice"):
        raise ValueError(f"initial: choose 'glass' or 'lattice', got {initial!r}")
    x0 = float(diaphragm)
    n_side = int(cross_section)
    if initial == "glass":
        tile = glass(n_side**3, dim=3)
    else:
        g = (np.arange(n_side) + 0.5) / n_side
        tile = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    k_l = max(1, round((left[0] / right[0]) ** (1.0 / 3.0)))
    a_l = 1.0 / layers  # left-state particle spacing
    width = k_l * n_side * a_l
    mass = left[0] * a_l**3
    # Tile lengths along x that give both sides the same particle mass.
    len_l = mass * n_side**3 / (left[0] * (width / k_l) ** 2)
    len_r = mass * n_side**3 / (right[0] * width**2)
    eta3 = hydro.eta_for(3)
    spacing_l = (mass / left[0]) ** (1 / 3)
    spacing_r = (mass / right[0]) ** (1 / 3)
    x_lo, x_hi = _periodic_extent(
        left, right, gamma, x0, t_end, spacing_l, spacing_r, hydro.kappa * eta3
    )
    n_l = math.ceil((x0 - x_lo) / len_l)
    n_r = math.ceil((x_hi - x0) / len_r)
    check_memory((n_l * k_l**2 + n_r) * n_side**3, "hydro_3d", "layers, cross_section and "
                 "t_end (the periodic domain grows with t_end)",
                 advice="use fewer layers, a smaller cross_section or a shorter t_end")  # fmt: skip
    xs = []
    for n_tiles, k, length, sign in ((n_l, k_l, len_l, -1), (n_r, 1, len_r, 1)):
        side = width / k
        for it in range(n_tiles):
            # The it-th tile from the diaphragm: [x0 + it L, x0 + (it+1) L] on the right,
            # [x0 - (it+1) L, x0 - it L] on the left.
            x_start = x0 + it * length if sign > 0 else x0 - (it + 1) * length
            for iy in range(k):
                for iz in range(k):
                    xs.append(tile * [length, side, side] + [x_start, iy * side, iz * side])
    pos = np.concatenate(xs)
    is_left = pos[:, 0] < x0
    rho = np.where(is_left, left[0], right[0])
    vel = np.zeros_like(pos)
    vel[:, 0] = np.where(is_left, left[1], right[1])
    pres = np.where(is_left, left[2], right[2])
    spacing = np.where(is_left, spacing_l, spacing_r)
    particles = Particles(
        positions=pos,
        velocities=vel,
        masses=np.full(len(pos), mass),
        internal_energy=eos.internal_energy(rho, pres),
        smoothing_length=eta3 * spacing,
    )
    length_x = n_l * len_l + n_r * len_r
    box = Box.periodic_box([x0 - n_l * len_l, 0.0, 0.0], [length_x, width, width])
    in_tube = int(np.count_nonzero(np.abs(pos[:, 0]) <= 0.5))
    return Scene(
        particles=particles,
        physics=[hydro],
        units=UnitSystem.dimensionless(),
        box=box,
        name="shock_tube_3d",
        t_end=float(t_end),
        parameters={
            "left": list(left),
            "right": list(right),
            "gamma": float(gamma),
            "diaphragm": x0,
            "n_particles": in_tube,
            "n_in_tube": in_tube,
            "n_total": int(len(pos)),
            "layers": int(layers),
            "cross_section": int(cross_section),
            "initial": initial,
            "particle_mass": mass,
            "domain": [float(box.lo[0]), float(box.lo[0] + box.size[0])],
            "kernel": kernel,
            "t_end": float(t_end),
        },
    )


def exact_solution(scene: Scene) -> RiemannSolution:
    """The exact Riemann solution for a shock-tube scene."""
    p = scene.parameters
    return solve(tuple(p["left"]), tuple(p["right"]), p["gamma"])


def l1_errors(table: QTable, half_width: float = L1_HALF_WIDTH) -> dict[str, float]:
    r"""Volume-weighted L1 errors over :math:`|x| \le` ``half_width``:

    .. math::

        L_1(q) = \frac{\sum_i V_i |q_i - q_\mathrm{exact}(x_i)|}{\sum_i V_i},
        \qquad V_i = m_i / \rho_i .
    """
    x = np.asarray(table["x"])
    sel = np.abs(x) <= half_width
    vol = np.asarray(table["mass"])[sel] / np.asarray(table["density"])[sel]
    out = {}
    for q in ("density", "velocity", "pressure"):
        err = np.abs(np.asarray(table[q])[sel] - np.asarray(table[f"exact_{q}"])[sel])
        out[q] = float(np.sum(vol * err) / np.sum(vol))
    return out


def _l1_undefined(sim: Simulation) -> str:
    """Why the L1 errors of a 1D tube mean nothing ("" if they do): an initial state
    sampled by fewer particles than one kernel holds
    (:meth:`~sphastro.physics.Hydrodynamics.expected_neighbours`) is not resolved, and
    the volume-weighted errors there, tiny in absolute terms, hide relative errors of
    order one (a near-vacuum side)."""
    counts = sim.scene.parameters.get("state_particles")
    if counts is None or sim.particles.dim != 1:
        return ""
    hydro = sim.ctx.provider("density")
    least = hydro.expected_neighbours(1)
    for name, count in zip(("left", "right"), counts, strict=True):
        if count < least:
            return (f"the {name} state is sampled by {count:.2g} particles in the tube, fewer "
                    f"than one kernel holds ({least:.1f}): it is not resolved")  # fmt: skip
    return ""


def results_table(sim: Simulation) -> QTable:
    """The particles of a finished shock-tube run beside the exact solution.

    Columns: ``x, density, velocity, pressure, internal_energy, smoothing_length, mass,
    exact_density, exact_velocity, exact_pressure``; meta: time, gamma, N, kernel, L1
    errors (NaN, with the reason in ``L1_undefined``, where a state is not resolved),
    wall time, steps, conservation and the per-module timers.
    """
    p = sim.particles
    x = p.positions[:, 0]
    order = np.argsort(x)
    ref = exact_solution(sim.scene)
    rho_e, v_e, p_e = ref.sample(x[order], sim.time, sim.scene.parameters["diaphragm"])
    f = p.fields
    table = QTable(
        {
            "x": x[order],
            "density": f["density"][order],
            "velocity": p.velocities[order, 0],
            "pressure": f["pressure"][order],
            "internal_energy": p.internal_energy[order],
            "smoothing_length": p.smoothing_length[order],
            "mass": p.masses[order],
            "exact_density": rho_e,
            "exact_velocity": v_e,
            "exact_pressure": p_e,
        }
    )
    errors = l1_errors(table)
    undefined = _l1_undefined(sim)
    if undefined:
        errors = dict.fromkeys(errors, float("nan"))
    meta = sim.metadata()
    table.meta.update(
        {
            "time": sim.time,
            "gamma": sim.scene.parameters["gamma"],
            "N": sim.scene.parameters["n_particles"],
            "kernel": sim.scene.parameters["kernel"],
            "L1_density": errors["density"],
            "L1_velocity": errors["velocity"],
            "L1_pressure": errors["pressure"],
            "L1_region": f"|x| <= {L1_HALF_WIDTH}",
            "L1_undefined": undefined,
            "wall_time": meta["wall_time"],
            "steps": sim.steps,
            "energy_relative_change": meta["energy_relative_change"],
            "momentum_change": meta["momentum_change"],
            "run": meta,
        }
    )
    return table
