# Sod's shock tube from a scene file:  sphastro run examples/scenes/sod.yml
name: sod
initial_conditions:
  builder: shock_tube          # any argument of sphastro.scenes.shock_tube
  n_particles: 1000
  left: [1.0, 0.0, 1.0]        # density, velocity, pressure
  right: [0.125, 0.0, 0.1]
  gamma: 1.4
physics:                       # only these run (they replace the builder's modules;
  hydro:                       # parameters not given here are the builder's)
    eos: 1.4                   # an ideal gas of gamma 1.4
    kernel: cubic
    courant: 0.5
    viscosity: {alpha_max: 1.0, alpha_min: 0.1, conductivity: 1.0}
t_end: 0.2                     # dimensionless problem: plain numbers
output:
  directory: sod_scene_output
  snapshot_every: 0.05
