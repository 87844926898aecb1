"""Robotarium testbed emulated in PyBullet."""
