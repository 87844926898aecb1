# The paper's experiment (scenarios/paper.yaml) with its response measured instead of
# predicted (issue 6): after each controller's formation has converged on the PyBullet
# testbed, the same 200 single events, then the same Poisson stream of 100 events, are served
# by the robots themselves: the owner of the event's cell (in that controller's own partition)
# turns, drives at its v_i through the body-safe unicycle certificate, dwells and returns; a
# busy owner hands the event to the next-best free robot. Takes several minutes (see the README).
name: paper_response
description: >-
  Kim et al., coverage control with different maximum speeds: Lloyd, temporal-cost and
  power-diagram controllers, 10 robots, density (23), Tables I and II, and the response to
  200 single events and a Poisson stream measured on the testbed.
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
  sigma_reading: standard_deviation   # as paper.yaml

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

response:
  modes: [single, stream]
  events: 200            # one at a time: each released when every robot is home again
  stream_events: 100
  rate: 0.3              # events/s: with about 8 s of service each (turn, drive, 1 s dwell,
                         #   drive home) an owner is busy for about a fifth of its events
                         #   (hand-overs); at 0.5/s some robots deadlock on the way home
                         #   behind a robot holding its station (see the README)
  rule: owner            # the paper's: the owner of the event's cell responds
  capture_radius: 0.05   # m
  dwell: 1.0             # s
  wall_margin: 0.1       # m: the certificate keeps robot centres 0.06-0.09 m off the walls
  backend: pybullet
  certificate: body_safe # bodies and wheel limits in one QP (rps' unicycle_with_boundary:
                         #   fewer captures, slower; README)
  # seed: null -> numpy.random.default_rng([seed, 2]).spawn(2)
