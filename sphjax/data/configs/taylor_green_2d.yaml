# 2D Taylor-Green vortex on the periodic unit square, U = 1 m/s, nu = 0.01 m^2/s (Re = 100):
# u = -U e^{bt} cos(2 pi x) sin(2 pi y), v = U e^{bt} sin(2 pi x) cos(2 pi y), b = -8 pi^2/Re.
# Validation: tests/validation/test_taylor_green.py against tests/data/tgv2d_Re100_decay.csv,
# experiments/validation/taylor_green.py at this resolution.
# Particle shifting is what makes this case work: without it the lattice is stretched into
# lines at the four hyperbolic stagnation points by t ~ 0.3 and the vortex loses half its
# kinetic energy to noise by t ~ 1 (a kinematic effect that finer particles do not cure).
name: taylor_green_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [1.0, 1.0], periodic: true}
fluid:
  - region: {type: box, lower: [0.0, 0.0], upper: [1.0, 1.0]}
    lattice: square
    initial: {type: taylor_green, speed: 1.0, length: 1.0}
particles: {spacing: 0.02, hdx: 1.0}                    # L/dx = 50
material: {rest_density: 1.0, viscosity: 0.01}
eos: {type: linear, sound_speed: 10.0, allow_tension: true}                # c0 = 10 U
kernels: {default: quintic_spline}
density: {method: continuity}
effects: [pressure, viscosity.laminar, density_diffusion.molteni, shifting]
density_diffusion: {delta: 0.1}
shifting: {coefficient: 4.0, anti_clumping: 0.2, max_step: 0.05}
solver: {t_end: 2.0, frame_interval: 0.05, dt_factor: 0.25}
