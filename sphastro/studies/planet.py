r"""A relaxed planet in equilibrium: energy drift and profile error against cost.

For each N an n = 1 Jupiter is built and relaxed (:func:`sphastro.scenes.planet`, not
timed), then for each Courant factor evolved without damping as an adiabatic ideal gas
with self-gravity for ``t_dyn`` = 5 dynamical times :math:`\sqrt{R^3/GM}`. Recorded:
:math:`|\Delta E/E|` at the end, the RMS density error against Lane-Emden inside 0.8 R
(:func:`sphastro.scenes.planets.density_error`) at the start and the end, the largest
radius, steps and the wall time of the run. The logic of
``benchmarks/planet_equilibrium.py``, swept over N and the Courant factor.
"""

from __future__ import annotations

import numpy as np
from astropy.table import QTable

from ..scenes.planets import density_error, planet
from ..simulation import Simulation
from . import machine_meta

NAME = "planet"
FULL = {"sizes": (1000, 3000, 10_000), "courants": (0.2, 0.3, 0.5, 0.8), "t_dyn": 5.0}
QUICK = {"sizes": (300, 1000), "courants": (0.3, 0.5), "t_dyn": 5.0}


def one(pl, courant: float, t_dyn: float, parallel: bool = True) -> dict:
    """Evolve the relaxed planet ``pl`` for ``t_dyn`` dynamical times at ``courant``."""
    scene = pl.scene(t_end=t_dyn * pl.dynamical_time, parallel=parallel, courant=float(courant))
    sim = Simulation(scene, progress=False)
    err0 = density_error(sim.particles, pl.profile)
    sim.run()
    p = sim.particles
    r = np.linalg.norm(p.positions - p.positions.mean(0), axis=1)
    return {
        "N": p.n,
        "courant": float(courant),
        "t_dyn": float(t_dyn),
        "energy_relative_change": sim.conservation()["energy_relative_change"],
        "density_error_start": err0,
        "density_error": density_error(p, pl.profile),
        "r_max": float(r.max()),
        "steps": sim.steps,
        "wall_time": sim.wall_time,
    }


def run(quick: bool = False, *, sizes=None, courants=None, t_dyn=None,
        parallel: bool = True, log=None) -> QTable:  # fmt: skip
    """The study (``quick``: N = 300 and 1000, Courant 0.3 and 0.5)."""
    cfg = QUICK if quick else FULL
    t_dyn = cfg["t_dyn"] if t_dyn is None else float(t_dyn)
    rows = []
    for n in sizes or cfg["sizes"]:
        # Coarse planets cannot relax to 1.5%: the tolerance follows the resolution.
        tol = 0.015 if n >= 10_000 else 0.03 if n >= 3000 else 0.08 if n >= 600 else 0.15
        pl = planet(n_particles=int(n), tolerance=tol, parallel=parallel, progress=False)
        for c in courants or cfg["courants"]:
            rows.append(one(pl, c, t_dyn, parallel))
            if log:
                log(rows[-1])
    table = QTable(rows=rows)
    table["wall_time"].unit = "s"
    table.meta.update(machine_meta())
    table.meta.update(
        {
            "study": NAME,
            "problem": "n = 1 Jupiter, relaxed, adiabatic ideal gas + self-gravity (h-softened)",
            "t_dyn": t_dyn,
        }
    )
    return table


def plot(table, path) -> None:
    """|dE/E| and density error against wall time, one curve per N (points: Courant)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    wall = np.asarray(getattr(table["wall_time"], "value", table["wall_time"]), dtype=float)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for j, n in enumerate(sorted(set(np.asarray(table["N"]).tolist()))):
        sel = np.asarray(table["N"]) == n
        for ax, col in zip(axes, ("energy_relative_change", "density_error"), strict=True):
            y = np.asarray(table[col])[sel]
            ax.plot(wall[sel], y, marker="o", color=f"C{j}", label=f"N = {n}")
            for x, yy, c in zip(wall[sel], y, np.asarray(table["courant"])[sel], strict=True):
                ax.annotate(f"C={c:g}", (x, yy), textcoords="offset points", xytext=(3, 3),
                            fontsize=7, color=f"C{j}")  # fmt: skip
    for ax, label in zip(axes, (r"$|\Delta E/E|$ after 5 $t_\mathrm{dyn}$",
                                 "RMS density error (r < 0.8 R)"), strict=True):  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Planet in equilibrium: Courant factor x N", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
