# 2D solitary wave on a flat bed (validation): H/d = 0.1 on still water of depth d = 0.1 m in a
# walled channel 28 d long.  eta = H sech^2(k (x - x1)), k d = sqrt(3H/4d), u = sqrt(g/d) eta; the
# crest starts at x1 = 0.9 m (one half-length L = 7.95 d from the back wall, where eta < 5 % of H)
# and travels 10 d in t_end = 0.96 s at c = sqrt(g (d + H)) = 1.039 m/s.
# tests/validation/test_solitary_wave.py runs it at d/dx = 20, experiments/validation/solitary_wave.py
# at d/dx = 20-40 and reports the celerity error and the amplitude change.
# Kernel: with Wendland C2 at h = 1.3 dx (support 2.6 dx) the crest decays and the wave's front
# flattens into a shelf as it travels, more so at finer dx (amplitude -5 % at d/dx 14, -10.5 % at
# 20); the quintic spline (support 3.9 dx) keeps it (-0.3 % at d/dx 20, celerity +0.1 %).
name: solitary_wave_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [2.8, 0.15]}
fluid:
  - region: {type: water, level: 0.1}
    lattice: square
    initial: {type: solitary_wave, height: 0.01, crest: 0.9}
particles: {spacing: 0.005, hdx: 1.3}                    # d/dx = 20
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.039}          # c0 = 10 c
kernels: {default: quintic_spline}                       # support 3h = 3.9 dx: see below
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
solver: {t_end: 0.96, frame_interval: 0.04, dt_factor: 0.25}
