r"""The Kelvin-Helmholtz instability of McNally, Lyra & Passy (2012), in 2D: a shear test.

Two streams slide past each other in the periodic unit square: a band
:math:`1/4 \le y < 3/4` moving at :math:`+U` between gas moving at :math:`-U`, with the
velocity smoothed over a layer of width :math:`L` (McNally et al. 2012, ApJS 201, 18,
eq. 1):

.. math::

    v_x(y) = \begin{cases}
        -U + U e^{(y' - 1/4)/L} & y' < 1/4 \\
        +U - U e^{(1/4 - y')/L} & y' \ge 1/4
    \end{cases}, \qquad y' = \min(y, 1 - y),

uniform pressure :math:`P_0`, and a seed :math:`v_y = A \sin(4\pi x)` of wavelength
1/2. The seeded mode grows at a rate below the sharp interface's
:math:`\sigma = k\, 2U \sqrt{\rho_1\rho_2}/(\rho_1 + \rho_2)` (:math:`k = 4\pi`; the
smoothing and the gas's compressibility only lower it), and :func:`kh_amplitude`
measures it as McNally et al. do.

Artificial viscosity acts on the shearing pairs that approach each other: a constant
:math:`\alpha = 1` damps the seeded mode at the resolutions of this scene, where the
Balsara limiter (``ArtificialViscosity(balsara=True)``) lets it grow as with little
viscosity (the docs' "Planetary matter" page has the measurement).

The particles have equal masses on square lattices, ``n_side`` points per unit length
outside the band and :math:`\mathrm{round}(n \sqrt{c})` inside, for a density contrast
:math:`c` (the band's density is then :math:`c` to the rounding of that count; the
density jumps at the interfaces, where McNally et al. smooth it too). The scene is
dimensionless: every argument is a plain number.
"""

from __future__ import annotations

import numpy as np

from ..eos import IdealGas
from ..particles import Box, Particles
from ..physics.hydro import ArtificialViscosity, Hydrodynamics
from ..simulation import Scene
from ..units import UnitSystem

__all__ = ["kelvin_helmholtz", "kh_amplitude", "KH_WAVENUMBER"]

#: :math:`k` of the seeded mode (wavelength 1/2).
KH_WAVENUMBER = 4.0 * np.pi


def _lattice(n: int) -> np.ndarray:
    g = (np.arange(n) + 0.5) / n
    return np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)


def kelvin_helmholtz(
    n_side: int = 128,
    *,
    density_contrast: float = 1.0,
    velocity: float = 0.5,
    pressure: float = 2.5,
    layer: float = 0.025,
    amplitude: float = 0.01,
    gamma: float = 5.0 / 3.0,
    t_end: float = 1.0,
    kernel: str = "cubic",
    eta: float | None = None,
    viscosity: ArtificialViscosity | None = None,
    courant: float = 0.5,
    density_estimate: str = "summation",
    parallel: bool = True,
) -> Scene:
    """The Kelvin-Helmholtz test of McNally et al. (2012) in the periodic unit square.

    Parameters
    ----------
    n_side : int
        Lattice points per unit length outside the band (``n_side**2`` particles there
        with a contrast of 1).
    density_contrast : float
        The band's density over the outer gas's, 1 (the default) or more (McNally et
        al. use 2); the outer gas has density 1.
    velocity : float
        :math:`U`, each stream's speed (the shear is :math:`2U`).
    pressure : float
        The uniform pressure :math:`P_0`; the outer gas's sound speed is
        :math:`\\sqrt{\\gamma P_0}`.
    layer : float
        :math:`L`, the width over which the velocity changes.
    amplitude : float
        :math:`A` of the seed :math:`v_y = A \\sin(4\\pi x)`.
    gamma : float
        Adiabatic index.
    t_end : float
        Default end time.
    kernel, eta, viscosity, courant, density_estimate, parallel
        As in :class:`sphastro.Hydrodynamics`; an evolved density starts from each
        side's own (1 and the contrast), sharp at the interfaces.

    Returns
    -------
    Scene
        Hydrodynamics only, 2D, dimensionless. Its parameters hold the arguments and
        ``growth_bound``, the sharp interface's rate :math:`\\sigma`.

    Examples
    --------
    >>> from sphastro import Simulation
    >>> from sphastro.physics.hydro import ArtificialViscosity
    >>> scene = kelvin_helmholtz(96, viscosity=ArtificialViscosity(balsara=True))
    >>> sim = Simulation(scene).run()                            # doctest: +SKIP
    >>> kh_amplitude(sim.particles)                              # doctest: +SKIP
    """
    if isinstance(n_side, bool) or not isinstance(n_side, (int, np.integer)) or n_side < 32:
        raise ValueError(f"n_side: must be an integer >= 32, got {n_side!r}")
    numbers = {"density_contrast": density_contrast, "pressure": pressure, "layer": layer,
               "t_end": t_end, "gamma": gamma, "velocity": velocity,
               "amplitude": amplitude}  # fmt: skip
    for name, val in numbers.items():
        if isinstance(val, bool) or not isinstance(val, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name}: expected a plain number (the scene is dimensionless), "
                            f"got {val!r}")  # fmt: skip
        if not np.isfinite(val) or (val <= 0 and name not in ("velocity", "amplitude")):
            raise ValueError(f"{name}: must be a finite positive number, got {val!r}")
    if layer >= 0.25:
        raise ValueError(f"layer: must be less than 1/4 (the band's half-width), got {layer}")
    if gamma <= 1:
        raise ValueError(f"gamma: must exceed 1, got {gamma}")
    n = int(n_side)
    n_band = int(round(n * np.sqrt(density_contrast)))
    outer = _lattice(n)
    outer = outer[np.abs(outer[:, 1] - 0.5) >= 0.25]
    inner = _lattice(n_band)
    inner = inner[np.abs(inner[:, 1] - 0.5) < 0.25]
    x = np.vstack([outer, inner])
    in_band = np.arange(len(x)) >= len(outer)
    yy = np.minimum(x[:, 1], 1.0 - x[:, 1])
    v = np.zeros_like(x)
    v[:, 0] = np.where(yy < 0.25, -velocity * (1.0 - np.exp((yy - 0.25) / layer)),
                       velocity * (1.0 - np.exp((0.25 - yy) / layer)))  # fmt: skip
    v[:, 1] = amplitude * np.sin(KH_WAVENUMBER * x[:, 0])
    rho = np.where(in_band, (n_band / n) ** 2, 1.0)
    hydro = Hydrodynamics(IdealGas(gamma), kernel=kernel, eta=eta, viscosity=viscosity,
                          courant=courant, density_estimate=density_estimate,
                          parallel=parallel)  # fmt: skip
    particles = Particles(
        x, v, masses=1.0 / n**2, internal_energy=pressure / ((gamma - 1.0) * rho),
        smoothing_length=hydro.eta_for(2) * np.where(in_band, 1.0 / n_band, 1.0 / n),
        fields={"density": rho} if hydro.evolved_density else {},
    )  # fmt: skip
    r1, r2 = 1.0, float((n_band / n) ** 2)
    return Scene(
        particles=particles,
        physics=[hydro],
        units=UnitSystem.dimensionless(),
        box=Box.periodic_box([0.0, 0.0], [1.0, 1.0]),
        name="kelvin_helmholtz",
        t_end=float(t_end),
        parameters={
            "n_side": n, "density_contrast": float(density_contrast), "velocity": velocity,
            "pressure": pressure, "layer": layer, "amplitude": amplitude, "gamma": gamma,
            "growth_bound": KH_WAVENUMBER * 2 * abs(velocity) * np.sqrt(r1 * r2) / (r1 + r2),
        },
    )  # fmt: skip


def kh_amplitude(particles) -> float:
    r"""The seeded mode's amplitude (McNally et al. 2012, eqs. 6-9):

    .. math::

        M = 2\left[\left(\frac{\sum_i s_i}{\sum_i d_i}\right)^2
            + \left(\frac{\sum_i c_i}{\sum_i d_i}\right)^2\right]^{1/2},

    with :math:`s_i = V_i v_{y,i} \sin(4\pi x_i)\, e_i`, :math:`c_i` the same with the
    cosine, :math:`d_i = V_i e_i`, :math:`e_i = e^{-4\pi|y' - 1/4|}`
    (:math:`y' = \min(y_i, 1 - y_i)`) and :math:`V_i = m_i/\rho_i` (the particles'
    volumes; their density once evaluated, else all equal). The seed
    :math:`A\sin(4\pi x)` has :math:`M = A`.
    """
    x, v = particles.positions, particles.velocities
    rho = particles.fields.get("density")
    vol = particles.masses / rho if rho is not None and np.all(rho > 0) else 1.0
    yy = np.minimum(x[:, 1], 1.0 - x[:, 1])
    d = vol * np.exp(-KH_WAVENUMBER * np.abs(yy - 0.25)) * np.ones(len(x))
    s = np.sum(v[:, 1] * np.sin(KH_WAVENUMBER * x[:, 0]) * d)
    c = np.sum(v[:, 1] * np.cos(KH_WAVENUMBER * x[:, 0]) * d)
    return float(2.0 * np.hypot(s, c) / np.sum(d))
