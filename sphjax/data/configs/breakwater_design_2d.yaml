# Breakwater design study on the 2D flume: a mound moved and reshaped to shield the beach.
# Minimise the normal impulse the wave deals to the protected stretch of the beach in
# breakwater_flume_2d by moving and reshaping its mound, under a material
# budget (section area, m^2), a navigation channel that must stay clear, and the rule that
# the mound stays in the water.  Variables are the mound's SDF parameters (sphjax.geometry.shapes.Mound).
scene: breakwater_flume_2d.yaml
structure: breakwater
variables:
  center: {lower: 0.6, upper: 1.15}
  crest_height: {lower: 0.02, upper: 0.09}
  crest_width: {lower: 0.0, upper: 0.2}
loss: {kind: protected, material_weight: 0.0, normalise: true}
constraints:
  method: projection
  budget: 0.009                 # m^2 of section (the initial mound has 0.0078)
  keep_out: [{lower: [0.3], upper: [0.55]}]     # navigation channel
  in_water: true
optimizer: {name: adam, learning_rate: 0.01}
smoothing: {members: 2, sigma: 0.05, gradient: finite_difference}   # differences of the smoothed loss (docs/design-gradients.md)
iterations: 12
