# The paper's experiment (Section IV): ten GRITSbots with speed ratios r, the three coverage
# controllers from the same seeded start on the PyBullet testbed under the single-integrator
# barrier certificate with the arena boundary, scored on targets drawn from density (23).
# Speeds as printed: v_i = 0.15 r_i / max r = 0.05, 0.10, 0.15 m/s. Sigma = 0.3 I of (23) read
# as a standard deviation of 0.3 m (Sigma = 0.09 I): of the readings tried over 50 starts on
# the testbed, the one whose times match Table II (README, "The paper reproduction");
# paper_printed_sigma.yaml reads it as printed, a covariance.
name: paper
description: >-
  Kim et al., coverage control with different maximum speeds: Lloyd, temporal-cost and
  power-diagram controllers, 10 robots, density (23), Tables I and II.
seed: 0

robots:
  speed_ratios: [2, 3, 1, 1, 2, 2, 3, 2, 2, 3]
  top_speed: 0.15        # m/s of the largest ratio
  speed_scale: 1.0       # the speeds as printed (DESIGN.md 4(a))
  # gains omitted: k_i = r_i / max r, the paper's
  initial:               # the paper does not give its Fig. 1 start; a seeded lattice draw
    spacing: 0.3
    width: 2.7
    height: 1.5

domain: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}

density:
  kind: paper            # (23): Gaussians at (0.8, 0.8), (-0.8, -0.8), Sigma = 0.3 I
  sigma_reading: standard_deviation

partition:
  method: grid
  resolution: [400, 640] # rows x cols, the paper's pixel grid

policies:
  names: [lloyd, temporal, power]
  saturate: true         # no robot of any controller exceeds its own v_i, (22)
  # The printed w_i = v_i (metres) makes the power diagram almost Lloyd's (DESIGN.md 4(b));
  # the published power times sit between Lloyd's and temporal's, which the scaled mapping
  # w_i = 0.4 m * v_i / max v reproduces.
  power_weights: scaled

backend:
  kind: pybullet
  policy_point: centre

barrier:
  kind: si_with_boundary
  gain: 100
  safety_radius: 0.17
  magnitude_limit: 0.2
  projection_distance: 0.05

stop:
  tolerance: 0.005       # m, every robot this close to its own cell's centroid
  max_steps: 20000

targets:
  counts: [1000, 10000, 100000]
  sets_of_100: 3

outputs:
  figures: true
  video: false
  trajectories: true
