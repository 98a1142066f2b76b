"""Navier-Stokes terms benchmark: cost per particle update, decay-rate convergence, energy.

Prints three tables:

1. cost: time per particle update (one force evaluation + integration step, per particle)
   with hydro alone and with viscosity and/or heat conduction on, and each module's own
   share from the per-module timers, on a periodic lattice with noisy v and u;
2. convergence: particles per wavelength N against the relative error of the measured
   decay rate (shear wave: nu k^2; temperature wave: kappa k^2), for two kernels;
3. energy: |dE_total| / dE_kinetic dissipated by viscosity (shear wave, A = 0.1 c_s).

Run: ``python benchmarks/navier_stokes.py [--serial] [--quick] [--dim 2|3]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sphastro import (
    Box,
    HeatConduction,
    Hydrodynamics,
    IdealGas,
    Particles,
    Scene,
    Simulation,
    UnitSystem,
    Viscosity,
    scenes,
)

CONFIGS = {
    "hydro": (False, False),
    "hydro + viscosity": (True, False),
    "hydro + conduction": (False, True),
    "hydro + both": (True, True),
}


def _noisy_lattice(n_side: int, dim: int, seed: int = 0) -> Particles:
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) / n_side
    x = np.stack(np.meshgrid(*([g] * dim), indexing="ij"), -1).reshape(-1, dim)
    v = 1e-2 * rng.normal(size=x.shape)
    u = 1.0 + 0.1 * rng.uniform(-1, 1, len(x))
    return Particles(x, v, masses=1.0 / len(x), internal_energy=u)


def cost(n_side: int, dim: int, steps: int, parallel: bool, repeat: int):
    rows = []
    for label, (visc, cond) in CONFIGS.items():
        best = None
        for _ in range(repeat):
            physics = [Hydrodynamics(IdealGas(5 / 3), parallel=parallel)]
            if visc:
                physics.append(Viscosity(1e-3, bulk=1e-3, parallel=parallel))
            if cond:
                physics.append(HeatConduction(1e-3, parallel=parallel))
            p = _noisy_lattice(n_side, dim)
            box = Box.periodic_box(np.zeros(dim), np.ones(dim))
            sim = Simulation(Scene(p, physics, UnitSystem.dimensionless(), box=box),
                             progress=False)  # fmt: skip
            before = dict(sim.timers.seconds)  # set-up and compilation, not timed
            t0 = time.perf_counter()
            sim.run(t_end=1e9, max_steps=steps)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                own = {k: v - before.get(k, 0.0) for k, v in sim.timers.seconds.items()}
                best = (wall, sim, own)
        wall, sim, own = best
        per = 1e6 / (sim.steps * sim.particles.n)
        shares = [own.get(k, 0.0) * per for k in ("hydro", "viscosity", "heat_conduction")]
        rows.append((label, wall * per, *shares))
    return rows, sim.particles.n


def convergence(quick: bool, parallel: bool):
    top = 64 if quick else 128
    cases = [
        ("shear wave 2D", lambda n, k: scenes.shear_wave(n, kernel=k, parallel=parallel),
         [16, 32, 64, top]),
        ("temperature 1D", lambda n, k: scenes.temperature_wave(n, kernel=k, parallel=parallel),
         [16, 32, 64, 128, 256]),
        ("temperature 2D",
         lambda n, k: scenes.temperature_wave(n, dim=2, kernel=k, parallel=parallel),
         [16, 32, 64] + ([] if quick else [128])),
    ]  # fmt: skip
    for label, build, sizes in cases:
        for kernel in ("cubic", "quintic"):
            for n in sizes:
                t0 = time.perf_counter()
                fit = scenes.measure_decay(build(n, kernel), samples=4)
                yield (label, kernel, n, fit.simulation.particles.n, fit.simulation.steps,
                       fit.relative_error, time.perf_counter() - t0)  # fmt: skip


def energy(parallel: bool):
    for factor in (0.25, 0.125, 0.0625):
        scene = scenes.shear_wave(32, amplitude=0.1, parallel=parallel)
        scene.physics[1].timestep_factor = factor
        sim = Simulation(scene, progress=False)
        e0 = sim.energy()
        sim.run()
        e1 = sim.energy()
        lost = e0["kinetic"] - e1["kinetic"]
        yield factor, sim.steps, lost / e0["kinetic"], abs(e1["total"] - e0["total"]) / lost


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--serial", action="store_true", help="single-threaded loops")
    ap.add_argument("--quick", action="store_true", help="skip the largest convergence runs")
    ap.add_argument("--dim", type=int, default=2, choices=(2, 3), help="cost-table dimension")
    ap.add_argument("--steps", type=int, default=50, help="steps per cost run (50)")
    ap.add_argument("--repeat", type=int, default=3, help="best of K cost runs (3)")
    args = ap.parse_args()
    parallel = not args.serial
    mode = "parallel" if parallel else "serial"

    n_side = 64 if args.dim == 2 else 16
    rows, n = cost(n_side, args.dim, args.steps, parallel, args.repeat)
    print(f"Cost per particle update [us], {args.dim}D periodic lattice of {n} particles, "
          f"cubic kernel, {args.steps} steps, {mode}")  # fmt: skip
    head = f"{'modules':<20} {'total':>8} {'hydro':>8} {'viscosity':>10} {'conduction':>11}"
    print(head)
    print("-" * len(head))
    for label, total, hydro, visc, cond in rows:
        print(f"{label:<20} {total:>8.2f} {hydro:>8.2f} {visc:>10.2f} {cond:>11.2f}", flush=True)

    print(f"\nDecay-rate error against the analytic rate (measured / analytic - 1), {mode}")
    head = (f"{'scene':<15} {'kernel':<8} {'N/lambda':>8} {'particles':>9} {'steps':>6} "
            f"{'rate error':>11} {'wall [s]':>9}")  # fmt: skip
    print(head)
    print("-" * len(head))
    for label, kernel, n, npart, steps, err, wall in convergence(args.quick, parallel):
        print(f"{label:<15} {kernel:<8} {n:>8} {npart:>9} {steps:>6} {err:>+11.2e} "
              f"{wall:>9.2f}", flush=True)  # fmt: skip

    print("\nEnergy with viscosity on: shear wave, N = 32, A = 0.1 c_s, one e-folding time")
    head = f"{'C_visc':>7} {'steps':>6} {'dE_kin/E_kin':>13} {'|dE|/dE_kin':>12}"
    print(head)
    print("-" * len(head))
    for factor, steps, frac, err in energy(parallel):
        print(f"{factor:>7} {steps:>6} {frac:>13.3f} {err:>12.2e}", flush=True)


if __name__ == "__main__":
    main()
