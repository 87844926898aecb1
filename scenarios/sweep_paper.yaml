# The paper's comparison (scenarios/paper.yaml) over 50 seeded initial configurations: does
# the temporal controller win on average, by how much, and when not?
#
#   robotarium-sim sweep scenarios/sweep_paper.yaml                 # local cluster, all cores
#   robotarium-sim sweep scenarios/sweep_paper.yaml --scheduler tcp://host:8786
#
# Ideal single-integrator runs by default (about a minute of runs per variant here). For the
# PyBullet testbed (robot bodies, barrier certificate) set `backend.kind: pybullet` below (or
# `kinematic` for its exact-unicycle twin); about 3 minutes per variant at full resolution.
name: sweep_paper
description: >-
  Lloyd, temporal-cost and power-diagram controllers from 50 seeded initial poses; the paper's
  speeds, density (23), grid and targets.
base: paper.yaml            # relative to this file
fixed:
  backend.kind: ideal       # pybullet: the emulated testbed
seeds: 50                   # robots.initial.seed = 0 .. 49; the targets stay the same
seed_field: robots.initial.seed
reference: temporal         # differences and the "not fastest" list are against it
# target_count: 100000      # default: the largest of targets.counts
# A grid over other fields multiplies the runs, e.g.
# vary:
#   robots.speed_scale: [0.8, 1.0]
#   partition.resolution: [[200, 320], [400, 640]]
