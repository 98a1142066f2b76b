"""Quick, deterministic measurements that the docs compute when they build.

Each function runs its computation once per build (:func:`functools.cache`) and
returns a dict of plain floats, used by the pages as ``{{ docnumbers.NAME()["key"] }}``
(see :mod:`datavalues`). Slow measurements and timings are not here: they are stored in
``docs/data/`` by ``benchmarks/docs_numbers.py``.
"""

from __future__ import annotations

from functools import cache

import numpy as np

__all__ = [
    "tillotson_table",
    "gravity_checks",
    "orbits",
    "stretched_lattice_density",
    "shock_mach",
    "evrard_initial_energy",
    "sedov_xi0",
    "sedov_deposit_particles",
    "sweep_rows",
    "swift_separation_error",
    "eos_cost_rows",
    "interface_rows",
    "impact_summary",
]


def evrard_initial_energy() -> float:
    """The continuous E(0) of Evrard's collapse (formula, not measured)."""
    from sphastro.scenes.evrard import EVRARD_INITIAL_ENERGY

    return float(EVRARD_INITIAL_ENERGY)


def sedov_deposit_particles(n_side: int) -> int:
    """How many particles of the Sedov scene receive the blast energy (its set-up)."""
    from sphastro.scenes.sedov import sedov

    return int(sedov(n_side).parameters["blast_particles"])


def tillotson_table(indent: str = "   ") -> str:
    """The rows of a list-table of :data:`sphastro.eos.TILLOTSON_MATERIALS` (literature
    inputs, SI), written from the table itself so the page cannot drift from the code."""
    from sphastro.eos import TILLOTSON_MATERIALS

    keys = ("id", "rho_0", "a", "b", "A", "B", "u_0", "u_iv", "u_cv", "alpha", "beta",
            "eta_min", "eta_zero")  # fmt: skip
    lines = []
    for name, m in TILLOTSON_MATERIALS.items():
        cells = [name] + [f"{m[k]:g}" for k in keys]
        lines.append(f"{indent}* - {cells[0]}")
        lines.extend(f"{indent}  - {c}" for c in cells[1:])
    return "\n".join(lines)


def sedov_xi0(gamma: float = 5 / 3) -> float:
    from sphastro.reference.sedov import xi0

    return float(xi0(gamma))


def _rel(a, b):
    return np.linalg.norm(a - b, axis=1) / np.linalg.norm(b, axis=1)


def _sphere(n, rng, radii):
    c = rng.uniform(-1, 1, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    s = np.sqrt(1 - c * c)
    return radii[:, None] * np.stack([s * np.cos(phi), s * np.sin(phi), c], axis=1)


@cache
def gravity_checks() -> dict:
    """The checks of tests/test_gravity.py, measured: direct summation against rebound,
    potential energies of a uniform and a Plummer sphere (N = 1e4), momentum."""
    import astropy.units as u

    from sphastro import gravity
    from sphastro.reference import rebound_gravity

    out = {}
    rng = np.random.default_rng(3)
    x = rng.normal(size=(400, 3)) * u.pc
    m = rng.uniform(0.5, 2.0, 400) * u.M_sun
    worst = 0.0
    for eps in (0.0, 0.02):
        ours = gravity.accelerations(x, m, softening=eps * u.pc, method="direct")
        ref = rebound_gravity.accelerations(x, m, softening=eps * u.pc)
        worst = max(worst, _rel(ours.value, ref.to_value(ours.unit)).max())
    out["direct_vs_rebound"] = float(worst)

    rng = np.random.default_rng(4)
    x = rng.normal(size=(300, 3)) * u.au
    m = rng.uniform(0.1, 1.0, 300) * u.M_earth
    phi = gravity.potential(x, m, softening=0 * u.au, method="direct")
    w = 0.5 * np.sum(m * phi)
    ref = rebound_gravity.potential_energy(x, m, softening=0 * u.au)
    out["potential_vs_rebound"] = float(abs((w / ref).decompose().value - 1))

    n = 10_000
    quantiles = (np.arange(n) + 0.5) / n

    def energy(pos):
        phi = gravity.potential(pos, np.full(n, 1.0 / n), softening=1e-3, G=1.0)
        return 0.5 * np.sum(phi) / n

    rng = np.random.default_rng(7)
    out["uniform_sphere"] = float(abs(energy(_sphere(n, rng, quantiles ** (1 / 3))) / -0.6 - 1))
    plummer_w = -3 * np.pi / 32
    rng = np.random.default_rng(8)
    plummer_r = 1 / np.sqrt(quantiles ** (-2 / 3) - 1)
    out["plummer_sphere"] = float(abs(energy(_sphere(n, rng, plummer_r)) / plummer_w - 1))
    # Random radii: the scatter of W over five draws.
    draws = []
    for seed in range(5):
        rng = np.random.default_rng(100 + seed)
        r = 1 / np.sqrt(rng.uniform(0, 1, n) ** (-2 / 3) - 1)
        draws.append(energy(_sphere(n, rng, r)) / plummer_w - 1)
    out["plummer_random_scatter"] = float(np.std(draws))

    rng = np.random.default_rng(5)
    x = rng.normal(size=(1000, 3))
    m = rng.uniform(0.1, 1.0, 1000)
    eps = rng.uniform(0.01, 0.1, 1000)
    net = 0.0
    for kernel in ("plummer", "cubic"):
        a = gravity.accelerations(x, m, softening=eps, G=1.0, method="direct", kernel=kernel)
        total = np.sum(m * np.linalg.norm(a, axis=1))
        net = max(net, np.linalg.norm((m[:, None] * a).sum(0)) / total)
    out["momentum"] = float(net)
    return out


@cache
def orbits() -> dict:
    """Our leapfrog against IAS15 after ten periods (as tests/test_point_masses.py):
    ``{(orbit, steps per period): (max position error, |dE/E|, steps)}``, steps per
    period ``None`` for the adaptive step of ``kepler(0.6)``."""
    from sphastro import Simulation, scenes
    from sphastro.reference import rebound_gravity

    out = {}
    for name, build in (("kepler", lambda dt: scenes.kepler(0.6, timestep=dt)),
                        ("figure_eight", lambda dt: scenes.figure_eight(timestep=dt))):  # fmt: skip
        scene = build(None)
        p = scene.particles
        sim, _, _ = rebound_gravity.simulation(
            p.positions, p.masses, softening=0.0, G=scene.physics[0].G, velocities=p.velocities
        )
        e0 = sim.energy()
        xs, es = rebound_gravity.integrate(sim, [scene.t_end])
        reference = xs[0]
        out[(name, "ias15")] = (0.0, float(abs(es[0] / e0 - 1)), 0)
        for per in (400, 800, 1600, None):
            if per is None and name != "kepler":
                continue
            ours = Simulation(build(None if per is None else 1 / per), progress=False).run()
            de = abs(ours.energy()["total"] / ours.initial_energy["total"] - 1)
            err = np.abs(ours.particles.positions - reference[ours.particles.ids]).max()
            out[(name, per)] = (float(err), float(de), int(ours.steps))
    return out


@cache
def stretched_lattice_density(stretch: float, n_side: int = 12) -> float:
    """SPH density / true density of a static cubic lattice stretched ``stretch`` times
    along x (periodic, cubic spline at the default 3D eta, as the 3D Sod tube)."""
    from sphastro import Box, Hydrodynamics, IdealGas, Particles, Scene, Simulation, UnitSystem

    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x[:, 0] *= stretch
    box = Box.periodic_box([0, 0, 0], [stretch, 1, 1])
    p = Particles(x, np.zeros_like(x), masses=stretch / len(x), internal_energy=1.0)
    scene = Scene(p, [Hydrodynamics(IdealGas(1.4))], UnitSystem.dimensionless(), box=box)
    sim = Simulation(scene, progress=False)
    return float(np.median(sim.particles.fields["density"]))


def shock_mach(left, right, gamma: float = 1.4) -> float:
    """Mach number of the right-moving shock against the gas ahead of it (exact solver)."""
    from sphastro.reference.riemann import solve

    speed = solve(left, right, gamma).wave_speeds()[1]
    return float((speed - right[1]) / np.sqrt(gamma * right[2] / right[0]))


def sweep_rows(table, indent: str = "   ") -> str:
    """The list-table rows of a stored sweep table (``docs/data/bench_sweep.ecsv``)."""
    lines = []
    for r in table:
        cells = [
            r["member"],
            f"{r['impact_parameter']:g}",
            f"{r['velocity']:g}",
            f"{r['bound_mass'].to_value('M_jup'):.4f}",
            f"{r['escaped_mass'].to_value('M_jup'):.4f}",
            f"{r['disk_mass'].to_value('M_jup'):.4f}",
            f"{r['energy_relative_change']:.1e}",
            f"{r['steps']}",
            f"{r['wall_time'].to_value('s'):.0f}",
        ]
        lines.append(f"{indent}* - {cells[0]}")
        lines += [f"{indent}  - {c}" for c in cells[1:]]
    return "\n".join(lines)


#: The timers of the thread-scaling table (``docs/data/bench_collision_threads.ecsv``),
#: as (header, column), the run's wall time first.
THREAD_COLUMNS = (
    ("wall time", "wall_time"), ("tree walk", "t_self_gravity_tree_walk"),
    ("hydro forces", "t_hydro_forces"), ("density", "t_hydro_density"),
    ("neighbour search", "t_hydro_neighbour_search"), ("Verlet test", "t_hydro_verlet_test"),
    ("tree build", "t_self_gravity_tree_build"), ("time-step bookkeeping", "t_integration"),
)  # fmt: skip


def thread_rows(table, indent: str = "   ") -> str:
    """The list-table of the thread scaling: a header row, one row of seconds per number
    of threads, and the speed-up of the most threads over one."""
    lines = [f"{indent}* - seconds"] + [f"{indent}  - {h}" for h, _ in THREAD_COLUMNS]
    by_threads = {int(r["threads"]): r for r in table}
    for k in sorted(by_threads):
        lines.append(f"{indent}* - {k} thread{'s' if k > 1 else ''}")
        lines += [f"{indent}  - {float(by_threads[k][c]):.0f}" for _, c in THREAD_COLUMNS]
    one, most = by_threads[1], by_threads[max(by_threads)]
    lines.append(f"{indent}* - speed-up")
    lines += [f"{indent}  - {float(one[c]) / float(most[c]):.2f}" for _, c in THREAD_COLUMNS]
    return "\n".join(lines)


def swift_separation_error(table, code: str) -> float:
    """Largest relative separation error of ``code`` (``sphastro`` or ``swift``) against
    rebound's orbit before contact, from ``docs/data/swift_compare.ecsv``."""
    ref = np.asarray(table["separation_rebound"].to_value("R_jup"))
    sep = np.asarray(table[f"separation_{code}"].to_value("R_jup"))
    ok = np.isfinite(ref)
    return float(np.max(np.abs(sep[ok] / ref[ok] - 1.0)))


def eos_cost_rows(table, indent: str = "   ") -> str:
    """The list-table rows of ``docs/data/bench_eos.ecsv``."""
    lines = []
    for r in table:
        lines.append(f"{indent}* - {r['case']}")
        lines.append(f"{indent}  - {r['time_per_particle'].to_value('ns'):.1f}")
    return "\n".join(lines)


def interface_rows(table, indent: str = "   ") -> str:
    """The list-table rows of ``docs/data/interfaces.ecsv``: per density estimate, the
    two boxes' pressure errors (start and end), Sod's L1 density error and the layered
    Earth's density error, radius error and boundary shift after 5 dynamical times."""

    def val(case, est, column):
        (r,) = [r for r in table if r["case"] == case and r["density_estimate"] == est]
        return float(r[column])

    def errors(case, est):  # the largest |P/P0 - 1| at the start and the end
        pcs = [100 * val(case, est, c) for c in ("blip0", "blip")]
        return " / ".join(f"{p:.2g}%" if p >= 1e-6 else "< 1e-6 %" for p in pcs)

    lines = []
    for est in dict.fromkeys(table["density_estimate"]):
        planet = "layered_earth_evolved"
        cells = [errors("box", est), errors("box_equal_mass", est),
                 f"{val('sod', est, 'l1_density'):.4f}",
                 f"{100 * val(planet, est, 'density_error'):.2f}%",
                 f"{100 * val(planet, est, 'radius_error'):+.1f}%",
                 f"{100 * val(planet, est, 'boundary_shift'):.1f}%"]  # fmt: skip
        lines.append(f"{indent}* - ``{est}``")
        lines += [f"{indent}  - {c}" for c in cells]
    return "\n".join(lines)


def impact_summary(data) -> str:
    """A paragraph of the stored Moon-forming impact runs (``docs/data/impact_*.ecsv``):
    for each, the disk and satellite at the end, conservation, steps and wall times
    (and the Balsara limiter where a run had it)."""
    lunar = 7.342e22
    parts = []
    for name in sorted(k for k in data.names() if k.startswith("impact_")):
        t = data[name]
        m = t.meta
        density = m.get("density_estimate", "summation")
        if m.get("balsara"):
            density += " density with the Balsara limiter,"
        else:
            density += " density,"
        parts.append(
            f"At {m['n_particles']} particles ({m['eos']}, {density} to "
            f"{m['t_end'].to_value('h'):.0f} h; ``benchmarks/impact.py``, {m['machine']}, "
            f"{m['threads']} threads, {m['date']}): the disk holds "
            f"{t['disk_mass'][-1].to_value('kg') / lunar:.2f} lunar masses with "
            f"{100 * float(t['disk_iron_fraction'][-1]):.1f}% iron, and the predicted "
            f"satellite {t['satellite_mass'][-1].to_value('kg') / lunar:.2f} lunar masses; "
            f"the bound remnant is {t['bound_mass'][-1].to_value('M_earth'):.3f} M_earth. "
            f"Energy is conserved to {m['energy_relative_change']:.1e} and angular "
            f"momentum to {m['angular_momentum_relative_change']:.1e}; the run took "
            f"{m['steps']} steps and {m['run_wall_time'].to_value('s'):.0f} s, after "
            f"{m['build_wall_time'].to_value('s'):.0f} s building and relaxing the two "
            f"bodies (WoMa included)."
        )
    if not parts:
        raise ValueError(
            "no impact_*.ecsv in docs/data: run benchmarks/impact.py --write docs/data"
        )
    return "\n\n".join(parts)


KH_VISCOSITIES = {
    "switch": "Morris-Monaghan (default)",
    "switch_balsara": "Morris-Monaghan + Balsara",
    "constant": "constant alpha = 1",
    "constant_balsara": "constant alpha = 1 + Balsara",
}


def kh_rows(table, indent: str = "   ") -> str:
    """The list-table rows of ``docs/data/kelvin_helmholtz.ecsv``: per density contrast,
    density estimate and viscosity, the growth M(t1)/M(t0) and its rate (and the sharp
    interface's bound), the peak amplitude and when, |dE/E|, steps and wall time."""
    lines = []
    for r in table:
        cells = [f"{float(r['density_contrast']):g}", f"``{r['density_estimate']}``",
                 KH_VISCOSITIES[r["viscosity"]],
                 f"{float(r['growth']):.2f} ({float(r['growth_rate']):+.2f}; "
                 f"< {float(r['growth_bound']):.2f})",
                 f"{float(r['peak_amplitude']):.3f} at {float(r['peak_time']):.2f}",
                 f"{abs(float(r['energy_error'])):.1e}", f"{int(r['steps'])}",
                 f"{float(r['wall_time'].to_value('s')):.0f} s"]  # fmt: skip
        lines.append(f"{indent}* - {cells[0]}")
        lines += [f"{indent}  - {c}" for c in cells[1:]]
    return "\n".join(lines)
