# The paper's experiment as scenarios/paper.yaml, with Sigma = 0.3 I of density (23) read as
# printed: a covariance (standard deviation 0.548 m). At the printed speeds its times are
# about 1.5 times the published ones (README, "The paper reproduction": the evidence over 50
# starts); paper.yaml reads Sigma as a standard deviation instead.
name: paper_printed_sigma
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
  sigma_reading: covariance   # as printed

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
