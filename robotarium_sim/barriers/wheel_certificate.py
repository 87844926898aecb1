"""The differential-drive barrier certificate: the wheel-speed QP of
:mod:`robotarium_sim.barriers.wheel_qp` as a callable object (the braking, accounting and warm
start of :class:`~robotarium_sim.barriers.certificate.BarrierCertificate`)."""

from __future__ import annotations

import math

import numpy as np

from robotarium_sim.barriers.arrays import checked_array
from robotarium_sim.barriers.certificate import (
    BarrierCertificate,
    checked_boundary,
    checked_count,
    checked_gain,
    checked_obstacles,
)
from robotarium_sim.barriers.qp import start_violation
from robotarium_sim.barriers.wheel_qp import (
    build_unicycle_wheel_qp,
    wheel_matrix,
    wheel_pair_cutoff,
)
from robotarium_sim.utilities.transformations import project_ahead


class WheelSpaceUnicycleBarrierCertificate(BarrierCertificate):
    """``f(dxu (2, N), poses (3, N), obstacles (2, M)) -> dxu_safe (2, N)`` on wheel speeds.

    Solves the differential-drive QP of :mod:`robotarium_sim.barriers.wheel_qp`.
    ``safety_radius`` is the radius between the points ``projection_distance`` ahead (and
    from those points to each obstacle point).

    Parameters
    ----------
    magnitude_limit : float, optional
        Bound on ``|v|`` (``None``: only the wheel limit, as classic rps).
    boundary_points : array_like, shape (4,), optional
        Walls when given.
    max_num_robots, max_num_obstacle_points : int, optional
        More robots or obstacle points raise ``ValueError`` (the classic reference
        preallocates its matrices for these numbers and fails beyond them).
    obstacles_required : bool
        The call must pass ``obstacles`` (``barrier_certificates2.create_robust_barriers``).
    """

    def __init__(
        self,
        *,
        barrier_gain: float,
        safety_radius: float,
        projection_distance: float,
        magnitude_limit: float | None,
        boundary_points: object | None,
        wheel_radius: float,
        base_length: float,
        wheel_velocity_limit: float,
        disturbance: float,
        name: str = "create_unicycle_differential_drive_barrier_certificate_with_boundary",
        max_num_robots: int | None = None,
        max_num_obstacle_points: int | None = None,
        obstacles_required: bool = False,
    ) -> None:
        super().__init__(name)
        self.barrier_gain = checked_gain("barrier_gain", barrier_gain)
        self.safety_radius = checked_gain("safety_radius", safety_radius)
        self.projection_distance = checked_gain("projection_distance", projection_distance)
        self.magnitude_limit = (
            None if magnitude_limit is None else checked_gain("magnitude_limit", magnitude_limit)
        )
        self.boundary = None if boundary_points is None else checked_boundary(boundary_points)
        self.wheel_radius = checked_gain("wheel_radius", wheel_radius)
        self.base_length = checked_gain("base_length", base_length)
        self.wheel_velocity_limit = checked_gain("wheel_velocity_limit", wheel_velocity_limit)
        if not (math.isfinite(float(disturbance)) and float(disturbance) >= 0.0):
            raise ValueError(f"disturbance must be finite and non-negative; got {disturbance!r}")
        self.disturbance = float(disturbance)
        self.max_num_robots = (
            None if max_num_robots is None else checked_count("max_num_robots", max_num_robots)
        )
        self.max_num_obstacle_points = (
            None
            if max_num_obstacle_points is None
            else checked_count("max_num_obstacle_points", max_num_obstacle_points)
        )
        self.obstacles_required = bool(obstacles_required)
        self._wheels = wheel_matrix(self.wheel_radius, self.base_length)
        self.pair_cutoff = wheel_pair_cutoff(
            barrier_gain=self.barrier_gain,
            safety_radius=self.safety_radius,
            projection_distance=self.projection_distance,
            wheel_radius=self.wheel_radius,
            base_length=self.base_length,
            wheel_velocity_limit=self.wheel_velocity_limit,
            disturbance=self.disturbance,
        )

    def __call__(self, dxu: np.ndarray, x: np.ndarray, obstacles: object = None) -> np.ndarray:
        if obstacles is None and self.obstacles_required:
            raise TypeError(
                f"the certificate of {self.name} needs obstacles (2, M); pass np.empty(0) for none"
            )
        dxu = checked_array("dxu", dxu, 2)
        x = checked_array("x", x, 3, dxu.shape[1])
        fixed = checked_obstacles(obstacles)
        self._start()
        n = x.shape[1]
        if self.max_num_robots is not None and n > self.max_num_robots:
            raise ValueError(f"x has {n} robots; more than max_num_robots={self.max_num_robots}")
        if self.max_num_obstacle_points is not None and fixed.shape[1] > (
            self.max_num_obstacle_points
        ):
            raise ValueError(
                f"obstacles has {fixed.shape[1]} points; more than "
                f"max_num_obstacle_points={self.max_num_obstacle_points}"
            )
        if n == 0:
            return np.zeros((2, 0))
        points = project_ahead(x, self.projection_distance)
        if self.brake_on_unsafe_start:
            violation = start_violation(points, self.safety_radius, self.boundary)
            if violation is not None:
                return self._brake(n, f"unsafe start: {violation}", 3, "unsafe start")
        problem = build_unicycle_wheel_qp(
            dxu,
            x,
            barrier_gain=self.barrier_gain,
            safety_radius=self.safety_radius,
            projection_distance=self.projection_distance,
            boundary=self.boundary,
            wheel_radius=self.wheel_radius,
            base_length=self.base_length,
            wheel_velocity_limit=self.wheel_velocity_limit,
            disturbance=self.disturbance,
            magnitude_limit=self.magnitude_limit,
            prune=not self.solves_like_reference,
            cutoff=self.pair_cutoff,
            obstacles=fixed,
        )
        result = self._solve(problem)
        if not result.ok or result.x is None:
            return self._brake(
                n,
                f"QP failed (status {result.status!r}, residual {result.residual:.2e})",
                stacklevel=3,
            )
        return self._wheels @ result.x.reshape((2, n), order="F")
