# Evidence for the paper's Table II (issue: the power weights): the power-diagram controller
# alone, with w_i = v_i (metres as printed), Sigma read as a standard deviation, on the
# PyBullet testbed, from the 50 seeded starts of paper_std_pybullet.yaml (w_max 0.4 m), whose
# runs lend the Lloyd and temporal times (they do not read the power weights).
#
#   robotarium-sim sweep scenarios/evidence/power_speed_pybullet.yaml --workers 2
#   robotarium-sim evidence sweeps/power_speed_pybullet --lend-from sweeps/paper_std_pybullet
name: power_speed_pybullet
description: >-
  power weights w_i = v_i (metres as printed), power controller only, Sigma a standard deviation, PyBullet,
  50 starts.
base: ../paper.yaml
fixed:
  backend.kind: pybullet
  density.sigma_reading: standard_deviation
  targets.density: null
  policies.names: [power]
  policies.power_weights: speed

seeds: 50
seed_field: robots.initial.seed
reference: temporal
