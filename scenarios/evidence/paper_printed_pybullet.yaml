# Evidence for the paper's Table II (issue: the density reading, many starts): the paper's
# setting as printed (density (23) with Sigma = 0.3 I a covariance) on the PyBullet testbed,
# from 50 seeded initial configurations.
#
#   robotarium-sim sweep scenarios/evidence/paper_printed_pybullet.yaml --workers 2
name: paper_printed_pybullet
description: >-
  scenarios/paper.yaml, Sigma read as a covariance (as printed), PyBullet, 50 starts.
base: ../paper.yaml
fixed:
  backend.kind: pybullet
  density.sigma_reading: covariance
  targets.density: null
seeds: 50
seed_field: robots.initial.seed
reference: temporal
