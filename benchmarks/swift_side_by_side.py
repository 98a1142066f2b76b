"""The default collision in sphastro and in SWIFT, each with its own set-up, one thread
each, pinned to separate cores and started together: the measurement of the speed issue.

SWIFT runs ``shared/swift``'s initial conditions (``make_ic.py``: two n = 1 polytropes on
stretched lattices, 10^4 particles each, head-on at the mutual escape speed from 4 R_J,
no relaxation) with its parameter file ``two_jupiters.yml`` (planetary scheme, FMM
gravity, individual time steps, CFL 0.2) to 20 h. sphastro runs ``sphastro collide``
with its defaults on a planet relaxed first (``sphastro planet``, outside the timing), as
``sphastro collide --target J/planet.hdf5`` does. Both start once the planet is ready;
each process gets one core (``sched_setaffinity``), so drift of a shared machine hits
both alike: compare the ratio of the wall times.

Recorded per code: the wall time (SWIFT: its process, start to exit; sphastro: the run,
without compilation and relaxation, and the whole command around it), CPU time, steps,
peak resident memory, and abs(dE/E): sphastro's from its diagnostics (largest and final);
SWIFT's from its ``statistics.txt``, raw (largest) and with the energy of the particles it
removed when they left its box added back (largest and final; see
:func:`swift_energy_with_removed`). SWIFT must be built as
``shared/tools/build-swift`` builds it (planetary hydro and EOS, cubic spline, gamma 2).

Run::

    SWIFT_BIN=/path/to/swift python benchmarks/swift_side_by_side.py
        --setup ../shared/swift [--write docs/data]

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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--swift", default=os.environ.get("SWIFT_BIN"), help="SWIFT binary")
    ap.add_argument("--setup", type=Path, required=True,
                    help="folder of make_ic.py and two_jupiters.yml (shared/swift)")  # fmt: skip
    ap.add_argument("--n-per-planet", type=int, default=10_000)
    ap.add_argument("--write", type=Path, help="directory for swift_side_by_side.ecsv")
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
        ours = run_collide(["--target", str(planet / "planet.hdf5")])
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
    table.meta.update({
        **machine_meta(),
        "threads": 1,
        "n_particles": 2 * args.n_per_planet,
        "how": "one thread each, pinned to separate cores, started together",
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
        write_table(table, args.write / "swift_side_by_side.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
