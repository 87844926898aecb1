"""V2.0.0's ``rps.utilities.sensors`` (shared with :mod:`robotarium_sim.utilities.sensors`)."""

from robotarium_sim.utilities.sensors import (
    simulate_distance_sensors,
    simulate_distance_sensors_without_robots,
)

__all__ = ["simulate_distance_sensors", "simulate_distance_sensors_without_robots"]
