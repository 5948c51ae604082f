# Equal-budget breakwater design against the run-up on a 2D beach.
# experiments/design/equal_budget/run.py runs it against random search and checks the result.  Start: the wide, low, gently
# sloped submerged mound of flume.yaml (section 0.0072 m^2).  The optimiser may move it and
# trade crest width and side slope for crest height, but never use more material than it
# started with.  Loss: the run-up's impulse on the dry beach (protected stretch), relative to
# the starting design's.
scene: breakwater_runup_2d.yaml
structure: breakwater
variables:
  center: {lower: 0.6, upper: 1.15}
  crest_height: {lower: 0.02, upper: 0.16}      # up to 3 cm above the wave's crest
  crest_width: {lower: 0.0, upper: 0.15}
  slope: {lower: 0.25, upper: 2.5}              # side slope, horizontal : vertical
loss: {kind: protected, normalise: true}
constraints:
  method: projection
  budget: 0.0072                # m^2 of section: exactly the starting mound's
  keep_out: [{lower: [0.3], upper: [0.55]}]     # navigation channel
  in_water: true
  slide: true                   # on the budget, trade one size for another (see sphjax.design.Constraints)
optimizer: {name: adam, learning_rate: 0.1, normalise: true}    # steps of ~10 % of each range
smoothing: {members: 2, sigma: 0.05, gradient: finite_difference, step: 0.1}
iterations: 16
