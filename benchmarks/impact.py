"""The Moon-forming impact (issue 17): Canup (2004)'s canonical case at one resolution.

Builds :func:`sphastro.scenes.moon_forming_impact` (target 0.887 M_earth, impactor
0.133 M_earth, 30% iron / 70% rock, ANEOS or Tillotson, contact at v_esc, b = 0.7), runs
it with :func:`sphastro.run_collision` to ``--t-end`` and writes, to ``--write``:

- ``impact_<EOS>_<N>.ecsv``: the diagnostics table (energies, angular momentum, bound
  mass, the disk's mass, angular momentum and iron fraction, the predicted satellite
  mass) with the wall times, step count, conservation and timers in its meta;
- ``impact_<EOS>_<N>_maps.npz``: log10 of the projected column density (code units) of
  iron and of rock (z-axis, in a box of +-``--extent`` target radii) at the end.

Nothing else should run meanwhile.

``--balsara`` turns on the Balsara shear limiter (the file names then end in
``_balsara``).

A run longer than a sitting (10^5 particles: hours) goes in pieces with ``--run-dir DIR``:
the run writes ``DIR/checkpoint.hdf5`` every ``--checkpoint-every`` of wall time (and its
``diagnostics.ecsv`` as it goes); the same command, started again after an interruption
(a kill, a reboot), resumes from the last checkpoint instead of building the bodies
again. Its run time is then the sum of the pieces' (the work lost after the last
checkpoint not counted), stored with the number of pieces.

Run: ``python benchmarks/impact.py [--n-particles 10000] [--eos ANEOS] [--t-end "24 h"]
[--balsara] [--run-dir DIR [--checkpoint-every "10 min"]] [--write docs/data]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import astropy.units as u
import numpy as np

from sphastro import run_collision
from sphastro.diagnostics import IRON_IDS, projected_density
from sphastro.io import write_table
from sphastro.physics.hydro import DENSITY_ESTIMATES
from sphastro.runs import CHECKPOINT_NAME, resume_collision
from sphastro.scenes import moon_forming_impact
from sphastro.studies import machine_meta

LUNAR_MASS = 7.342e22 * u.kg


def material_maps(particles, extent: float, pixels: int = 160) -> dict:
    """Column density of iron and of everything else, projected along z (code units),
    about the centre of mass of the bound remnant's densest part (the origin here)."""
    from sphastro import Particles

    ids = particles.fields["material_id"]
    iron = np.isin(ids, IRON_IDS)
    out = {}
    for name, sel in (("iron", iron), ("rock", ~iron)):
        part = Particles(particles.positions[sel], particles.velocities[sel],
                         particles.masses[sel], particles.internal_energy[sel],
                         particles.smoothing_length[sel])  # fmt: skip
        out[name] = projected_density(part, extent=extent, pixels=pixels)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-particles", type=int, default=10_000)
    ap.add_argument("--eos", default="ANEOS", choices=("ANEOS", "Tillotson"))
    ap.add_argument("--t-end", default="24 h")
    ap.add_argument("--density-estimate", default="summation", choices=DENSITY_ESTIMATES,
                    help="the hydro module's density (evolved: the treatment of material "
                    "contacts)")  # fmt: skip
    ap.add_argument("--balsara", action="store_true",
                    help="the Balsara shear limiter on the artificial viscosity")  # fmt: skip
    ap.add_argument("--extent", type=float, default=6.0, help="map half-width (target radii)")
    ap.add_argument("--write", type=Path, help="directory for the table and maps")
    ap.add_argument(
        "--run-dir", type=Path, help="checkpoint the run here and resume from it (see the notes)"
    )
    ap.add_argument("--checkpoint-every",
                    help="wall time between checkpoints in --run-dir (10 min)")  # fmt: skip
    args = ap.parse_args(argv)
    if args.checkpoint_every is not None and args.run_dir is None:
        ap.error("--checkpoint-every: only with --run-dir (where the checkpoints go)")
    # What a resumed run must match (stored in the scene, so in the checkpoint).
    setting = {"n_particles": args.n_particles, "eos": args.eos, "t_end": args.t_end,
               "density_estimate": args.density_estimate, "balsara": args.balsara}  # fmt: skip
    checkpoint = None if args.run_dir is None else args.run_dir / CHECKPOINT_NAME
    if checkpoint is not None and checkpoint.is_file():

        def check_and_count(sim):
            stored = sim.scene.parameters.get("benchmark_setting")
            if stored != setting:
                ap.error(f"--run-dir: {checkpoint} holds another run ({stored}), not {setting}")
            sim.scene.parameters["pieces"] += 1

        run = resume_collision(checkpoint, progress=False, on_resume=check_and_count)
    else:
        t0 = time.perf_counter()
        scene = moon_forming_impact(args.n_particles, eos=args.eos,
                                    t_end=u.Quantity(args.t_end),
                                    density_estimate=args.density_estimate,
                                    balsara=args.balsara, progress=False)  # fmt: skip
        scene.parameters["build_wall_time"] = (time.perf_counter() - t0) * u.s
        scene.parameters["benchmark_setting"] = setting
        scene.parameters["pieces"] = 1
        kept = {}
        if args.run_dir is not None:
            args.run_dir.mkdir(parents=True, exist_ok=True)
            kept = {"output": args.run_dir, "n_maps": 0,
                    "checkpoint_every": u.Quantity(args.checkpoint_every or "10 min")}  # fmt: skip
        run = run_collision(scene, progress=False, **kept)
    scene = run.simulation.scene
    t_build = scene.parameters["build_wall_time"].to_value(u.s)
    sim, d = run.simulation, run.diagnostics
    keep = ["time", "total_energy", "angular_momentum", "bound_mass", "separation",
            "disk_mass", "disk_angular_momentum", "disk_iron_fraction", "satellite_mass",
            "steps", "wall_time"]  # fmt: skip
    table = d[keep]
    table.meta.update({k: v for k, v in d.meta.items() if not isinstance(v, dict)})
    table.meta.update({
        "n_particles": args.n_particles, "eos": args.eos, "t_end": u.Quantity(args.t_end),
        "density_estimate": args.density_estimate, "balsara": args.balsara,
        "build_wall_time": t_build * u.s, "run_wall_time": sim.wall_time * u.s,
        "steps": sim.steps, "contact_time": scene.parameters["contact_time"],
        "pieces": scene.parameters["pieces"], "resorts": sim.resorts,
        "disk_mass_lunar": float(d["disk_mass"][-1] / LUNAR_MASS),
        "satellite_mass_lunar": float(d["satellite_mass"][-1] / LUNAR_MASS),
        **{f"timer_{k}": round(sim.timers.seconds[k], 2) for k in sorted(sim.timers.seconds)},
        **machine_meta(),
    })  # fmt: skip
    table.pprint(max_lines=40, max_width=200)
    print(f"N = {args.n_particles} ({args.eos}): disk {table.meta['disk_mass_lunar']:.2f} "
          f"lunar masses, predicted satellite {table.meta['satellite_mass_lunar']:.2f}; "
          f"max |dE/E| {d.meta['energy_relative_change']:.2e}, angular momentum "
          f"{d.meta['angular_momentum_relative_change']:.2e}; build {t_build:.0f} s, run "
          f"{sim.wall_time:.0f} s, {sim.steps} steps")  # fmt: skip
    if args.write:
        stem = f"impact_{args.eos}_{args.n_particles}"
        if args.density_estimate != "summation":
            stem += f"_{args.density_estimate}"
        if args.balsara:
            stem += "_balsara"
        write_table(table, args.write / f"{stem}.ecsv")
        maps = material_maps(sim.particles, args.extent)
        # log10 of the column density (code units) in float16: a small file for the docs.
        logs = {k: np.log10(np.maximum(v, 1e-12)).astype(np.float16) for k, v in maps.items()}
        np.savez_compressed(args.write / f"{stem}_maps.npz", **logs, extent=args.extent)
    return 0


if __name__ == "__main__":
    sys.exit(main())
