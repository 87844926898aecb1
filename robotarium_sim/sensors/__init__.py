"""The robots' sensors computed from the physics: distance sensors, wheel encoders, IMU.

What each sensor measures and how is in the module of its own (:mod:`.distance`,
:mod:`.odometry`, :mod:`.imu`); the reference's constants in :mod:`.parameters`, its noise
in :mod:`.noise`, each release's reporting in :mod:`.models`; :class:`.suite.SensorSuite`
runs them all for a simulator.
"""

from robotarium_sim.sensors.models import SENSOR_MODELS, SensorModel, sensor_model

__all__ = ["SENSOR_MODELS", "SensorModel", "sensor_model"]
