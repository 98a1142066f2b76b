"""The shear limiter on the Kelvin-Helmholtz test of McNally et al. (2012) (issue 17).

:func:`sphastro.scenes.kelvin_helmholtz` at ``--n-side``^2 (2D, periodic unit square),
for each density contrast of ``--contrasts`` (1: equal densities; 2: McNally et al.'s),
with four artificial viscosities: the Morris-Monaghan switch (sphastro's default,
alpha 0.1-1) and a constant alpha = 1 (``switch="none"``), each without and with the
Balsara limiter (``balsara=True``; a constant alpha with it is SWIFT's planetary
scheme's viscosity), all with the kernel-sum density; at a contrast above 1 also the
evolved density (``density_estimate="evolved"``, the contact treatment of the
"Planetary matter" page) with the switch and with the limited constant alpha. Each run
goes to ``--t-end`` on all cores, measuring the seeded mode's amplitude
(:func:`~sphastro.scenes.kelvin_helmholtz.kh_amplitude`) every ``--every``.

Two tables go to ``--write``: ``kelvin_helmholtz.ecsv`` (a row a run: the growth
M(t1)/M(t0) over ``--window`` t0 t1, past the seed's transient and before saturation,
as the test measures it at 96^2, with its rate ln(M(t1)/M(t0))/(t1 - t0); the peak
amplitude and when; |dE/E|, steps, wall time) and ``kelvin_helmholtz_series.ecsv``
(the amplitude against time, a column a run), with the machine, date and command.

Run: ``python benchmarks/kelvin_helmholtz.py [--write docs/data]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import astropy.units as u
import numpy as np
from astropy.table import QTable

from sphastro import Simulation
from sphastro.io import write_table
from sphastro.physics.hydro import ArtificialViscosity
from sphastro.scenes.kelvin_helmholtz import kelvin_helmholtz, kh_amplitude
from sphastro.studies import machine_meta

#: (name, switch, balsara)
VISCOSITIES = (
    ("switch", "morris-monaghan", False),
    ("switch_balsara", "morris-monaghan", True),
    ("constant", "none", False),
    ("constant_balsara", "none", True),
)


def run(n_side: int, contrast: float, estimate: str, switch: str, balsara: bool, times,
        window) -> dict:  # fmt: skip
    visc = ArtificialViscosity(switch=switch, balsara=balsara)
    scene = kelvin_helmholtz(n_side, density_contrast=contrast, viscosity=visc,
                             density_estimate=estimate)  # fmt: skip
    sim = Simulation(scene, progress=False)
    t0 = time.perf_counter()
    amps = [kh_amplitude(sim.particles)]
    for t in times[1:]:
        sim.run(float(t))
        amps.append(kh_amplitude(sim.particles))
    wall = time.perf_counter() - t0
    amps = np.array(amps)
    m0, m1 = (float(np.interp(t, times, amps)) for t in window)
    return {
        "density_contrast": contrast, "density_estimate": estimate, "switch": switch,
        "balsara": balsara, "growth": m1 / m0,
        "growth_rate": np.log(m1 / m0) / (window[1] - window[0]),
        "growth_bound": scene.parameters["growth_bound"],
        "peak_amplitude": float(amps.max()), "peak_time": float(times[np.argmax(amps)]),
        "final_amplitude": float(amps[-1]),
        "energy_error": sim.conservation()["energy_relative_change"],
        "steps": sim.steps, "particles": sim.particles.n, "wall_time": wall,
        "amplitudes": amps,
    }  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-side", type=int, default=128)
    ap.add_argument("--contrasts", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--t-end", type=float, default=1.5)
    ap.add_argument("--every", type=float, default=0.05)
    ap.add_argument("--window", type=float, nargs=2, default=[0.3, 0.9],
                    help="the times t0 t1 of the growth M(t1)/M(t0)")  # fmt: skip
    ap.add_argument("--write", type=Path, help="directory for the two tables")
    args = ap.parse_args(argv)
    times = np.round(np.arange(0.0, args.t_end + 1e-9, args.every), 10)
    rows, series = [], QTable({"time": times})
    cases = [(c, "summation", v) for c in args.contrasts for v in VISCOSITIES]
    cases += [(c, "evolved", v) for c in args.contrasts if c != 1
              for v in VISCOSITIES if v[0] in ("switch", "constant_balsara")]  # fmt: skip
    for contrast, estimate, (name, switch, balsara) in cases:
        r = run(args.n_side, contrast, estimate, switch, balsara, times, args.window)
        case = f"{name}_c{contrast:g}" + ("_evolved" if estimate == "evolved" else "")
        series[case] = r.pop("amplitudes")
        rows.append({"case": case, "viscosity": name, **r})
        print(f"{case}: growth {r['growth']:.3f}, rate {r['growth_rate']:.3f} "
                  f"(bound {r['growth_bound']:.3f}), "
                  f"peak {r['peak_amplitude']:.4f} at {r['peak_time']:.2f}, "
                  f"|dE/E| {abs(r['energy_error']):.1e}, {r['steps']} steps, "
                  f"{r['wall_time']:.1f} s", flush=True)  # fmt: skip
    table = QTable(rows=rows)
    table["wall_time"].unit = u.s
    meta = {"n_side": args.n_side, "t_end": args.t_end, "every": args.every,
            "window": list(args.window), **machine_meta()}  # fmt: skip
    table.meta.update(meta)
    series.meta.update(meta)
    table.pprint_all()
    if args.write:
        write_table(table, args.write / "kelvin_helmholtz.ecsv")
        write_table(series, args.write / "kelvin_helmholtz_series.ecsv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
