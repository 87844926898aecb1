"""The classic API's ``rps.robotarium_abc``: ``RobotariumABC``, the base of ``Robotarium``.

The classic simulator (5f4b290, v1.0.0) splits its simulator into an abstract base holding the
constants and commands and ``Robotarium`` holding the steps; here one class holds both, so the
base a script may name (``isinstance(r, RobotariumABC)``) is that class.
"""

from __future__ import annotations

from robotarium_sim.robotarium import Robotarium as RobotariumABC

__all__ = ["RobotariumABC"]
