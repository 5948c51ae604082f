# The main job (make demo): a 2D cross-shore section of a tsunami striking a coast with a
# building on its shore, with and without an offshore breakwater.
# A solitary wave of height H = 0.05 m on still water d = 0.1 m deep (H/d = 0.5, a strong,
# steep tsunami-like wave; crest at x = 0.45 m, travelling onshore) crosses a rubble-mound
# breakwater (crest 1 cm below the still water, x = 0.8 m), runs up a 1:4 beach (toe at
# x = 1.1 m, still-water shoreline at x = 1.5 m) and strikes a building 0.1 m wide standing
# on the beach at x = 1.6 m (its ground 2.5 cm above the still water).  dx = 6.25 mm puts the
# wave 8 particles high (H/dx = 8); the run ends when the run-up is over (the contact tip has
# stayed 2 dx below its highest point for 0.25 s), at the latest at t = 1.8 s.  Loads are per
# metre of span.
# experiments/main_job/run.py compares it with the same scene at twice the resolution.
name: tsunami_shore_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [1.85, 0.35]}
fluid:
  - region: {type: water, level: 0.1}
    lattice: square
    initial: {type: solitary_wave, height: 0.05, crest: 0.45, depth: 0.1}
solids:
  - name: beach
    shape: {type: halfspace, point: [1.1, 0.0], normal: [-0.25, 1.0]}      # 1:4 slope from x = 1.1 m
  - name: breakwater
    shape: {type: mound, center: [0.8], base: -0.01, crest_height: 0.09, crest_width: 0.06, slope: 1.5}
  - name: building
    shape: {type: box, lower: [1.6, 0.05], upper: [1.7, 0.3]}
particles: {spacing: 0.00625, hdx: 1.3}                 # H/dx = 8, d/dx = 16
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 2.0}                 # c0 = 20 m/s
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls, impulse, inundation]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
neighbours: {capacity_factor: 2.0, count_jitter: 0.05}  # no re-allocation (each is a recompile)
impulse: {shore: beach, bin_size: 0.025}
inundation: {ground: beach, stop_after_runup: true}
solver: {t_end: 1.8, frame_interval: 0.05, dt_factor: 0.25}
