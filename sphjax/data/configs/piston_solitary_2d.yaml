# 2D piston wavemaker: Goring's (1978) paddle motion makes a solitary wave of H/d = 0.1 on still
# water d = 0.1 m deep in a walled channel 20 d long.  The paddle is the channel's back wall (the
# wavemaker.piston effect replaces the lower x face): it moves with dX/dt = c eta/(d + eta),
# eta = H sech^2(k (c t - X - x0)), k d = sqrt(3H/4d), c = sqrt(g (d + H)) = 1.039 m/s, through a
# stroke of sqrt(16 H d / 3) = 7.3 cm.  x0 = arccosh(10)/k = 1.09 m (the paddle starts at 1 % of H),
# so the crest leaves the paddle at t ~ 1.05 s and is ~9 d out at t_end = 2 s, while the wave's front
# has not yet reached the far wall.  tests/test_wavemaker.py runs it at d/dx = 15 and measures
# the crest height and celerity between 6 d and 10 d.  Kernel: the quintic spline (support 3.9 dx),
# as in solitary_wave_2d.yaml; with Wendland C2 at h = 1.3 dx (support 2.6 dx) the wave came out
# 0.85 H at d/dx = 15 (quintic: 0.98 H).
name: piston_solitary_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [2.0, 0.15]}
fluid:
  - region: {type: water, level: 0.1}
    lattice: square
    initial: {type: hydrostatic}
wavemaker: {type: goring, height: 0.01, depth: 0.1}
particles: {spacing: 0.005, hdx: 1.3}                    # d/dx = 20
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.039}          # c0 = 10 c
kernels: {default: quintic_spline}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls, wavemaker.piston]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
solver: {t_end: 2.0, frame_interval: 0.02, dt_factor: 0.25}
