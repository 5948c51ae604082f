# PySPH's own dam_break_2d (pysph.examples.dam_break_2d, defaults): a 1 m x 2 m column in a
# 4 m x 4 m tank, dx = 0.03 m, hdx 1.3, Tait (gamma 7, c0 = 10 sqrt(2 g H)), artificial
# viscosity alpha 0.1, to t = 0.3 s.  sphjax's walls are its boundary integrals, not PySPH's
# two layers of wall particles, and its density diffusion is Molteni's (delta 0.1).
name: pysph_dam_break_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [4.0, 4.0]}
fluid:
  - region: {type: box, lower: [0.0, 0.0], upper: [1.0, 2.0]}
    lattice: square
    initial: {type: hydrostatic}
particles: {spacing: 0.03, hdx: 1.3}
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0}
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.1, beta: 0.0}
density_diffusion: {delta: 0.1}
solver: {t_end: 0.3, frame_interval: 0.01, dt_factor: 0.25}
