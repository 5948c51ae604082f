# 3D breakwater design study on the bundled bay (run: sphjax optimize configs/breakwater_design_3d.yaml).
# Minimise the impulse the tsunami deals to the head of the bay (impulse.protected of
# configs/breakwater_bay_3d.yaml) by moving, turning and resizing its rubble mound, under a
# material budget (volume, m^3), a navigation channel along the bay's west side that must stay
# clear, and the rule that the crest's ends stay in the water.  In 3D the keep-out and in-water
# rules are enforced by penalty (projection in 3D clips bounds and scales to the budget only).
# Variables are the mound's SDF parameters: centre [x, y] (m), crest height (m), half-length
# (m) and plan angle (rad from the y axis).  At d/dx = 4 (~9k particles, ~1900 steps) one
# iteration is one checkpointed forward + reverse rollout per ensemble member: 1,014 s
# measured for one member-iteration on 2 CPU cores (see the README).
scene: breakwater_bay_3d.yaml
structure: breakwater
variables:
  center: {lower: [0.95, 0.45], upper: [1.2, 0.75]}
  crest_height: {lower: 0.08, upper: 0.2}
  half_length: {lower: 0.08, upper: 0.3}
  angle: {lower: -0.6, upper: 0.6}
loss: {kind: protected, material_weight: 0.0, normalise: true}
constraints:
  method: penalty
  penalty_weight: 10.0
  budget: 0.012                 # m^3 (the initial mound has about 0.011)
  keep_out: [{lower: [0.9, 0.2], upper: [1.3, 0.35]}]     # channel along the west side of the mouth
  in_water: true
optimizer: {name: adam, learning_rate: 0.01}
smoothing: {members: 1}
iterations: 6
