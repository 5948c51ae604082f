# 3D breakwater design study on the bundled bay: a rubble mound moved, turned and resized.
# Minimise the impulse the tsunami deals to the head of the bay (impulse.protected of
# breakwater_bay_3d) by moving, turning and resizing its rubble mound, under a
# material budget (volume, m^3), a navigation channel along the bay's west side that must stay
# clear, and the rule that the crest's ends stay in the water.  In 3D the keep-out and in-water
# rules are enforced by penalty (projection in 3D clips bounds and scales to the budget only).
# Variables are the mound's SDF parameters: centre [x, y] (m), crest height (m), half-length
# (m) and plan angle (rad from the y axis).  The gradient is the finite-difference remedy
# (central differences of the smoothed loss, step 10 % of each bound range; docs/design-gradients.md): over
# ~1900 steps in 3D the reverse-mode gradient has exploded (|g| 4.5e8).  Its 11 rollouts
# (centre, +-step along 5 components) run one after another (batch: 1), one compiled
# rollout reused: ~25 min per iteration on 2 busy CPU cores (2026-12-17), where one vmapped
# batch of 11 had not finished after 28.5 min on an idle machine.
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
smoothing: {members: 1, gradient: finite_difference, step: 0.1, batch: 1}
iterations: 6
