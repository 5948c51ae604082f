# 2D dam-break bore onto a beach, for quick hard impacts: a water column a = 0.125 m wide and
# 2a = 0.25 m high (the n = 2 column of Martin & Moyce 1952) is released at the offshore wall of
# the dry flume of tsunami_beach_2d (the bundled 1:19.85 beach
# sphjax/data/synolakis_beach.csv, toe at x = 1.3 m).  The surge runs along the bed at about
# 2 sqrt(g a) ~ 2.2 m/s, climbs the slope and slams into the seawall, the domain's vertical face
# at x = 1.9 m (the beach is 3 cm high there), at t ~ 0.8 s.  The domain floor is 5 cm below the
# bed so that only the coast is a wall there.
name: dam_break_bore_2d
dim: 2
dtype: float32
domain: {lower: [0.0, -0.05], upper: [1.9, 0.45]}
coast: {profile: synolakis_beach.csv}
fluid:
  - region: {type: box, lower: [0.0, 0.0], upper: [0.125, 0.25]}
    lattice: square
    initial: {type: hydrostatic}
particles: {spacing: 0.005, hdx: 1.3}                    # a/dx = 25
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0}                            # c0 = 10 sqrt(2 g 2a)
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
neighbours: {capacity_factor: 1.5}
solver: {t_end: 1.2, frame_interval: 0.02, dt_factor: 0.25}
