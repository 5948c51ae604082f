# 2D dam break after Martin & Moyce (1952): water column a x 2a (a = 2.25 in) at the left wall.
# The tank is 5a long, not 4a: Table 2 runs to Z = x/a = 3.89 inside the validated window
# T <= 3.3 (4.11 at T = 3.33), and in a 4a tank the simulated front touches the far wall by
# T = 2.9, so the last points would measure wall contact instead of the free surge.
name: dam_break_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [0.28575, 0.2]}      # tank 5a long, 3.5a high
fluid:
  - region: {type: box, lower: [0.0, 0.0], upper: [0.05715, 0.1143]}
    lattice: square
    initial: {type: hydrostatic}
particles: {spacing: 0.00142875, hdx: 1.3}               # a/dx = 40 (a = 0.05715 m)
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0}
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02, beta: 8.0}           # beta: the impacts' quadratic term
density_diffusion: {delta: 0.1}
solver: {t_end: 0.4, frame_interval: 0.01, dt_factor: 0.25}
