"""Gravity: our octree and direct sum against rebound's, force error against cost.

The problem is a Plummer sphere (G = M = a = 1) of N equal masses without softening, with
stratified radii and random isotropic directions (fixed seed). For each N the methods are

* ours: direct summation (full for N <= 2e4; for 2e4 < N <= 1e5 timed on a random subset of
  2000 targets and scaled by N/2000, see the column "timed_on"), and the Barnes-Hut tree
  (quadrupoles) at opening angles 0.3, 0.5, 0.7, 1.0;
* ours: the tree with the relative opening criterion (``force_accuracy`` alpha = 3e-4,
  1e-3, 3e-3, 1e-2, opening angle at most 1.0), given each target's last acceleration from
  a geometric pass at theta = 0.7, as a simulation gives it its last step's (that pass is
  not timed);
* ours: the group walk alone (``local_expansions=False``: no cell-cell interactions) at
  opening angles 0.5 and 0.7 and alpha = 1e-3 and 3e-3, what the tree's local
  expansions gain;
* rebound: ``basic`` (direct, N <= 2e4) and ``tree`` at opening angles 0.5 and 0.7.

The reference forces are our direct sum on a fixed random subset of min(N, 1000) targets,
the same for every method; errors are |a - a_ref| / |a_ref| on those targets (median and
99th percentile). Times are the best of 3 force evaluations (1 when one takes over 10 s),
after a warm-up call that compiles Numba; both trees' times include building the tree
(also shown alone as "setup"). rebound is single-threaded; ours runs on all Numba threads
unless ``parallel=False``. ``benchmarks/gravity.py`` is a command-line wrapper.
"""

from __future__ import annotations

import ctypes
import time
from pathlib import Path

import numba
import numpy as np
import rebound
from astropy.table import Table

from .. import gravity
from ..core import gravity as core
from ..core import softening
from . import machine_meta

SEED = 20240611
N_REF = 1000  # reference targets
N_DIRECT_SUBSET = 2000  # timing targets for our direct sum at large N
DIRECT_FULL_MAX = 20_000  # our direct sum on all targets up to this N
DIRECT_MAX = 100_000  # ... and on a subset up to this N
REBOUND_BASIC_MAX = 20_000  # O(N^2), single-threaded
REBOUND_TREE_MAX = 1_000_000
OUR_THETAS = (0.3, 0.5, 0.7, 1.0)
#: The relative criterion's alphas and its largest opening angle.
FORCE_ACCURACIES = (3e-4, 1e-3, 3e-3, 1e-2)
RELATIVE_THETA = 1.0
RELATIVE = "ours tree (relative)"
#: The group walk alone (no local expansions), at these opening angles and alphas.
GROUP_WALK = "ours group walk"
GROUP_WALK_RELATIVE = "ours group walk (relative)"
GROUP_WALK_THETAS = (0.5, 0.7)
GROUP_WALK_ACCURACIES = (1e-3, 3e-3)
REBOUND_THETAS = (0.5, 0.7)
SLOW = 10.0  # s: a single run when the first one takes longer
TABLES = (softening.MASS_TABLE, softening.PHI_TABLE, softening.DMASS_TABLE, softening.CENTRAL)


def plummer(n: int, seed: int = SEED):
    """Positions (n, 3) and masses of a Plummer sphere, G = M = a = 1, stratified radii."""
    rng = np.random.default_rng(seed)
    X = (np.arange(n) + 0.5) / n
    r = 1.0 / np.sqrt(X ** (-2.0 / 3.0) - 1.0)
    cos_t = rng.uniform(-1.0, 1.0, n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    sin_t = np.sqrt(1.0 - cos_t**2)
    x = np.column_stack([r * sin_t * np.cos(phi), r * sin_t * np.sin(phi), r * cos_t])
    return x, np.full(n, 1.0 / n)


def best_of(fn, repeat: int = 3):
    """Best wall time of ``repeat`` calls of ``fn`` (one when the first exceeds SLOW), and
    the last result."""
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        if best > SLOW:
            break
    return best, out


def direct_targets(x, m, targets, parallel: bool):
    """Our direct sum for the particles ``targets`` only (rows in the order of targets)."""
    acc = np.zeros((targets.size, 3))
    pot = np.zeros(targets.size)
    fn = core.direct_parallel if parallel else core.direct_serial
    eps = np.zeros(x.shape[0])
    fn(x, m, eps, softening.PLUMMER, 0.0, *TABLES, 1.0, targets, acc, pot)
    return acc


def errors(a, a_ref):
    """Median, 99th percentile and maximum of the relative force error."""
    e = np.linalg.norm(a - a_ref, axis=1) / np.linalg.norm(a_ref, axis=1)
    return float(np.median(e)), float(np.percentile(e, 99)), float(e.max())


# ----------------------------------------------------------------------------- rebound


def rebound_sim(x, m, kind: str, theta: float = 0.5):
    """A rebound Simulation holding the particles, with ``basic`` or ``tree`` gravity.

    Particles go in through ``reb_simulation_add`` with one reused Particle struct (what
    ``sim.add(particle)`` does, without the Python per-call overhead of ``sim.add(m=...)``).
    In rebound 5.2.2 adding does not build the tree: ``reb_gravity_tree_calculate_acceleration``
    (called by ``reb_simulation_update_acceleration``) builds it (``reb_tree_construct``)
    and its moments (``reb_tree_calculate_gravity_data``) on every call, so a force
    evaluation there includes the build, as ours does.
    """
    sim = rebound.Simulation()
    sim.G = 1.0
    if kind == "tree":
        sim.root_size = 2.0 * np.abs(x).max() * 1.01
        sim.N_root_x = sim.N_root_y = sim.N_root_z = 1
        sim.gravity = "tree"
        sim.opening_angle2 = theta**2
    else:
        sim.gravity = "basic"
    sim.softening = 0.0
    p = rebound.Particle()
    add = rebound.clibrebound.reb_simulation_add
    ref = ctypes.byref(sim)
    for mk, (xk, yk, zk) in zip(m.tolist(), x.tolist(), strict=True):
        p.m = mk
        p.x = xk
        p.y = yk
        p.z = zk
        add(ref, p)
    return sim


def rebound_rows(sim, x):
    """Row in ``sim.particles`` of each of our particles, and whether the order is kept.

    rebound keeps the particles in the order they were added (its tree holds indices into
    the particle array); this checks it on the positions and maps back by position if not.
    """
    n = x.shape[0]
    if sim.N != n:
        raise RuntimeError(f"rebound holds {sim.N} of {n} particles (some left the root box)")
    xyz = np.zeros((n, 3))
    sim.serialize_particle_data(xyz=xyz)
    if np.array_equal(xyz, x):
        return np.arange(n), True
    ours = np.lexsort(x.T[::-1])
    theirs = np.lexsort(xyz.T[::-1])
    if not np.array_equal(xyz[theirs], x[ours]):
        raise RuntimeError("rebound's particles do not match ours")
    rows = np.empty(n, dtype=np.int64)
    rows[ours] = theirs
    return rows, False


def rebound_acc(sim, rows):
    ps = sim.particles
    return np.array([[ps[j].ax, ps[j].ay, ps[j].az] for j in rows.tolist()])


def rebound_force(sim):
    rebound.clibrebound.reb_simulation_update_acceleration(ctypes.byref(sim))


def rebound_tree_build(sim):
    ref = ctypes.byref(sim)
    rebound.clibrebound.reb_tree_construct(ref)
    rebound.clibrebound.reb_tree_calculate_gravity_data(ref)


# ----------------------------------------------------------------------------- benchmark


def row(method, n, theta, wall, a, a_ref, setup=np.nan, timed_on="all", repeats=3,
        force_accuracy=np.nan):  # fmt: skip
    med, p99, worst = errors(a, a_ref)
    return {
        "method": method,
        "N": n,
        "theta": theta,
        "force_accuracy": force_accuracy,
        "time": wall,
        "time_per_particle": wall / n * 1e6,
        "median_error": med,
        "p99_error": p99,
        "max_error": worst,
        "setup": setup,
        "timed_on": timed_on,
        "repeats": 1 if wall > SLOW else repeats,
    }


def run_size(n: int, parallel: bool, log):
    x, m = plummer(n)
    rng = np.random.default_rng(SEED + 1)
    targets = np.sort(rng.choice(n, size=min(n, N_REF), replace=False))
    a_ref = direct_targets(x, m, targets, parallel=True)
    rows = []

    # ours: direct
    if n <= DIRECT_FULL_MAX:
        wall, a = best_of(
            lambda: gravity.accelerations(
                x, m, softening=0.0, method="direct", G=1.0, parallel=parallel
            )
        )
        rows.append(row("ours direct", n, np.nan, wall, a[targets], a_ref))
    elif n <= DIRECT_MAX:
        sub = np.sort(rng.choice(n, size=N_DIRECT_SUBSET, replace=False))
        wall, _ = best_of(lambda: direct_targets(x, m, sub, parallel))
        # Our direct sum is the reference: its error is zero by construction.
        on = f"{N_DIRECT_SUBSET} x N/{N_DIRECT_SUBSET}"
        rows.append(
            row("ours direct", n, np.nan, wall * n / N_DIRECT_SUBSET, a_ref, a_ref, timed_on=on)
        )
    if rows:
        log(rows[-1])

    # ours: tree (the time includes the tree build, shown alone as "setup")
    x_c = np.ascontiguousarray(x)
    build, _ = best_of(lambda: gravity.build_tree(x_c, m, np.zeros(n), parallel))
    for theta in OUR_THETAS:
        kw = dict(softening=0.0, method="tree", opening_angle=theta, G=1.0, parallel=parallel)
        wall, a = best_of(lambda kw=kw: gravity.accelerations(x, m, **kw))
        rows.append(row("ours tree", n, theta, wall, a[targets], a_ref, setup=build))
        log(rows[-1])
    # ours: the relative criterion, each target's last |a| from a geometric pass
    last = gravity.accelerations(x, m, softening=0.0, opening_angle=0.7, G=1.0, parallel=parallel)
    for alpha in FORCE_ACCURACIES:
        wall, a = best_of(lambda alpha=alpha: relative_pass(x_c, m, last, alpha, parallel))
        rows.append(row(RELATIVE, n, RELATIVE_THETA, wall, a[targets], a_ref, setup=build,
                        force_accuracy=alpha))  # fmt: skip
        log(rows[-1])
    # ours: the group walk alone, without local expansions
    for theta in GROUP_WALK_THETAS:
        kw = dict(softening=0.0, method="tree", opening_angle=theta, G=1.0, parallel=parallel,
                  local_expansions=False)  # fmt: skip
        wall, a = best_of(lambda kw=kw: gravity.accelerations(x, m, **kw))
        rows.append(row(GROUP_WALK, n, theta, wall, a[targets], a_ref, setup=build))
        log(rows[-1])
    for alpha in GROUP_WALK_ACCURACIES:
        wall, a = best_of(lambda alpha=alpha: relative_pass(x_c, m, last, alpha, parallel,
                                                            local=False))  # fmt: skip
        rows.append(row(GROUP_WALK_RELATIVE, n, RELATIVE_THETA, wall, a[targets], a_ref,
                        setup=build, force_accuracy=alpha))  # fmt: skip
        log(rows[-1])

    # rebound: basic
    order_kept = []
    if n <= REBOUND_BASIC_MAX:
        sim = rebound_sim(x, m, "basic")
        idx, kept = rebound_rows(sim, x)
        order_kept.append(kept)
        wall, _ = best_of(lambda sim=sim: rebound_force(sim))
        a = rebound_acc(sim, idx[targets])
        rows.append(row("rebound basic", n, np.nan, wall, a, a_ref))
        log(rows[-1])

    # rebound: tree
    if n <= REBOUND_TREE_MAX:
        for theta in REBOUND_THETAS:
            sim = rebound_sim(x, m, "tree", theta)
            wall, _ = best_of(lambda sim=sim: rebound_force(sim))
            idx, kept = rebound_rows(sim, x)
            order_kept.append(kept)
            a = rebound_acc(sim, idx[targets])
            build, _ = best_of(lambda sim=sim: rebound_tree_build(sim))
            rows.append(row("rebound tree", n, theta, wall, a, a_ref, setup=build))
            log(rows[-1])
            del sim
    return rows, order_kept


def relative_pass(x, m, last, alpha: float, parallel: bool, local: bool = True) -> np.ndarray:
    """One tree force (build and walk, G = 1, no softening) with the relative criterion,
    given the targets' ``last`` accelerations, (N, 3), as :class:`~sphastro.SelfGravity`
    walks; ``local``: with local expansions."""
    n = m.size
    eps = np.zeros(n)
    acc, pot = np.zeros((n, 3)), np.zeros(n)
    tree = core.build_tree(x, m, eps, core.LEAF_SIZE, parallel)
    fn = core.walk_parallel if parallel else core.walk_serial
    fn(x, m, eps, softening.PLUMMER, 0.0, *TABLES, 1.0, RELATIVE_THETA, *tree, acc, pot,
       np.ones(n, dtype=np.bool_), alpha, last, local)  # fmt: skip
    return acc


def warm_up(parallel: bool) -> None:
    """Compile (or load from Numba's cache) everything that is timed."""
    x, m = plummer(2000, seed=1)
    gravity.accelerations(
        x[:500], m[:500], softening=0.0, method="direct", G=1.0, parallel=parallel
    )
    gravity.accelerations(x, m, softening=0.0, method="tree", G=1.0, parallel=parallel)
    relative_pass(x, m, np.ones((m.size, 3)), 1e-3, parallel)
    relative_pass(x, m, np.ones((m.size, 3)), 1e-3, parallel, local=False)
    direct_targets(x, m, np.arange(10), parallel)
    direct_targets(x, m, np.arange(10), True)


def format_row(r) -> str:
    theta = "-" if np.isnan(r["theta"]) else f"{r['theta']:.1f}"
    if not np.isnan(r["force_accuracy"]):
        theta = f"a{r['force_accuracy']:.0e}"
    setup = "-" if np.isnan(r["setup"]) else f"{r['setup']:.3g}"
    return (
        f"{r['method']:<26} {r['N']:>8.0e} {theta:>6} {r['time']:>10.4g} "
        f"{r['time_per_particle']:>10.4g} {r['median_error']:>10.2e} {r['p99_error']:>10.2e} "
        f"{setup:>9} {r['timed_on']:>14}"
    )


HEAD = (
    f"{'method':<26} {'N':>8} {'theta':>6} {'time [s]':>10} {'us/part.':>10} "
    f"{'median err':>10} {'p99 err':>10} {'setup [s]':>9} {'timed on':>14}"
)


def _cheapest_within(rows, p99: float):
    """The fastest of ``rows`` whose 99th-percentile error is at most ``p99`` (or None)."""
    ok = [r for r in rows if r["p99_error"] <= p99]
    return min(ok, key=lambda r: r["time"]) if ok else None


def summary(rows, sizes) -> list[str]:
    lines = []
    with_rb = [n for n in sizes if n <= min(DIRECT_MAX, REBOUND_TREE_MAX)]
    if with_rb:
        n = 100_000 if 100_000 in with_rb else max(with_rb)
        ours = [r for r in rows if r["method"] == "ours tree" and r["N"] == n]
        rb = [r for r in rows if r["method"] == "rebound tree" and r["N"] == n]
        rb5 = next(r for r in rb if r["theta"] == 0.5)
        o5 = next(r for r in ours if r["theta"] == 0.5)
        line = (
            f"N = {n:.0e}: speed-up of our tree over rebound's at theta = 0.5: "
            f"{rb5['time'] / o5['time']:.2f}x"
        )
        # Equal accuracy: our cheapest opening angle (and relative criterion) whose
        # 99th-percentile error is no larger than rebound's at theta = 0.5.
        best = _cheapest_within(ours, rb5["p99_error"])
        if best is not None:
            line += (
                f"; {rb5['time'] / best['time']:.2f}x at equal accuracy (ours theta = "
                f"{best['theta']:.1f}, p99 {best['p99_error']:.1e} <= rebound's "
                f"{rb5['p99_error']:.1e})"
            )
        else:
            line += "; none of our opening angles is as accurate as rebound's (p99)"
        rel = [r for r in rows if r["method"] == RELATIVE and r["N"] == n]
        best = _cheapest_within(rel, rb5["p99_error"])
        if best is not None:
            line += (
                f"; with the relative criterion {rb5['time'] / best['time']:.2f}x (alpha = "
                f"{best['force_accuracy']:.0e}, p99 {best['p99_error']:.1e})"
            )
        lines.append(line)
    for n in sorted({r["N"] for r in rows if r["method"] == GROUP_WALK}):
        pairs = [("ours tree", GROUP_WALK, "theta", 0.5), (RELATIVE, GROUP_WALK_RELATIVE,
                                                         "force_accuracy", 1e-3)]  # fmt: skip
        parts = []
        for fast, slow, key, value in pairs:
            a = [r for r in rows if r["method"] == fast and r["N"] == n and r[key] == value]
            b = [r for r in rows if r["method"] == slow and r["N"] == n and r[key] == value]
            if a and b:
                fa, fb = a[0], b[0]
                parts.append(f"{key} = {value:g}: {fb['time'] / fa['time']:.2f}x (p99 "
                             f"{fa['p99_error']:.1e} against {fb['p99_error']:.1e})")  # fmt: skip
        if parts:
            lines.append(f"N = {n:.0e}: local expansions over the group walk alone, "
                         + "; ".join(parts))  # fmt: skip
    tree5 = sorted(
        (r for r in rows if r["method"] == "ours tree" and r["theta"] == 0.5),
        key=lambda r: r["N"],
    )
    if len(tree5) >= 2:
        log_n = np.log([r["N"] for r in tree5])
        log_t = np.log([r["time"] for r in tree5])
        slope = np.polyfit(log_n, log_t, 1)[0]
        lines.append(
            f"our tree (theta = 0.5) cost ~ N^{slope:.2f} over N = {tree5[0]['N']:.0e} to "
            f"{tree5[-1]['N']:.0e} (N log N gives slightly above 1)"
        )
    return lines


STYLES = {
    "ours direct": ("C0", "s"),
    "ours tree": ("C1", "o"),
    "rebound basic": ("C2", "D"),
    "rebound tree": ("C3", "^"),
    RELATIVE: ("C4", "v"),
    GROUP_WALK: ("C5", "o"),
    GROUP_WALK_RELATIVE: ("C6", "v"),
}
FLOOR = 1e-17  # zero errors (our direct sum is the reference) are drawn here


def plot_panels(table: Table, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sizes = sorted(set(table["N"].tolist()))
    fig, axes = plt.subplots(1, len(sizes), figsize=(4.2 * len(sizes), 4.2), squeeze=False)
    for ax, n in zip(axes[0], sizes, strict=True):
        sub = table[table["N"] == n]
        for method, (colour, marker) in STYLES.items():
            s = sub[sub["method"] == method]
            if len(s) == 0:
                continue
            t = np.asarray(s["time"])
            p99 = np.maximum(np.asarray(s["p99_error"]), FLOOR)
            med = np.maximum(np.asarray(s["median_error"]), FLOOR)
            ax.scatter(t, p99, color=colour, marker=marker, label=f"{method} (p99)")
            ax.scatter(
                t,
                med,
                facecolors="none",
                edgecolors=colour,
                marker=marker,
                label=f"{method} (median)",
            )
            # The panel title gives N; tree points are labelled by their opening angle,
            # the relative criterion's by its alpha.
            marks = [f"α={a:g}" if not np.isnan(a) else "" if np.isnan(th) else f"θ={th:g}"
                     for th, a in zip(s["theta"], s["force_accuracy"], strict=True)]  # fmt: skip
            for tk, ek, mark in zip(t, p99, marks, strict=True):
                if mark:
                    ax.annotate(
                        mark,
                        (tk, ek),
                        textcoords="offset points",
                        xytext=(4, 3),
                        fontsize=7,
                        color=colour,
                    )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(FLOOR / 3, 1.0)
        ax.set_title(f"N = {n:.0e}")
        ax.set_xlabel("time per force evaluation [s]")
        ax.grid(True, which="major", alpha=0.3)
    axes[0, 0].set_ylabel(f"relative force error (0 drawn at {FLOOR:.0e})")
    legend = {}
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            legend.setdefault(lab, h)
    fig.legend(legend.values(), legend.keys(), loc="lower center", ncol=4, fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(path, dpi=130, format="png")
    plt.close(fig)


NAME = "gravity"
FULL_SIZES = (1_000, 10_000, 100_000, 1_000_000)
QUICK_SIZES = (1_000, 10_000)


def run(quick: bool = False, *, sizes=None, parallel: bool = True, log=None) -> Table:
    """The study; one row per method, N and opening angle."""
    sizes = sorted(sizes or (QUICK_SIZES if quick else FULL_SIZES))
    warm_up(parallel)
    threads = numba.get_num_threads() if parallel else 1
    rows, kept_all = [], []
    for n in sizes:
        r, kept = run_size(n, parallel, log or (lambda row: None))
        rows += r
        kept_all += kept
    title = (
        f"Plummer sphere, G = M = a = 1, no softening; ours: "
        f"{'parallel, ' + str(threads) + ' threads' if parallel else 'serial (1 thread)'}; "
        f"rebound {rebound.__version__}: 1 thread"
    )
    table = Table(rows=rows)
    table["time"].unit = "s"
    table["time_per_particle"].unit = "us"
    table["setup"].unit = "s"
    table.meta.update(machine_meta())
    table.meta.update(
        {
            "study": NAME,
            "description": title,
            "parallel": parallel,
            "threads": threads,
            "rebound": rebound.__version__,
            "seed": SEED,
            "reference": f"our direct sum on min(N, {N_REF}) random targets",
            "setup": "tree build + moments, included in time (nan: no tree)",
            "rebound_kept_order": bool(all(kept_all)),
            "summary": summary(rows, sizes),
        }
    )
    return table


def plot(table: Table, path) -> None:
    """Error against time per force evaluation, one panel per N."""
    plot_panels(table, path, table.meta.get("description", ""))
