r"""Sod's shock tube: L1 error against wall time for N x kernel x viscosity switch.

Every setting runs Sod's test (t = 0.2) once at each N and records the volume-weighted
L1 errors of density, velocity and pressure over :math:`|x| \le 0.4` against the exact
Riemann solution (:func:`sphastro.scenes.l1_errors`), the number of steps and the wall
time of :meth:`~sphastro.Simulation.run` (compilation excluded: the simulation compiles
its step when it is built). The convergence order of each setting is the slope of
:math:`\log L_1(\rho)` against :math:`\log N`. "switch off" is a constant
:math:`\alpha = 1` (``ArtificialViscosity(switch="none")``), "on" the Morris & Monaghan
switch (:math:`\alpha` between 0.1 and 1).
"""

from __future__ import annotations

import numpy as np
from astropy.table import QTable

from ..physics.hydro import ArtificialViscosity
from ..scenes.sod import results_table, shock_tube
from ..simulation import Simulation
from . import machine_meta

NAME = "sod"
FULL = {
    "sizes": (250, 500, 1000, 2000, 4000, 8000),
    "kernels": ("cubic", "quintic", "wendland2", "wendland4"),
    "switches": ("morris-monaghan", "none"),
}
QUICK = {"sizes": (250, 500, 1000), "kernels": ("cubic", "wendland2"),
         "switches": ("morris-monaghan", "none")}  # fmt: skip


def one(n: int, kernel: str, switch: str, parallel: bool = True) -> dict:
    """One Sod run: its errors, steps and wall time."""
    scene = shock_tube(
        n_particles=n, kernel=kernel, viscosity=ArtificialViscosity(switch=switch),
        parallel=parallel,
    )  # fmt: skip
    sim = Simulation(scene, progress=False).run()
    m = results_table(sim).meta
    return {
        "N": n,
        "kernel": kernel,
        "switch": "on" if switch != "none" else "off",
        "L1_density": m["L1_density"],
        "L1_velocity": m["L1_velocity"],
        "L1_pressure": m["L1_pressure"],
        "energy_relative_change": m["energy_relative_change"],
        "steps": sim.steps,
        "wall_time": sim.wall_time,
    }


def run(quick: bool = False, *, sizes=None, kernels=None, switches=None,
        parallel: bool = True, log=None) -> QTable:  # fmt: skip
    """The study (``quick``: N <= 1000, two kernels); returns one row per run."""
    cfg = QUICK if quick else FULL
    sizes = sizes or cfg["sizes"]
    rows = []
    for kernel in kernels or cfg["kernels"]:
        for switch in switches or cfg["switches"]:
            for n in sizes:
                rows.append(one(int(n), kernel, switch, parallel))
                if log:
                    log(rows[-1])
    table = QTable(rows=rows)
    table["wall_time"].unit = "s"
    table.meta.update(machine_meta())
    table.meta.update(
        {
            "study": NAME,
            "problem": "Sod (1, 0, 1) | (0.125, 0, 0.1), gamma 1.4, t = 0.2",
            "L1_region": "|x| <= 0.4",
            "orders": convergence_orders(table),
            "pareto": [int(i) for i in pareto_front(table)],
        }
    )
    return table


def settings(table) -> list[tuple[str, str]]:
    """The (kernel, switch) settings in the table, in order of appearance."""
    seen = []
    for k, s in zip(table["kernel"], table["switch"], strict=True):
        if (str(k), str(s)) not in seen:
            seen.append((str(k), str(s)))
    return seen


def convergence_orders(table, column: str = "L1_density") -> dict[str, float]:
    """Fitted order p of L1 ~ N^-p for each setting (key ``"kernel/switch"``)."""
    out = {}
    for kernel, switch in settings(table):
        sel = (table["kernel"] == kernel) & (table["switch"] == switch)
        n = np.asarray(table["N"][sel], dtype=float)
        if n.size >= 2:
            err = np.asarray(table[column][sel], dtype=float)
            out[f"{kernel}/{switch}"] = float(-np.polyfit(np.log(n), np.log(err), 1)[0])
    return out


def pareto_front(table, column: str = "L1_density") -> np.ndarray:
    """Rows no other row beats in both wall time and error, by increasing wall time."""
    t = np.asarray(table["wall_time"].value if hasattr(table["wall_time"], "unit")
                   else table["wall_time"], dtype=float)  # fmt: skip
    e = np.asarray(table[column], dtype=float)
    front, best = [], np.inf
    for i in np.argsort(t, kind="stable"):
        if e[i] < best:
            front.append(i)
            best = e[i]
    return np.array(front, dtype=int)


def plot(table, path) -> None:
    """L1(density) against wall time, one curve per setting, the Pareto front marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(table["wall_time"].value if hasattr(table["wall_time"], "unit")
                   else table["wall_time"], dtype=float)  # fmt: skip
    fig, ax = plt.subplots(figsize=(6.5, 4.6))
    orders = convergence_orders(table)
    for j, (kernel, switch) in enumerate(settings(table)):
        sel = (np.asarray(table["kernel"]) == kernel) & (np.asarray(table["switch"]) == switch)
        ax.plot(t[sel], np.asarray(table["L1_density"])[sel], marker="o", ms=4,
                ls="-" if switch == "on" else "--", color=f"C{j // 2}",
                label=f"{kernel}, switch {switch} (order {orders.get(f'{kernel}/{switch}', np.nan):.2f})")  # fmt: skip  # noqa: E501
    front = pareto_front(table)
    ax.plot(t[front], np.asarray(table["L1_density"])[front], color="k", lw=3, alpha=0.25,
            label="Pareto front")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time [s]")
    ax.set_ylabel(r"$L_1(\rho)$")
    ax.set_title("Sod shock tube, t = 0.2: accuracy against cost", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
