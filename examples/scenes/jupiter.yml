# A relaxed n = 1 polytropic Jupiter left on its own for 5 h:
#   sphastro run examples/scenes/jupiter.yml
name: jupiter
initial_conditions:
  builder: planet              # relaxes the planet first (a minute at 5000 particles)
  mass: 1 M_jup                # dimensional values carry their units
  radius: 1 R_jup
  n_particles: 5000
  polytropic_index: 1.0
  tolerance: 0.02
physics:
  hydro:
    eos: 2.0                   # ideal gas on the n = 1 polytrope's adiabat, gamma = 1 + 1/n
  self_gravity:
    softening: smoothing_length
    opening_angle: 0.5
t_end: 5 h
output:
  directory: jupiter_output
  snapshot_every: 1 h
  diagnostics_every: 10 min    # jupiter_output/diagnostics.ecsv
