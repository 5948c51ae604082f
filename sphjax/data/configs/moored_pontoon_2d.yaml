# 2D floating breakwater: a solitary wave (H/d = 0.2) passes a pontoon (0.2 m x 0.06 m,
# density 500 kg/m^3, floating at its 0.03 m draught) held by two mooring lines from anchors
# on the bed, one seaward and one landward (pull-only springs of 500 N/m per metre of depth,
# 1.4 % short of their start length: a small pretension).  The bodies effect (MuJoCo MJX)
# integrates the pontoon with its lines; result.nc has the lines' tension (mooring_tension,
# mooring_peak_tension) and the pontoon's heave, surge and roll (body_*); the summary gives
# each line's largest tension with its time.  docs/bodies.md.
name: moored_pontoon_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [6.0, 0.35]}
fluid:
  - region: {type: water, level: 0.2}
    lattice: square
    initial: {type: solitary_wave, height: 0.04, crest: 1.0}   # 3 m off: 0.5 mm at the pontoon
bodies:
  - name: pontoon
    shape: {type: box, lower: [3.9, 0.17], upper: [4.1, 0.23]}
    density: 500.0
    moorings:
      - {anchor: [3.6, 0.0], fairlead: [3.9, 0.17], stiffness: 500.0, length: 0.34}
      - {anchor: [4.4, 0.0], fairlead: [4.1, 0.17], stiffness: 500.0, length: 0.34}
particles: {spacing: 0.01, hdx: 2.0}                     # d/dx = 20, draught/dx = 3
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.6}            # c0 = 10 x the wave's celerity sqrt(g (d + H))
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.fourtakas, walls, bodies]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
solver: {t_end: 3.5, frame_interval: 0.02, dt_factor: 0.25}
