r"""The collision's cost: wall time per particle update, by component, and its accuracy.

Runs ``sphastro collide`` (two n = 1 Jupiters head-on at the mutual escape speed from
4 R_J apart, three levels of individual time steps, to 20 h) in this process with its
defaults, or at fewer particles (``quick``), and reads back its ``diagnostics.ecsv``:
the wall time of the run itself (without relaxation and compilation), steps, particle
updates, and the seconds of each timer, next to what the run got right: the energy
error :math:`|\Delta E/E|`, the bound remnant, the ejecta and the pre-contact orbit
against rebound. The cost per particle update,

.. math::

    c = \frac{t_\mathrm{wall}}{\sum_\mathrm{steps} N_\mathrm{active}},

is what the next change to the code is judged by (with the accuracy columns unchanged).
``benchmarks/collision.py`` runs the same and keeps the default run in
``docs/data/bench_collision.ecsv``.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
from pathlib import Path

import astropy.units as u
import numba
import numpy as np
from astropy.table import QTable

from . import machine_meta

NAME = "collision"
#: The timers of the run that make its cost, in the order of the plot.
TIMERS = ("self_gravity/tree_walk", "self_gravity/tree_build", "hydro/forces", "hydro/density",
          "hydro/neighbour_search", "hydro/verlet_test", "integration")  # fmt: skip
#: The step criteria whose shares of the particle steps the table keeps.
STEP_LIMITS = ("hydro/courant", "hydro/energy", "acceleration")
#: The full study: the default ``sphastro collide``.
FULL = ({"n_particles": 20_000},)
#: ``--quick``: 4000 particles to the same 20 h (about a minute on 2 cores).
QUICK = ({"n_particles": 4000},)


def timer_column(name: str) -> str:
    """The table column of a timer's seconds (``hydro/forces`` -> ``t_hydro_forces``)."""
    return "t_" + name.replace("/", "_")


def limit_column(name: str) -> str:
    """The table column of a step criterion's share (``hydro/courant`` ->
    ``steps_by_hydro_courant``)."""
    return "steps_by_" + name.replace("/", "_")


def one(extra=(), output=None) -> dict:
    """Run ``sphastro collide`` with the options ``extra`` (strings) and return its
    numbers (see the module docstring; times in s). Its outputs (diagnostics,
    snapshots) go to a temporary directory, or to ``output`` (kept) if given."""
    from ..cli import main as sphastro

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "collision" if output is None else Path(output)
        with contextlib.redirect_stdout(io.StringIO()):  # the command's own summary
            status = sphastro(["collide", "--output", str(out), "--no-plot", "-q", *extra])
        if status:
            raise RuntimeError(f"sphastro collide {' '.join(extra)} failed ({status})")
        d = QTable.read(out / "diagnostics.ecsv")
    return numbers(d)


def numbers(d: QTable) -> dict:
    """The row of the study from a collision's diagnostics table (``diagnostics.ecsv``,
    or :attr:`CollisionRun.diagnostics <sphastro.runs.CollisionRun>`; times in s)."""
    m, run = d.meta, d.meta["run"]
    relaxation = u.Quantity(m.get("relaxation_wall_time", 0 * u.s))
    row = {
        "n_particles": int(run["n_particles"]),
        "t_end_h": float(d["time"][-1].to_value(u.h)),
        "threads": numba.get_num_threads(),
        "wall_time": float(u.Quantity(run["wall_time"]).to_value(u.s)),
        "relaxation_wall_time": float(relaxation.to_value(u.s)),
        "steps": int(run["steps"]),
        "particle_updates": int(run["particle_updates"]),
        "energy_relative_change": float(m["energy_relative_change"]),
        "bound_mass_mjup": float(d["bound_mass"][-1].to_value(u.M_jup)),
        "ejected_mass_fraction": float(m["ejected_mass_fraction"]),
        "max_ejecta_speed_kms": float(u.Quantity(m["max_ejecta_speed"]).to_value(u.km / u.s)),
        "precontact_orbit_error": float(m["max_precontact_separation_error"] or np.nan),
    }
    row["us_per_update"] = row["wall_time"] / row["particle_updates"] * 1e6
    # The energy error 3 h in, after contact (the default contact is at 0.8 h): the
    # contact's share of the final error.
    t = d["time"].to_value(u.h)
    e = d["total_energy"].value
    row["final_energy_relative_change"] = float(abs(e[-1] - e[0]) / abs(e[0]))
    row["energy_error_3h"] = (
        float(abs(e[np.argmin(abs(t - 3.0))] - e[0]) / abs(e[0])) if t[-1] >= 3.0 else np.nan
    )
    limits = run.get("step_limits", {})
    total = sum(limits.values()) or 1
    for name in STEP_LIMITS:
        row[limit_column(name)] = limits.get(name, 0) / total
    timers = run["timers"]
    # How often the Verlet lists were built (0: no hydro timers, as in a point-mass run).
    row["neighbour_builds"] = int(timers.get("hydro/neighbour_search", {}).get("calls", 0))
    # Why they were built, and how often the direct checks kept them (runs since
    # 2026-12-25; -1 where the metadata has no such count).
    lists = run.get("neighbour_lists", {})
    for key in ("builds_bound", "builds_check", "builds_grow", "kept_by_checks"):
        row[f"lists_{key}"] = int(lists.get(key, -1))
    # Re-sorts of the particles along the Morton curve (one more list build each).
    row["resorts"] = int(run.get("resorts", 0))
    for name in TIMERS:
        entry = timers.get(name)
        row[timer_column(name)] = (
            float(u.Quantity(entry["wall_time"]).to_value(u.s)) if entry else np.nan
        )
    return row


def options(setting: dict) -> list[str]:
    """``sphastro collide`` options of one setting (``{"n_particles": 4000}`` ->
    ``["--n-particles", "4000"]``)."""
    out = []
    for key, value in setting.items():
        out += ["--" + key.replace("_", "-"), str(value)]
    return out


def run(quick: bool = False, *, settings=None, log=None) -> QTable:
    """The study: each setting (options of ``sphastro collide``; default: the default
    collision, ``quick``: 4000 particles) run once."""
    settings = settings or (QUICK if quick else FULL)
    rows = []
    for setting in settings:
        rows.append(one(options(setting)))
        if log:
            keys = ("n_particles", "wall_time", "steps", "us_per_update",
                    "energy_relative_change")  # fmt: skip
            log({k: rows[-1][k] for k in keys})
    table = QTable(rows=rows)
    for col in ("wall_time", "relaxation_wall_time", *map(timer_column, TIMERS)):
        table[col].unit = "s"
    table["us_per_update"].unit = "us"
    table.meta.update(machine_meta())
    table.meta.update({"study": NAME, "problem": "sphastro collide (defaults but N)",
                       "settings": [dict(s) for s in settings]})  # fmt: skip
    return table


def plot(table, path) -> None:
    """Microseconds per particle update, by timer (stacked), one bar per run."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def value(col, k):
        return float(getattr(table[col][k], "value", table[col][k]))

    fig, ax = plt.subplots(figsize=(9, 1.9 + 0.5 * len(table)))
    labels = []
    for k in range(len(table)):
        updates = value("particle_updates", k)
        left = 0.0
        for j, name in enumerate(TIMERS):
            w = value(timer_column(name), k) / updates * 1e6
            if np.isfinite(w):
                ax.barh(k, w, left=left, color=f"C{j}", label=name if k == 0 else None)
                left += w
        other = value("us_per_update", k) - left
        ax.barh(k, max(other, 0.0), left=left, color="0.8", label="other" if k == 0 else None)
        labels.append(f"N = {int(value('n_particles', k))}\n"
                      f"|dE/E| = {value('energy_relative_change', k):.1e}")  # fmt: skip
    ax.set_yticks(range(len(table)), labels, fontsize=8)
    ax.set_xlabel("wall time per particle update [µs]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_title("sphastro collide: where the time goes", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
