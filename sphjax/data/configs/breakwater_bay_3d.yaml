# The 3D bay of tsunami_coast_3d with a rubble mound as its breakwater, the
# scene that breakwater_design_3d optimises.  Same coast, wave and resolution
# (dx = 0.025 m, d/dx = 4, ~9k particles, as coarse as the wave allows); the mound (crest
# 0.3 m long across the middle of the bay mouth, crest 3 cm above the wave crest, 1:1 side
# slopes) has differentiable centre [x, y], crest height and width, half-length and plan
# angle (solids.breakwater).  The run ends at t = 1.1 s, once the wave has run up the beach
# at the head of the bay (it reaches the shoreline at t ~ 0.9 s); the protected stretch is
# the bay head, y 0.35-0.85 m.
name: breakwater_bay_3d
dim: 3
dtype: float32
domain: {lower: [0.0, 0.0, -0.05], upper: [2.4, 1.2, 0.35]}
coast: {mesh: bay_coast.stl, scale: 1.0, offset: [0.0, 0.0, -0.05]}
solids:
  - name: breakwater
    shape: {type: mound, center: [1.05, 0.6], base: -0.01, crest_height: 0.17, crest_width: 0.04,
            slope: 1.0, length: 0.3, angle: 0.0}
fluid:
  - region: {type: water, level: 0.1}
    lattice: cubic
    initial: {type: solitary_wave, height: 0.03, crest: 0.7, depth: 0.1}
particles: {spacing: 0.025, hdx: 1.3}
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.3}
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls, impulse]
gravity: [0.0, 0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
neighbours: {capacity_factor: 1.5}
impulse: {bin_size: 0.05, protected: {lower: [1.3, 0.35], upper: [2.4, 0.85]}}
solver: {t_end: 1.1, frame_interval: 0.05, dt_factor: 0.25}
