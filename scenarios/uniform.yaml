# The paper's ten robots on a uniform density: with no density peaks the temporal
# controller's advantage comes from the speeds alone (fast robots get the larger cells).
name: uniform
description: The paper's speed ratios on a uniform density, three controllers on the testbed.
seed: 0

robots:
  speed_ratios: [2, 3, 1, 1, 2, 2, 3, 2, 2, 3]
  top_speed: 0.15

density:
  kind: uniform          # targets are then uniform over the arena

policies:
  names: [lloyd, temporal, power]
  power_weights: scaled

backend:
  kind: pybullet

stop:
  tolerance: 0.005
  max_steps: 20000

targets:
  counts: [1000, 10000, 100000]
  sets_of_100: 3
