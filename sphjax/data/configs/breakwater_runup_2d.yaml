# 2D run-up flume of the equal-budget design study (breakwater_design_runup_2d,
# experiments/design/equal_budget/run.py).
# A solitary wave (H = 0.03 m on d = 0.1 m, H/d = 0.3) runs over a breakwater onto a 1:4 beach.
# The protected stretch is the dry beach above the still-water line (x 1.6-2.0 m), so the
# record there is the run-up's impulse alone: still water deals it none, and a breakwater can
# in principle remove all of it (on breakwater_flume_2d the protected stretch
# starts below the waterline, where the hydrostatic load, ~40 of its 69 N s, is out of reach).
# The starting design is a plausible but poor one: a wide, low, gently sloped submerged mound.
# d/dx = 5 for the study (351 particles, 2,576 steps); run.py confirms at d/dx 10
# (particles.spacing=0.01).
name: breakwater_runup_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [2.0, 0.3]}
fluid:
  - region: {type: water, level: 0.1}
    lattice: square
    initial: {type: solitary_wave, height: 0.03, crest: 0.45, depth: 0.1}
solids:
  - name: beach
    shape: {type: halfspace, point: [1.2, 0.0], normal: [-0.25, 1.0]}      # 1:4 slope from x = 1.2 m
  - name: breakwater
    shape: {type: mound, center: [0.9], base: -0.01, crest_height: 0.04, crest_width: 0.1, slope: 2.0}
particles: {spacing: 0.02, hdx: 1.3}
# head-room for the run-up's packed tongue on the beach: a design study (1.3 x this) then
# allocates enough from the start instead of overflowing at 1.5 and recompiling at 2.24
neighbours: {capacity_factor: 1.75}
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.3}
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls, impulse]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.05}
impulse: {shore: beach, bin_size: 0.05, protected: {lower: [1.6], upper: [2.0]}}
solver: {t_end: 1.4, frame_interval: 0.1, dt_factor: 0.3}
