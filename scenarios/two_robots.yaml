# Fig. 3 of the paper: two robots whose maximum speeds are in the ratio 3:1. The MW bisector
# is an Apollonius circle around the slower robot (Lemma 1); the slower robot owns its inside
# (Lemma 2). The three controllers then cover density (23) from the same start.
name: two_robots
description: Two robots with speed ratio 3:1 (Fig. 3), all three controllers on the testbed.
seed: 0

robots:
  speed_ratios: [3, 1]
  top_speed: 0.15        # v = 0.15 and 0.05 m/s
  initial:
    poses:               # [x, y, theta]: the fast robot left, the slow one right
      - [-0.6, 0.0, 0.0]
      - [0.6, 0.0, 3.141592653589793]

density:
  kind: paper

policies:
  names: [lloyd, temporal, power]
  power_weights: scaled

backend:
  kind: pybullet

stop:
  tolerance: 0.005
  max_steps: 20000

targets:
  counts: [1000, 10000]
  sets_of_100: 3
