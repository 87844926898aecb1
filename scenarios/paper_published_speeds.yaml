# The paper's experiment with the speed scaling that reproduces the published times
# (DESIGN.md 4(a)): with the speeds as printed the temporal mean comes out near 2.3 s, not
# 1.53 s; speed_scale 1.52 (coverage_policies.PUBLISHED_SPEED_SCALE, fitted on ideal runs)
# makes the ratio-1 speed 0.076 m/s and the top speed 0.228 m/s.
#
# Backend: the ideal single integrator (the paper's model), not the testbed. 0.228 m/s is
# above the GRITSbot's 0.2 m/s: on the testbed the barrier's magnitude_limit and the wheel
# limit would cap the fastest robots at 0.2 m/s while the response times still credit them
# with 0.228 m/s, so the numbers would claim a speed the robots never had. The equilibria do
# not depend on a common speed factor (MW cells are invariant to it and the gains are not
# scaled); only the paths do, through the saturation (22). scenarios/paper.yaml is the
# testbed run at speeds the robots have.
name: paper_published_speeds
description: >-
  The paper's experiment with speeds scaled by 1.52 to match the published times, on the
  ideal single-integrator model (the top speed exceeds the testbed's 0.2 m/s).
seed: 0

robots:
  speed_ratios: [2, 3, 1, 1, 2, 2, 3, 2, 2, 3]
  top_speed: 0.15        # m/s of the largest ratio
  speed_scale: 1.52      # PUBLISHED_SPEED_SCALE: v = 0.076, 0.152, 0.228 m/s
  # gains omitted: k_i = r_i / max r, the paper's
  initial:               # the paper does not give its Fig. 1 start; a seeded lattice draw
    spacing: 0.3
    width: 2.7
    height: 1.5

domain: {xmin: -1.6, xmax: 1.6, ymin: -1.0, ymax: 1.0}

density:
  kind: paper            # (23): Gaussians at (0.8, 0.8), (-0.8, -0.8), Sigma = 0.3 I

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
  kind: ideal            # p_i' = u_i, Euler at 0.033 s; no bodies, no barrier (see above)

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
