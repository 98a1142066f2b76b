"""Re-measure the slow and timed numbers of the docs and store them in docs/data.

Each section prints a table and, with ``--write DIR``, writes ``DIR/docs_SECTION.ecsv``
(meta: machine, cpus, threads, date, command, what). The pages read these files when the
docs build (docs/_ext/datavalues.py); quick, deterministic numbers are computed at build
time instead (docs/_ext/docnumbers.py).

Sections: toro, eta, hard_cases, ns_cost, ns_convergence, ns_energy, hydro3d, planet,
sod3d.

    python benchmarks/docs_numbers.py --write docs/data [--sections toro eta ...]
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
import traceback
from pathlib import Path

import astropy.units as u
import numba
import numpy as np
from astropy.table import Table

from sphastro import Particles, PointMasses, Scene, Simulation, UnitSystem, scenes
from sphastro.reference import riemann

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

TORO = {
    1: ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 0.25),
    2: ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), 0.15),
    3: ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), 0.012),
    4: ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), 0.035),
    5: ((5.99924, 19.5975, 460.894), (5.99242, -6.19633, 46.0950), 0.035),
}


def _scales(left, right):
    """The problem's density, speed and pressure scales (as tests/test_hard_cases.py)."""
    smin, smax = riemann.solve(left, right, 1.4).wave_speeds()
    return (max(left[0], right[0]),
            max(abs(left[1]), abs(right[1]), abs(smin), abs(smax)),
            max(left[2], right[2]))  # fmt: skip


def toro():
    """Toro's five tests at N = 1000 (validation page) and N = 400 (hard cases)."""
    rows = []
    for n in (1000, 400):
        for k, (left, right, t_end) in TORO.items():
            sim = Simulation(scenes.shock_tube(left, right, n_particles=n, t_end=t_end),
                             progress=False).run()  # fmt: skip
            table = scenes.results_table(sim)
            m = table.meta
            x = np.asarray(table["x"])
            rho = np.asarray(table["density"])
            scale = _scales(left, right)
            rows.append({
                "test": k, "N": n, "t_end": t_end,
                "L1_density": m["L1_density"], "L1_velocity": m["L1_velocity"],
                "L1_pressure": m["L1_pressure"],
                "L1_density_scaled": m["L1_density"] / scale[0],
                "L1_velocity_scaled": m["L1_velocity"] / scale[1],
                "L1_pressure_scaled": m["L1_pressure"] / scale[2],
                "steps": m["steps"], "energy_relative_change": m["energy_relative_change"],
                "min_density": rho.min(), "min_density_centre": rho[np.abs(x) < 0.2].min(),
                "min_internal_energy": float(np.min(table["internal_energy"])),
                "min_velocity": float(np.min(table["velocity"])),
                "min_velocity_centre": float(np.min(np.asarray(table["velocity"])[x > 0])),
                "wall_time": float(u.Quantity(m["wall_time"]).to_value(u.s)),
            })  # fmt: skip
    return rows, "Toro (2009) tests 1-5, default settings, N = 1000 and 400"


ETA = [("cubic", 1.0), ("cubic", 1.1), ("cubic", 1.2), ("quintic", 0.9), ("quintic", 1.0)]


def eta():
    rows = []
    for kernel, value in ETA:
        for n in (250, 500, 1000, 2000, 4000):
            sim = Simulation(scenes.shock_tube(n_particles=n, kernel=kernel, eta=value),
                             progress=False).run()  # fmt: skip
            m = scenes.results_table(sim).meta
            rows.append({"kernel": kernel, "eta": value, "N": n,
                         "L1_density": m["L1_density"], "L1_velocity": m["L1_velocity"],
                         "L1_pressure": m["L1_pressure"], "steps": m["steps"]})  # fmt: skip
    return rows, "Sod, t = 0.2, default settings (Courant 0.5) but kernel and eta"


def _kv(rows, case, **values):
    for quantity, value in values.items():
        rows.append({"case": case, "quantity": quantity, "value": float(value)})


def hard_cases():
    """The slow cases of docs/hard_cases.rst, as (case, quantity, value) rows."""
    from sphastro.reference import sedov
    from sphastro.scenes.evrard import evrard
    from sphastro.scenes.planets import density_error
    from sphastro.scenes.sedov import sedov as sedov_scene
    from sphastro.scenes.sedov import shock_radius

    rows = []
    for n_side, bins in ((16, 0), (24, 0), (16, 4)):
        sim = Simulation(sedov_scene(n_side, t_end=0.05), progress=False, time_bins=bins)
        ratio = []
        for t in (0.0375, 0.05):
            sim.run(t)
            ratio.append(shock_radius(sim.particles) / float(sedov.shock_radius(t)))
        _kv(rows, f"sedov{n_side}_K{bins}", r1=ratio[0], r2=ratio[1], steps=sim.steps,
            energy=sim.conservation()["energy_relative_change"])  # fmt: skip

    sim = Simulation(evrard(1000, t_end=1.2), progress=False)
    e0 = sim.energy()["total"]
    worst, rho_max = 0.0, 0.0
    rho0 = float(sim.particles.fields["density"].max())
    for t in np.arange(0.1, 1.2 + 1e-9, 0.1):
        sim.run(t)
        worst = max(worst, abs(sim.energy()["total"] - e0) / abs(e0))
        rho_max = max(rho_max, float(sim.particles.fields["density"].max()))
    _kv(rows, "evrard1000", e0=e0, worst=worst, central_up=rho_max / rho0)

    tiny = scenes.planet(n_particles=600, tolerance=0.08, progress=False)
    sim = Simulation(tiny.scene(t_end=3.0 * tiny.dynamical_time), progress=False).run()
    p = sim.particles
    r = np.linalg.norm(p.positions - p.positions.mean(0), axis=1)
    phi = sim.modules[1].output_fields(p)["potential"]
    v = p.velocities - (p.masses[:, None] * p.velocities).sum(0) / p.masses.sum()
    bound = np.all(0.5 * np.sum(v**2, axis=1) + phi < 0)
    _kv(rows, "planet600", r_max=r.max(), bound=bound, relaxed=tiny.density_error(),
        error=density_error(p, tiny.profile),
        energy=sim.conservation()["energy_relative_change"])  # fmt: skip

    sc = scenes.kepler(0.99, mass_ratio=1.0)
    sim = Simulation(sc, progress=False)
    errs = []
    for k in (1, 2, 3):
        sim.run(k * sc.parameters["period"])
        errs.append(sim.conservation()["energy_relative_change"])
    _kv(rows, "kepler099", e1=errs[0], e2=errs[1], e3=errs[2])

    for eta_value in (0.003, 0.01):
        x = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
        grav = PointMasses(1.0, softening=0.1, eta=eta_value)
        sim = Simulation(Scene(Particles(x, np.zeros_like(x), masses=0.5), [grav],
                               UnitSystem.dimensionless()), progress=False)  # fmt: skip
        worst = 0.0
        for t in np.arange(0.1, 4.5 + 1e-9, 0.1):
            sim.run(t)
            worst = max(worst, sim.conservation()["energy_relative_change"])
        _kv(rows, f"softened_eta{eta_value}", worst=worst)

    from neighbours import per_step

    for eta_value in (0.8, None, 2.0):
        sim, hydro = _box(eta=eta_value)
        listed = float(np.median(hydro.neighbour_count))
        pairs = float(hydro.neighbour_count.sum())
        sim.run(sim.time + 0.05)
        rho = sim.particles.fields["density"]
        step = per_step(sim, 10)
        _kv(rows, f"eta{eta_value or 'default'}", listed=listed,
            density_error=np.abs(rho - 1).max(), us_per_pair=step / pairs * 1e6)  # fmt: skip

    base, _ = _box(periodic=False)
    far, _ = _box(periodic=False, extra=np.array([[20.5, 0.5, 0.5]]))
    h = far.particles.smoothing_length
    isfar = far.particles.ids == 12**3
    _kv(rows, "far_particle", h_far=h[isfar][0], h_cube=np.median(h[~isfar]),
        step=per_step(far, 10), step_alone=per_step(base, 10))  # fmt: skip

    sc = scenes.collision(tiny, tiny, impact_parameter=0.9, velocity=2.0, t_end=6 * u.h)
    sim = Simulation(sc, progress=False)
    sim.run(sc.t_end * 0.1)
    early = per_step(sim, 10)
    sim.run(sc.t_end)
    late = per_step(sim, 10)
    r = np.linalg.norm(sim.particles.positions, axis=1)
    t = sim.timers
    _kv(rows, "grazing", r_max=r.max(), step_early=early, step_late=late,
        energy=sim.conservation()["energy_relative_change"], steps=sim.steps,
        rebuilds=t.calls.get("hydro/neighbour_search", 0),
        search_s=t.seconds.get("hydro/neighbour_search", 0.0),
        hydro_s=t.seconds.get("hydro", 0.0))  # fmt: skip
    return rows, "hard cases of docs/hard_cases.rst (one run each; times in s per step)"


def _box(n_side=12, eta=None, extra=None, periodic=True, seed=1):
    """Uniform gas on a lattice with 1% random velocities, and its hydro module."""
    from sphastro.scenes.boxes import lattice_gas

    scene = lattice_gas(n_side, eta=eta, extra=extra, periodic=periodic, seed=seed)
    return Simulation(scene, progress=False), scene.physics[0]


def ns_cost():
    import navier_stokes

    rows = []
    for dim, n_side in ((2, 64), (3, 16)):
        table, n = navier_stokes.cost(n_side, dim, 50, parallel=False, repeat=2)
        for label, total, hydro, visc, cond in table:
            rows.append({"dim": dim, "N": n, "modules": label, "total": total,
                         "hydro": hydro, "viscosity": visc, "conduction": cond})  # fmt: skip
    return rows, "us per particle update, one thread, cubic, noisy periodic lattice"


def ns_convergence():
    import navier_stokes

    rows = []
    for label, kernel, n, npart, steps, err, wall in navier_stokes.convergence(False, False):
        rows.append({"scene": label, "kernel": kernel, "N": n, "particles": npart,
                     "steps": steps, "rate_error": err, "wall_time": wall})  # fmt: skip
    return rows, "decay-rate error, measured / analytic - 1, one thread"


def ns_energy():
    import navier_stokes

    rows = [{"C_visc": c, "steps": s, "kinetic_lost": k, "energy_error": e}
            for c, s, k, e in navier_stokes.energy(False)]  # fmt: skip
    return rows, "shear wave N = 32, A = 0.1 c_s: |dE| / dE_kin lost"


def hydro3d():
    import hydro3d as h3

    rows = []
    for n in (10_000, 100_000):
        for threads in (1, 2):
            n_p, step, dens, forc, build, builds, ngb = h3.measure(n, threads, 5)
            rows.append({"N": n_p, "threads": threads, "step": step, "density": dens,
                         "forces": forc, "rebuild": build, "neighbours": ngb,
                         "sorted": True, "kind": "cost"})  # fmt: skip
    numba.set_num_threads(1)
    for sort in (False, True):
        sim = Simulation(h3.box_of_gas(100_000), progress=False, sort=sort)
        sim.step(sim.timestep())
        t0 = time.perf_counter()
        for _ in range(5):
            sim.step(sim.timestep())
        step = (time.perf_counter() - t0) / 5 / sim.particles.n * 1e6
        rows.append({"N": sim.particles.n, "threads": 1, "step": step, "density": np.nan,
                     "forces": np.nan, "rebuild": np.nan, "neighbours": np.nan,
                     "sorted": sort, "kind": "sort"})  # fmt: skip
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return rows, "3D periodic glass box, cubic eta = 1.2, us per particle (N = 1e6 not run)"


def planet():
    from sphastro.scenes.planets import density_error, mass_radius

    rows = []
    for n in (600, 2000):
        pl = scenes.planet(1 * u.M_jup, 1 * u.R_jup, n_particles=n, progress=False)
        rows.append({"N": n, "t": -1.0, "density_error": pl.density_error(),
                     "r90": np.nan, "r_max": np.nan, "energy": np.nan,
                     "t_relax": pl.relaxation[-1]["time_dynamical"]})  # fmt: skip
    pl = scenes.planet(1 * u.M_jup, 1 * u.R_jup, 10_000, tolerance=0.015, progress=False)
    sim = Simulation(pl.scene(), progress=False)
    r90_0 = mass_radius(sim.particles, 0.9)
    for t in np.arange(0.0, 10.0 + 1e-9, 1.0):
        sim.run(t * pl.dynamical_time)
        p = sim.particles
        r = np.linalg.norm(p.positions - p.positions.mean(0), axis=1)
        rows.append({"N": p.n, "t": t, "density_error": density_error(p, pl.profile),
                     "r90": mass_radius(p, 0.9) / r90_0, "r_max": r.max(),
                     "energy": sim.conservation()["energy_relative_change"],
                     "t_relax": pl.relaxation[-1]["time_dynamical"]})  # fmt: skip
    return rows, ("n = 1 Jupiter: relaxed (t = -1, default tolerance for N = 600, 2000) "
                  "and 1e4 (tolerance 0.015) evolved adiabatically, t in t_dyn")  # fmt: skip


def sod3d():
    """3D Sod (tube along x, periodic in y and z) on a lattice and on a glass."""
    exact = riemann.solve((1, 0, 1), (0.125, 0, 0.1), 1.4)
    rows = []
    for layers in (50, 100):
        for initial in ("lattice", "glass"):
            scene = scenes.shock_tube_3d(layers=layers, cross_section=8, initial=initial)
            sim = Simulation(scene, progress=False).run()
            table = scenes.results_table(sim)
            m = table.meta
            x = np.asarray(table["x"])
            sel = (x > -0.05) & (x < 0.1)
            rows.append({"initial": initial, "layers": layers, "N": sim.particles.n,
                         "L1_density": m["L1_density"], "L1_velocity": m["L1_velocity"],
                         "L1_pressure": m["L1_pressure"],
                         "plateau_pressure": np.asarray(table["pressure"])[sel].mean(),
                         "exact_pressure": exact.p_star, "steps": m["steps"],
                         "energy_relative_change": m["energy_relative_change"],
                         "momentum_change": m["momentum_change"]})  # fmt: skip
    return rows, "3D Sod, t = 0.2, cross-section 8, plateau: mean P over -0.05 < x < 0.1"


SECTIONS = {f.__name__: f for f in (toro, eta, hard_cases, ns_cost, ns_convergence,
                                     ns_energy, hydro3d, planet, sod3d)}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, help="write docs_SECTION.ecsv files to this folder")
    ap.add_argument("--sections", nargs="+", choices=list(SECTIONS), default=list(SECTIONS))
    args = ap.parse_args()
    for name in args.sections:
        t0 = time.perf_counter()
        try:
            rows, what = SECTIONS[name]()
        except Exception:  # report, go on with the other sections
            traceback.print_exc()
            continue
        table = Table(rows=rows)
        table.meta.update({
            "machine": platform.platform(), "cpus": os.cpu_count(),
            "threads": numba.get_num_threads(),
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "command": "python benchmarks/docs_numbers.py " + " ".join(sys.argv[1:]),
            "what": what, "section_wall_time_s": round(time.perf_counter() - t0, 1),
        })  # fmt: skip
        print(f"\n== {name}: {what} ({time.perf_counter() - t0:.0f} s)")
        table.pprint(max_lines=-1, max_width=-1)
        if args.write:
            args.write.mkdir(parents=True, exist_ok=True)
            table.write(args.write / f"docs_{name}.ecsv", overwrite=True)


if __name__ == "__main__":
    main()
