# Fifty robots, speed ratios 1:2:3 repeated, on a three-peak Gaussian mixture: the classic
# simulator's largest team, barrier certificates and all.
name: fifty_robots
description: 50 robots (ratios 1, 2, 3 cycled) on a three-component Gaussian mixture.
seed: 0

robots:
  count: 50
  speed_ratios: [1, 2, 3]  # repeated cyclically to 50 robots
  top_speed: 0.15
  initial:                 # a 10 x 6 lattice of pitch 0.3 m holds the 50 starts
    spacing: 0.3
    width: 2.7
    height: 1.5

density:
  kind: gaussian_mixture
  weights: [0.4, 0.35, 0.25]
  means: [[0.8, 0.5], [-0.9, -0.4], [0.0, -0.6]]
  covariances:
    - [[0.15, 0.0], [0.0, 0.1]]
    - [[0.2, 0.05], [0.05, 0.15]]
    - [[0.1, 0.0], [0.0, 0.1]]

partition:
  method: grid
  resolution: [200, 320]   # coarser than the paper's: 50 cells, each still ~1,300 pixels

policies:
  names: [lloyd, temporal, power]
  power_weights: scaled

backend:
  kind: pybullet

# At 50 robots the cells are small and the barrier's 0.17 m keeps some neighbours off their
# centroids: with 1 cm the temporal run stalled for 6,000 steps with five robots 1.4-1.9 cm
# away (measured), so the stop tolerance here is 2.5 cm (reached in 540-660 steps).
stop:
  tolerance: 0.025
  max_steps: 6000

targets:
  counts: [1000, 10000, 100000]
  sets_of_100: 3
