# 3D dam break after Martin & Moyce (1952): the 2D column a x 2a (a = 2.25 in) extruded
# across a thin tank of width a/2 (y), tank 5a long (x, as in the 2D scene), z vertical.  The side walls are
# free-slip, so the surge front should follow the 2D data (Table 2).  a/dx = 20 on an HCP lattice.
name: dam_break_3d
dim: 3
dtype: float32
domain: {lower: [0.0, 0.0, 0.0], upper: [0.28575, 0.028575, 0.2]}
fluid:
  - region: {type: box, lower: [0.0, 0.0, 0.0], upper: [0.05715, 0.028575, 0.1143]}
    lattice: hcp
    initial: {type: hydrostatic}
particles: {spacing: 0.0028575, hdx: 1.3}                # a/dx = 20
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0}
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls]
gravity: [0.0, 0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
solver: {t_end: 0.2, frame_interval: 0.01, dt_factor: 0.25}
