# 2D hydrostatic tank: water of depth H = 1 m at rest in a 2 m wide tank whose walls are
# the domain's bounding box.  After settling, p(y) should equal rho g (H - y) and the water
# should stay at rest (tests/validation/test_hydrostatic.py, experiments/validation/hydrostatic.py).
# Wendland C2 with h = 2 dx: its lattice gradient moment is within 0.1 % of 1 (at h = 1.3 dx
# it is 2.6 % low, which biases p by as much), and it keeps the square lattice stable at
# rest (the quintic spline at h = dx lets the rows near the walls slip after ~1 s).
name: hydrostatic_2d
dim: 2
dtype: float32
domain: {lower: [0.0, 0.0], upper: [2.0, 1.2]}
fluid:
  - region: {type: box, lower: [0.0, 0.0], upper: [2.0, 1.0]}
    lattice: square
    initial: {type: hydrostatic}
particles: {spacing: 0.02, hdx: 2.0}                    # H/dx = 50
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0}                            # c0 = 10 sqrt(2 g H)
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.fourtakas, walls]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
solver: {t_end: 4.0, frame_interval: 0.1, dt_factor: 0.25}
