# Evidence for the paper's Table II (issue: the power weights): the power-diagram controller
# with w_i = 0.2 m v_i / max v against the temporal controller, Sigma read as a standard deviation, on the
# PyBullet testbed, from 20 seeded initial configurations (w_max 0.4 m is
# paper_std_pybullet.yaml, 50 starts).
#
#   robotarium-sim sweep scenarios/evidence/power_wmax02_pybullet.yaml --workers 2
name: power_wmax02_pybullet
description: >-
  power weights w_i = 0.2 m v_i / max v, temporal and power controllers, Sigma a standard deviation, PyBullet,
  20 starts.
base: ../paper.yaml
fixed:
  backend.kind: pybullet
  density.sigma_reading: standard_deviation
  targets.density: null
  policies.names: [temporal, power]
  policies.power_weights: scaled
  policies.power_weight_max: 0.2
seeds: 20
seed_field: robots.initial.seed
reference: temporal
