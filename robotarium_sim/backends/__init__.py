"""Physics backends: :func:`create_backend` builds one by name.

``"pybullet"`` is the rigid-body model of the testbed, ``"kinematic"`` its exact-unicycle
twin, ``"euler"`` the reference simulators' own model (the kinematic backend stepped as rps
steps: forward Euler), for comparing a script with the reference step by step. PyBullet is
imported only when its backend is asked for.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robotarium_sim.backends.base import Backend
from robotarium_sim.backends.kinematic import KinematicBackend

#: Names accepted by :func:`create_backend`.
BACKENDS: tuple[str, ...] = ("pybullet", "kinematic", "euler")

__all__ = ["BACKENDS", "Backend", "KinematicBackend", "create_backend"]


def create_backend(name: str, initial_poses: np.ndarray, **options: Any) -> Backend:
    """Build the backend called ``name`` with robots at ``initial_poses``.

    Parameters
    ----------
    name : str
        One of :data:`BACKENDS`.
    initial_poses : numpy.ndarray, shape (3, N)
        Rows ``[x; y; theta]``.
    **options
        Keyword arguments of the backend's constructor (``time_step``; for PyBullet also
        ``substeps``, ``solver_iterations``, ``motor_torque``, ``gui``).

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`BACKENDS`, or the backend rejects its arguments.
    """
    if name == "kinematic":
        return KinematicBackend(initial_poses, **options)
    if name == "euler":
        return KinematicBackend(initial_poses, integration="euler", **options)
    if name == "pybullet":
        from robotarium_sim.backends.pybullet_backend import PyBulletBackend

        return PyBulletBackend(initial_poses, **options)
    raise ValueError(f"backend name {name!r} is not known; valid names: {', '.join(BACKENDS)}")
