"""Extended Kalman filter of a unicycle robot's pose (v1.0.0's ``rps.utilities.uni_ekf``).

The state is the pose ``[x, y, theta]``; the prediction integrates the unicycle model one Euler
step with the velocities measured by the wheel encoders, and a GPS-like measurement of
``(x, y)`` corrects it. Same constructor, attributes and methods as the reference class, which
the v1.0.0 example ``ekf_experiment`` uses.

Model (per step ``dt``, ``c = cos theta``, ``s = sin theta`` at the current estimate):

* state: ``x += v c dt``, ``y += v s dt``, ``theta += w dt`` (then wrapped to ``[-pi, pi)``);
* covariance: ``P <- F P F^T + L M L^T + Q dt`` with the Jacobian
  ``F = [[1, 0, -v s dt], [0, 1, v c dt], [0, 0, 1]]`` and ``L`` mapping the wheel speeds'
  noise ``M`` (right, left) to the pose: ``L = [[r c dt / 2] * 2, [r s dt / 2] * 2,
  [r dt / b, -r dt / b]]``;
* GPS update: ``H = [[1, 0, 0], [0, 1, 0]]``, ``K = P H^T (H P H^T + R)^-1``, state
  ``+= K (z - H state)``, covariance in Joseph form ``(I - K H) P (I - K H)^T + K R K^T``.

Departures from the reference, both fixes of things that cannot have been relied on: the state
is kept as a float ``(3,)`` array even when given as ``(3, 1)`` (the reference's arithmetic
breaks on a column), measurements may be ``(2,)`` or ``(2, 1)``, and ``covariance`` is the
current covariance (an alias of ``P``; the reference left it at the initial matrix).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["UnicycleEKF", "np"]


def _square(name: str, value: Any, size: int) -> np.ndarray:
    try:
        matrix = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise TypeError(f"{name} must be a numeric array; got {type(value).__name__}") from error
    if matrix.shape != (size, size):
        raise ValueError(f"{name} must have shape ({size}, {size}); got {matrix.shape}")
    return matrix


def _vector(name: str, value: Any, size: int) -> np.ndarray:
    try:
        vector = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise TypeError(f"{name} must be a numeric array; got {type(value).__name__}") from error
    if vector.size != size or vector.ndim > 2 or (vector.ndim == 2 and vector.shape[1] != 1):
        raise ValueError(f"{name} must have shape ({size},) or ({size}, 1); got {vector.shape}")
    return vector.reshape(size)


def _length(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a real number; got {type(value).__name__}")
    if not value > 0 or not np.isfinite(value):
        raise ValueError(f"{name} must be positive and finite; got {value!r}")
    return float(value)


class UnicycleEKF:
    """EKF of a unicycle's pose from wheel-encoder velocities and optional GPS fixes.

    Parameters
    ----------
    initial_state : numpy.ndarray, shape (3,) or (3, 1)
        Initial pose estimate ``[x, y, theta]``.
    initial_covariance : numpy.ndarray, shape (3, 3)
        Its covariance.
    b : float
        Wheel base (distance between the wheels), metres.
    r : float
        Wheel radius, metres.
    M : numpy.ndarray, shape (2, 2)
        Covariance of the measured wheel angular velocities, ``[[right, .], [., left]]``,
        (rad/s)^2.
    Q : numpy.ndarray, shape (3, 3)
        Process noise covariance per second (multiplied by ``dt`` each step).
    R_gps : numpy.ndarray, shape (2, 2), optional
        Covariance of a GPS fix ``(x, y)``; needed by :meth:`update_gps`.
    R_imu : numpy.ndarray, shape (3, 3), optional
        Kept for the reference's interface; :meth:`update_imu` is not implemented there either.

    Attributes
    ----------
    state : numpy.ndarray, shape (3,)
        Current pose estimate.
    P : numpy.ndarray, shape (3, 3)
        Current covariance (``covariance`` is the same matrix).
    base_length, wheel_radius : float
    wheel_encoder_noise_covariance_matrix, Q, R_gps, R_imu
        The constructor's matrices.
    """

    def __init__(
        self,
        initial_state: np.ndarray,
        initial_covariance: np.ndarray,
        b: float,
        r: float,
        M: np.ndarray,
        Q: np.ndarray,
        R_gps: np.ndarray | None = None,
        R_imu: np.ndarray | None = None,
    ) -> None:
        self.state = _vector("initial_state", initial_state, 3)
        self.P = _square("initial_covariance", initial_covariance, 3)
        self.base_length = _length("b", b)
        self.wheel_radius = _length("r", r)
        self.wheel_encoder_noise_covariance_matrix = _square("M", M, 2)
        self.Q = _square("Q", Q, 3)
        self.R_gps = None if R_gps is None else _square("R_gps", R_gps, 2)
        self.R_imu = None if R_imu is None else _square("R_imu", R_imu, 3)

    @property
    def covariance(self) -> np.ndarray:
        """The current covariance ``(3, 3)``, the same matrix as ``P``."""
        return self.P

    @covariance.setter
    def covariance(self, value: np.ndarray) -> None:
        self.P = _square("covariance", value, 3)

    # ------------------------------------------------------------------ prediction

    def predict(self, v: float, w: float, dt: float) -> None:
        """Propagate the estimate over ``dt`` seconds with measured ``v`` (m/s), ``w`` (rad/s)."""
        v, w, dt = float(v), float(w), float(dt)
        F = self.form_F(v, dt)
        W = self.form_wheel_encoder_process_noise_matrix(dt)
        # Both Jacobians at the pose before the step, so compute the motion before moving.
        motion = self.form_G(dt) @ np.array([v, w])
        self.P = F @ self.P @ F.T + W + self.form_Q(dt)
        self.state = self.state + motion
        self.state[2] = (self.state[2] + np.pi) % (2 * np.pi) - np.pi

    def form_fx(self, v: float, w: float, dt: float) -> np.ndarray:
        """The step's pose increment ``[v c dt; v s dt; w dt]``, shape ``(3, 1)``."""
        theta = self.state[2]
        return np.array([[dt * v * np.cos(theta)], [dt * v * np.sin(theta)], [dt * w]])

    def form_F(self, v: float, dt: float) -> np.ndarray:
        """Jacobian ``(3, 3)`` of the step with respect to the pose."""
        theta = self.state[2]
        return np.array(
            [[1.0, 0.0, -v * dt * np.sin(theta)], [0.0, 1.0, v * dt * np.cos(theta)], [0, 0, 1]]
        )

    def form_G(self, dt: float) -> np.ndarray:
        """Input matrix ``(3, 2)``: the step is ``G [v, w]``."""
        theta = self.state[2]
        return np.array([[np.cos(theta) * dt, 0.0], [np.sin(theta) * dt, 0.0], [0.0, dt]])

    def form_Q(self, dt: float) -> np.ndarray:
        """Process noise of one step, ``Q dt``, shape ``(3, 3)``."""
        return self.Q * dt

    def form_wheel_encoder_process_noise_matrix(self, dt: float) -> np.ndarray:
        """Pose noise ``(3, 3)`` of one step caused by the encoder noise: ``L M L^T``."""
        theta = self.state[2]
        half = self.wheel_radius / 2 * dt
        turn = self.wheel_radius / self.base_length * dt
        # Columns: right wheel, left wheel (the order of M).
        L = np.array(
            [
                [half * np.cos(theta), half * np.cos(theta)],
                [half * np.sin(theta), half * np.sin(theta)],
                [turn, -turn],
            ]
        )
        return L @ self.wheel_encoder_noise_covariance_matrix @ L.T

    # ------------------------------------------------------------------ measurements

    def update_gps(self, gps_measurement: np.ndarray) -> None:
        """Correct the estimate with a position fix ``(x, y)`` taken at the robot's centre.

        Raises
        ------
        ValueError
            If the filter was built without ``R_gps`` or the measurement has the wrong shape.
        """
        if self.R_gps is None:
            raise ValueError("R_gps is not set: the GPS measurement noise covariance is needed")
        z = _vector("gps_measurement", gps_measurement, 2)
        H = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        innovation_covariance = H @ self.P @ H.T + self.R_gps
        # K = P H^T S^-1 through a solve: K S = P H^T  <=>  S^T K^T = (P H^T)^T.
        K = np.linalg.solve(innovation_covariance.T, (self.P @ H.T).T).T
        keep = np.eye(3) - K @ H
        self.P = keep @ self.P @ keep.T + K @ self.R_gps @ K.T
        self.state = self.state + K @ (z - H @ self.state)

    def update_imu(self, imu_measurement: np.ndarray) -> None:
        """Not implemented, as in the reference.

        Raises
        ------
        ValueError
            If the filter was built without ``R_imu``.
        NotImplementedError
            Otherwise.
        """
        if self.R_imu is None:
            raise ValueError("R_imu is not set: the IMU measurement noise covariance is needed")
        raise NotImplementedError("the IMU update is not implemented (nor in the reference)")
