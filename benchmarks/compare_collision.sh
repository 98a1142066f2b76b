#!/usr/bin/env bash
# Side-by-side timing of the default head-on collision (2 x 10^4 particles) to a short
# end time, for two checkouts of sphastro (e.g. before and after a refactor), run
# alternately so that drift of a shared machine hits both alike.
#
#   benchmarks/compare_collision.sh OLD_CHECKOUT NEW_CHECKOUT [T_END] [REPEATS]
#
# Each checkout runs with its own sources first on PYTHONPATH (its own Numba cache); the
# planet (10^4 particles) is relaxed once, by NEW, and both collide that same file. Prints
# each run's wall time, steps and timers (from diagnostics.ecsv).
set -euo pipefail
old=$(cd "$1" && pwd); new=$(cd "$2" && pwd); t_end=${3:-"4 h"}; repeats=${4:-2}
work=$(mktemp -d)
py=${PYTHON:-python}
cd "$work"  # (not inside a checkout: python -c puts the current directory first on the path)
PYTHONPATH=$new $py -m sphastro.cli planet --n-particles 10000 --output "$work/J" --no-plot >/dev/null
for k in $(seq "$repeats"); do
  for side in old new; do
    src=$([ $side = old ] && echo "$old" || echo "$new")
    out="$work/$side$k"
    start=$(date +%s.%N)
    PYTHONPATH=$src $py -c "import sys; from sphastro.cli import main; sys.exit(main(sys.argv[1:]))" \
      collide --target "$work/J/planet.hdf5" --t-end "$t_end" --output "$out" --no-plot >/dev/null 2>&1
    end=$(date +%s.%N)
    echo "== $side run $k: $(echo "$end - $start" | bc) s wall (process)"
    PYTHONPATH=$new $py - "$out/diagnostics.ecsv" <<'PY'
import sys
from astropy.table import QTable
m = QTable.read(sys.argv[1]).meta
run = m["run"]
timers = run["timers"]
def sec(t):
    w = t.get("wall_time", t.get("wall_time_s"))
    return float(getattr(w, "value", w))
wall = run.get("wall_time", run.get("wall_time_s"))
print(f"   run wall {float(getattr(wall, 'value', wall)):.1f} s, steps {run['steps']}, "
      f"updates {run['particle_updates']}, |dE/E| {m['energy_relative_change']:.3e}")
for name in sorted(timers):
    print(f"   {name:28s} {timers[name]['calls']:6d} calls {sec(timers[name]):8.2f} s")
PY
  done
done
echo "work directory: $work"
