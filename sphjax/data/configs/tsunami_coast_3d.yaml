# 3D tsunami onto a bay: a solitary wave of height H = 0.03 m on still water d = 0.1 m deep runs
# into the bundled coast sphjax/data/bay_coast.stl (made by experiments/make_bay_coast.py; geometry
# files are looked up next to this config, then in the working directory, then in sphjax/data):
# 2.4 m cross-shore (x) by 1.2 m alongshore (y), a flat bed offshore, a 1:6 beach from x = 1.1 m
# (shoreline at x = 1.7 m) and two headlands 0.2 m high along the sides from x = 0.9 m, leaving a
# mouth 0.7 m wide.  The mesh is moved to the origin and shifted down 5 cm so that the bed is at
# z = 0 and the still water at z = 0.1 m.  The default breakwater is a rounded box across the
# middle of the mouth (x 1.0-1.1 m, y 0.45-0.75 m), its crest 3 cm above the wave crest; its
# numbers are differentiable params (solids.breakwater).  The crest starts at x = 0.7 m (its back
# tail, 5 % of H at 0.46 m behind the crest, clears the offshore wall), passes the breakwater at
# t ~ 0.3 s and reaches the shoreline at t ~ 0.9 s.  dx = 0.025 m (d/dx = 4, ~9k particles) is as
# coarse as the wave allows; at 2026-12 engine speed (~0.065 M particle-steps/s on one core in 3D)
# a full run still takes several minutes.
name: tsunami_coast_3d
dim: 3
dtype: float32
domain: {lower: [0.0, 0.0, -0.05], upper: [2.4, 1.2, 0.35]}
coast: {mesh: bay_coast.stl, scale: 1.0, offset: [0.0, 0.0, -0.05]}
solids:
  - name: breakwater
    shape: {type: rounded_box, lower: [1.0, 0.45, -0.05], upper: [1.1, 0.75, 0.16], radius: 0.02}
fluid:
  - region: {type: water, level: 0.1}
    lattice: cubic
    initial: {type: solitary_wave, height: 0.03, crest: 0.7, depth: 0.1}
particles: {spacing: 0.025, hdx: 1.3}                    # d/dx = 4
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.3}             # c0 = 13 m/s
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls, impulse, inundation]
gravity: [0.0, 0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
neighbours: {capacity_factor: 1.5}
impulse: {bin_size: 0.05}                                # plan-view bins on the coast; the shore is the coast
solver: {t_end: 1.2, frame_interval: 0.05, dt_factor: 0.25}
