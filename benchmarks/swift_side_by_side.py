r"""The two-Jupiter collision in sphastro and in SWIFT, each with its own set-up, one
thread each, pinned to separate cores and started together: the measurement of the speed
issue.

SWIFT runs ``shared/swift``'s initial conditions (``make_ic.py``: two n = 1 polytropes on
stretched lattices, 10^4 particles each, no relaxation, 4 R_J apart and approaching at
the mutual escape speed *of contact*, so that they meet at :math:`\sqrt{1.5} = 1.22`
times it) with its parameter file ``two_jupiters.yml`` (planetary scheme, FMM gravity,
individual time steps, CFL 0.2) to 20 h. sphastro runs ``sphastro collide`` on a planet
relaxed first (``sphastro planet``, outside the timing), as ``sphastro collide --target
J/planet.hdf5`` does, with ``--scene``:

- ``default``: its defaults, which meet at the mutual escape speed: a gentler collision
  than SWIFT's (half the kinetic energy at the start), whose remnant stays denser and so
  takes shorter time steps (``swift_side_by_side.ecsv``);
- ``matched``: ``--velocity`` set to the contact speed of SWIFT's initial conditions
  (:func:`contact_speed_multiple`), the same collision as SWIFT's
  (``swift_side_by_side_matched.ecsv``).

Both start once the planet is ready; each process gets one core (``sched_setaffinity``),
so drift of a shared machine hits both alike: compare the ratio of the wall times. Beside
the times, the density of both remnants at the end (the largest, the 99th and the 50th
percentile, from each code's last snapshot) shows whether the two ran the same collision.

Recorded per code: the wall time (SWIFT: its process, start to exit; sphastro: the run,
without compilation and relaxation, and the whole command around it), CPU time, steps,
peak resident memory, and abs(dE/E): sphastro's from its diagnostics (largest and final);
SWIFT's from its ``statistics.txt``, raw (largest) and with the energy of the particles it
removed when they left its box added back (largest and final; see
:func:`swift_energy_with_removed`). SWIFT must be built as
``shared/tools/build-swift`` builds it (planetary hydro and EOS, cubic spline, gamma 2).

Run::

    SWIFT_BIN=/path/to/swift python benchmarks/swift_side_by_side.py
        --setup ../shared/swift [--scene matched] [--write docs/data]

Nothing else should run on the machine meanwhile.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import astropy.constants as const
import astropy.units as u
import numba
import numpy as np
from astropy.table import QTable

from sphastro.io import write_table
from sphastro.studies import machine_meta
from sphastro.studies.collision import one as run_collide

sys.path.insert(0, str(Path(__file__).parent))
from swift_compare import (  # noqa: E402
    _swift_column,
    _swift_statistics,
    _swift_statistics_energy,
    _swift_steps,
    _swift_total_energy,
)


def swift_energy_with_removed(swift_dir: Path) -> tuple[float, float]:
    """SWIFT's largest and final abs(dE/E) over ``statistics.txt`` with the energy of the
    particles it removed (those that left its box, logged as ``Removed particle`` in
    ``swift.log``) added back from their removal on: kinetic + internal + their potential
    in the field of the rest, :math:`-G m (M - m) / |x - x_{cm}|` (the rest as a point
    mass at its centre of mass: they leave ~50 R_J out, 50 times the remnant's radius).
    Without it, SWIFT's total falls by their kinetic energy, the larger term here."""
    import yaml

    stats = _swift_statistics(swift_dir / "statistics.txt")
    t = _swift_column(stats, "Time since Big Bang")
    mass = _swift_column(stats, "Total mass in the simulation")
    cm = np.column_stack([_swift_column(stats, f"Comoving centre of mass of the simulation ({c}")
                          for c in "xyz"])  # fmt: skip
    units = yaml.safe_load((swift_dir / "two_jupiters.yml").read_text())["InternalUnitSystem"]
    # (float(): PyYAML reads "1e27" as a string.)
    mass_unit, length, velocity = (float(units[f"Unit{q}_in_cgs"])
                                   for q in ("Mass", "Length", "Velocity"))  # fmt: skip
    g = const.G.cgs.value * mass_unit * (length / velocity) ** 2 / length**3
    e = _swift_total_energy(stats)
    added = np.zeros_like(e)
    lines = (swift_dir / "swift.log").read_text().splitlines()
    for header, values in zip(lines[:-1], lines[1:], strict=True):
        if not header.startswith("## Removed particle"):
            continue
        p = np.array([float(v) for v in values.split(",")])
        x, v, m, u_p, t_p = p[1:4], p[4:7], p[7], p[8], p[13]
        k = min(np.searchsorted(t, t_p), t.size - 1)
        carried = 0.5 * m * v @ v + m * u_p - g * m * (mass[k] - m) / np.linalg.norm(x - cm[k])
        added[t >= t_p] += carried
    error = np.abs(e + added - e[0]) / abs(e[0])
    return float(error.max()), float(error[-1])


def contact_speed_multiple(ic_file: Path, n_first: int) -> float:
    r"""The contact speed of the two bodies of SWIFT's initial conditions ``ic_file`` (the
    first ``n_first`` particles and the rest), as a multiple of their mutual escape speed
    at contact: from their centres of mass (separation :math:`d_0`, relative speed
    :math:`v_0`, total mass M), the two-body energy :math:`\varepsilon = \frac{1}{2}
    v_0^2 - G M / d_0` and, at contact (:math:`r_c = R_1 + R_2`, each R the body's
    outermost particle from its centre), :math:`v_c / v_\mathrm{esc} = \sqrt{1 +
    \varepsilon r_c / (G M)}`, with G in the units of the file's ``Units`` group."""
    import h5py

    with h5py.File(ic_file, "r") as f:
        x = f["PartType0/Coordinates"][:]
        v = f["PartType0/Velocities"][:]
        m = f["PartType0/Masses"][:].astype(np.float64)
        units = {k: float(np.ravel(f["Units"].attrs[k])[0]) for k in f["Units"].attrs}
    mass, length = units["Unit mass in cgs (U_M)"], units["Unit length in cgs (U_L)"]
    g = const.G.cgs.value * mass * units["Unit time in cgs (U_t)"] ** 2 / length**3
    bodies = (slice(0, n_first), slice(n_first, None))
    cm = [np.average(x[b], axis=0, weights=m[b]) for b in bodies]
    vel = [np.average(v[b], axis=0, weights=m[b]) for b in bodies]
    radii = [float(np.linalg.norm(x[b] - c, axis=1).max()) for b, c in zip(bodies, cm, strict=True)]
    r_c = sum(radii)
    d0 = float(np.linalg.norm(cm[0] - cm[1]))
    gm = g * float(m.sum())
    eps = 0.5 * float(np.sum((vel[0] - vel[1]) ** 2)) - gm / d0
    return float(np.sqrt(1.0 + eps * r_c / gm))


def swift_updates(timesteps: Path) -> int:
    """SWIFT's particle updates (force evaluations of one particle) over its steps, from
    the ``Updates`` column of ``timesteps.txt`` (the 8th: ``Time-bins`` takes two), step 0
    (the first evaluation at t = 0, which sphastro's count leaves out too) not counted."""
    total = 0
    for line in timesteps.read_text().splitlines():
        parts = line.split()
        if line.startswith("#") or len(parts) < 8 or int(parts[0]) == 0:
            continue
        total += int(parts[7])
    return total


def density_percentiles(snapshot: Path) -> list[float]:
    """The largest, 99th- and 50th-percentile density (g/cm^3) of a snapshot in SWIFT's
    layout (SWIFT's or sphastro's), from its ``Densities`` and their CGS factor."""
    import h5py

    with h5py.File(snapshot, "r") as f:
        rho = f["PartType0/Densities"]
        cgs = rho.attrs["Conversion factor to CGS (not including cosmological corrections)"]
        cgs = float(np.ravel(cgs)[0])
        values = rho[:] * cgs
    return [float(values.max()), *(float(q) for q in np.percentile(values, [99, 50]))]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--swift", default=os.environ.get("SWIFT_BIN"), help="SWIFT binary")
    ap.add_argument("--setup", type=Path, required=True,
                    help="folder of make_ic.py and two_jupiters.yml (shared/swift)")  # fmt: skip
    ap.add_argument("--n-per-planet", type=int, default=10_000)
    ap.add_argument("--scene", choices=("default", "matched"), default="default",
                    help="sphastro's collision: its default, or at the contact speed of "
                    "SWIFT's initial conditions (see the notes)")  # fmt: skip
    ap.add_argument("--write", type=Path,
                    help="directory for swift_side_by_side[_matched].ecsv")  # fmt: skip
    ap.add_argument("--keep", type=Path, help="keep the runs in this directory")
    args = ap.parse_args(argv)
    if not args.swift:
        ap.error("give --swift or set SWIFT_BIN")
    if len(os.sched_getaffinity(0)) < 2:
        ap.error("needs two cores (one per code)")
    args.setup = args.setup.resolve()
    if args.write:
        # Before the runs: a missing folder once cost a finished 20-minute measurement.
        args.write.mkdir(parents=True, exist_ok=True)
    work = Path(args.keep or tempfile.mkdtemp(prefix="swift_side_by_side_"))
    work.mkdir(parents=True, exist_ok=True)
    swift_dir = work / "swift"
    swift_dir.mkdir(exist_ok=True)
    (swift_dir / "snapshots").mkdir(exist_ok=True)
    shutil.copy(args.setup / "two_jupiters.yml", swift_dir)
    subprocess.run([sys.executable, str(args.setup / "make_ic.py"), str(args.n_per_planet),
                    "two_jupiters.hdf5"], cwd=swift_dir, check=True)  # fmt: skip

    # sphastro's planet first (relaxation is not part of either timing).
    from sphastro.cli import main as sphastro

    planet = work / "J"
    if sphastro(["planet", "--n-particles", str(args.n_per_planet), "--output", str(planet),
                 "--no-plot", "--overwrite"]):  # fmt: skip
        raise RuntimeError("sphastro planet failed")

    extra = ["--target", str(planet / "planet.hdf5")]
    contact = None
    if args.scene == "matched":
        contact = contact_speed_multiple(swift_dir / "two_jupiters.hdf5", args.n_per_planet)
        print(f"SWIFT's initial conditions meet at {contact:.4f} times the escape speed")
        extra += ["--velocity", f"{contact:.4f}"]
    ours_dir = work / "sphastro"
    if ours_dir.exists():
        shutil.rmtree(ours_dir)  # (a --keep folder of an earlier run)

    cores = sorted(os.sched_getaffinity(0))
    numba.set_num_threads(1)
    swift_end: dict = {}

    def wait_for_swift(proc):
        _, status, usage = os.wait4(proc.pid, 0)
        swift_end.update(t=time.perf_counter(), status=status, usage=usage)

    log = open(swift_dir / "swift.log", "w")
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [args.swift, "--hydro", "--self-gravity", "--threads=1", "two_jupiters.yml"],
        cwd=swift_dir, stdout=log, stderr=subprocess.STDOUT,
        preexec_fn=lambda: os.sched_setaffinity(0, {cores[0]}),
    )  # fmt: skip
    waiter = threading.Thread(target=wait_for_swift, args=(proc,))
    waiter.start()
    os.sched_setaffinity(0, {cores[1]})
    cpu0 = time.process_time()
    try:
        ours = run_collide(extra, output=ours_dir)
    except BaseException:
        proc.kill()  # (no orphaned SWIFT run when ours fails or is interrupted)
        raise
    finally:
        ours_elapsed = time.perf_counter() - t0
        ours_cpu = time.process_time() - cpu0
        waiter.join()
        log.close()
    if swift_end["status"] != 0:
        raise RuntimeError(f"SWIFT failed (status {swift_end['status']}): {swift_dir}/swift.log")
    swift_usage = swift_end["usage"]

    table = QTable()
    table["code"] = ["sphastro", "SWIFT"]
    table["wall_time"] = [ours["wall_time"], swift_end["t"] - t0] * u.s
    table["process_wall_time"] = [ours_elapsed, swift_end["t"] - t0] * u.s
    table["cpu_time"] = [ours_cpu, swift_usage.ru_utime + swift_usage.ru_stime] * u.s
    table["steps"] = [ours["steps"], _swift_steps(swift_dir / "swift.log")]
    table["particle_updates"] = [
        ours["particle_updates"],
        swift_updates(swift_dir / "timesteps.txt"),
    ]
    table["us_per_update"] = (table["wall_time"] / table["particle_updates"]).to(u.us)
    peak_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    table["peak_memory"] = [peak_self, swift_usage.ru_maxrss] * u.kibibyte
    swift_energy = _swift_statistics_energy(swift_dir / "statistics.txt")
    table["energy_relative_change"] = [ours["energy_relative_change"], swift_energy]
    # SWIFT removes the particles that leave its box (sphastro's box is 40 times wider).
    # Its statistics.txt has a row every 10 min, at times its particles are not synchronised
    # (in a violent phase the largest error need not be a real one): the final one too.
    largest, final = swift_energy_with_removed(swift_dir)
    table["energy_relative_change_removed_added"] = [ours["energy_relative_change"], largest]
    table["final_energy_relative_change_removed_added"] = [
        ours["final_energy_relative_change"],
        final,
    ]
    # The remnants at the end: the same collision gives the same densities.
    last = [sorted(ours_dir.glob("snapshot_*.hdf5"))[-1],
            sorted((swift_dir / "snapshots").glob("two_jupiters_*.hdf5"))[-1]]  # fmt: skip
    density = np.array([density_percentiles(f) for f in last])
    for k, name in enumerate(("max", "p99", "p50")):
        table[f"density_{name}"] = density[:, k] * u.g / u.cm**3
    table.meta.update({
        **machine_meta(),
        "threads": 1,
        "n_particles": 2 * args.n_per_planet,
        "how": "one thread each, pinned to separate cores, started together",
        "scene": args.scene,
        # What sphastro's run used (its scene's), for either scene.
        "contact_speed_escape": float(QTable.read(ours_dir / "diagnostics.ecsv")
                                      .meta["run"]["scene_parameters"]["contact_speed_escape"]),
        "sphastro": {k: v for k, v in ours.items() if isinstance(v, (int, float))},
        "swift_parameters": (args.setup / "two_jupiters.yml").read_text(),
        "notes": "sphastro's peak memory is its whole process (planet relaxation included); "
                 "SWIFT's energy error is its statistics.txt's raw total (escaped particles "
                 "not added back)",
    })  # fmt: skip
    table.pprint_all()
    for column in ("wall_time", "process_wall_time"):
        ratio = (table[column][0] / table[column][1]).to_value("")
        print(f"sphastro / SWIFT {column}: {ratio:.3f}")
    if args.write:
        suffix = "_matched" if args.scene == "matched" else ""
        write_table(table, args.write / f"swift_side_by_side{suffix}.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
