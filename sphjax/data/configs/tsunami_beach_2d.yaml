# 2D cross-shore tsunami: a solitary wave of height H = 0.03 m (H/d = 0.3, a breaking wave)
# on still water of depth d = 0.1 m runs up the 1:19.85 plane beach of Synolakis (1987).
# The beach is the bundled profile sphjax/data/synolakis_beach.csv (geometry files are looked
# up next to this config, then in the working directory, then in sphjax/data): flat bed to the
# toe at x = 1.3 m, shoreline at x = 3.285 m, beach top z = 0.2 m at x = 5.27 m.  The domain
# floor is 5 cm below the bed so that only the coast is a wall there.
# The crest starts at x = 0.8 m, one half-length L = 4.59 d offshore of the toe (the NTHMP set-up:
# X1 = d cot(beta) + L from the shoreline), with u = sqrt(g/d) eta; it reaches the shore at
# t ~ 2.2 s; at this resolution the tip stops climbing at t ~ 3.2 s, the end of the run (finer
# runs climb until t ~ 3.9 s).  A sponge over the first 0.3 m absorbs the small backward wave the
# initial condition sheds.  d/dx = 10 and c0 = 10 x 1.2 m/s (the largest speed, in the run-up
# bore, is ~1.05 m/s) keep a run under a minute on one core; at this resolution the run-up sheet
# thins below one particle early, so R/d comes out 0.20 against 0.55 from Synolakis' breaking
# law (0.35 / 0.45 at d/dx = 20 / 30 run to 5 s: experiments/validation/solitary_wave.py --runup-only).
name: tsunami_beach_2d
dim: 2
dtype: float32
domain: {lower: [0.0, -0.05], upper: [5.27, 0.35]}
coast: {profile: synolakis_beach.csv}
fluid:
  - region: {type: water, level: 0.1}
    lattice: square
    initial: {type: solitary_wave, height: 0.03, crest: 0.8, depth: 0.1}
particles: {spacing: 0.01, hdx: 1.3}                     # d/dx = 10
material: {rest_density: 1000.0}
eos: {type: tait, gamma: 7.0, max_speed: 1.2}            # c0 = 12 m/s
kernels: {default: wendland_c2}
density: {method: continuity}
effects: [gravity, pressure, viscosity.artificial, density_diffusion.molteni, walls, damping]
gravity: [0.0, -9.81]
artificial_viscosity: {alpha: 0.02}
density_diffusion: {delta: 0.1}
damping: {axis: 0, start: 0.3, end: 0.0, rate: 5.0}
solver: {t_end: 3.2, frame_interval: 0.05, dt_factor: 0.3}
# the shallow layer's partner counts spread far beyond the lattice start's: count them on a
# jittered lattice (K = 13, not 12) and allow more spill, so the run never re-allocates
# (each re-allocation is a recompile; two of them made this run 17 s longer)
neighbours: {count_jitter: 0.05, capacity_factor: 1.3}
