# 2D flume for breakwater design: a solitary wave (H = 0.03 m on d = 0.1 m, H/d = 0.3) runs
# over a submerged rubble-mound breakwater onto a 1:4 beach (a sloped plane, the protected
# shore).  The impulse record bins the normal impulse on the beach along x; the design study
# breakwater_design_2d moves and reshapes the mound to reduce it.
# d/dx = 5 keeps one reverse-mode rollout (~1,900 steps, ~500 particles) at tens of seconds on
# 2 CPU cores; refine particles.spacing for real studies.
name: breakwater_flume_2d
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
    shape: {type: mound, center: [0.9], base: -0.01, crest_height: 0.06, crest_width: 0.04, slope: 1.5}
particles: {spacing: 0.02, hdx: 1.3}
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.3}
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls, impulse]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.05}
impulse: {shore: beach, bin_size: 0.05, protected: {lower: [1.45], upper: [1.8]}}
solver: {t_end: 1.4, frame_interval: 0.1, dt_factor: 0.3}
