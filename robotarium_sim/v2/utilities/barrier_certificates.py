"""V2.0.0's ``rps.utilities.barrier_certificates``: the V2 names, signatures and defaults.

Each ``create_*`` function returns a certificate object, called as the reference's closure is
(``f(dxi, x)``, ``f(dxu, x)``, ``f(dxu, x, obstacles=None)``), with ``failures`` (calls that
braked), ``safety_radius`` (the radius between the certified points), ``last_problem`` (the
``qpsolvers.Problem`` of the latest call), ``last_residual`` and ``last_status``.
``_solve_qp(N, vhat, A, b)`` is the reference's QP helper, which its examples import.

What they certify (V2.0.0, commit b23069e), and how we differ
-------------------------------------------------------------
:func:`create_si_barrier_certificate` (``safety_radius=0.15, barrier_gain=100,
magnitude_limit=0.2``)
    Pairs ``-2 (x_i - x_j)^T (u_i - u_j) <= gamma (||x_i - x_j||^2 - r^2)^3`` and, per robot,
    the reference's speed octagon: faces every 45 degrees at ``m cos(pi / 8)`` (the regular
    octagon inscribed in the circle of radius ``m``), except the +x face at ``m`` (so ``u_x``
    may reach ``m`` while ``-u_x`` stops at ``0.924 m``: the reference's numbers, kept). The
    nominal input is not scaled first. ``x`` may be ``(2, N)`` points or ``(3, N)`` poses
    (only the first two rows are used). With fewer than 2 robots the nominal input is returned
    unchanged.
:func:`create_si_barrier_certificate_with_boundary` (``..., boundary_points=None``)
    The same plus walls ``+-u <= 0.4 gamma (distance to the wall - r / 2)^3``; all eight
    octagon faces at ``m cos(pi / 8)``. ``boundary_points=None`` means
    ``[-1.7, 1.7, -1.1, 1.1]``, the reference's default (wider than the arena).
:func:`create_uni_barrier_certificate` (``barrier_gain=100, safety_radius=0.15,
projection_distance=0.05, velocity_magnitude_limit=0.2``)
    The points ``projection_distance`` ahead are certified by the single-integrator
    certificate above with radius ``safety_radius + 2 projection_distance``, speed limit
    ``velocity_magnitude_limit``; the answer is mapped back with ``w = (point velocity
    sideways) / projection_distance``, not clipped (V2's mapping has no clip). ``x`` must be
    ``(3, N)``; fewer than 2 robots: the nominal input back.
:func:`create_uni_barrier_certificate_with_boundary` (``safety_radius=0.12,
barrier_gain=150, projection_distance=0.03, velocity_magnitude_limit=0.2,
boundary_points=None``)
    The same through the single-integrator certificate with boundary (radius 0.18 m at the
    defaults; ``boundary_points=None`` means the arena ``[-1.6, 1.6, -1.0, 1.0]``). The call
    takes ``obstacles=None`` or ``(2, M)`` points, appended as single integrators with zero
    nominal velocity: the QP gives the obstacle points velocities too, so they "give way"
    and a robot driven at one comes much closer than the radius (the reference's behaviour,
    kept by default; keyword-only ``static_obstacles=True`` keeps every robot the radius from
    fixed obstacle points instead).
``_solve_qp(N, vhat, A, b)``
    ``min ||v - vhat||^2`` subject to ``A v <= b``; ``(2, N)`` or ``None`` when the QP fails.

When the QP fails every certificate returns zero velocities and warns
``"<name>: QP failed. Commanding zero velocities."``, as the reference does; in addition the
failure is counted on the certificate (``failures``) and in the testbed's report.

How they solve: as the reference, by default. cvxopt stopped at V2's ``reltol = feastol =
1e-2`` and 50 iterations on the complete QP; a status other than 'optimal' fails (braking, as
above) (:mod:`robotarium_sim.barriers.reference_solve`; options passed per call, never set
globally as the reference does at import). The stop lies inside the safe set, short of the
constraints: robots brake earlier and keep farther apart than at the optimum, which decides
collision verdicts (the formation_control example). Opt-in, keyword-only ``solver="osqp"``:
the QP sparse and pruned (pairs and walls that cannot bind are left out; the answer is
unchanged), solved with OSQP to a verified residual of 1e-6 and a duality gap of 1e-6, so it
fails only when the QP is infeasible, and each certificate starts from its previous answer
(deterministically; ``reset()`` forgets it). ``_solve_qp`` takes the same keyword.

Deliberate differences: the warning's category is
:class:`~robotarium_sim.barriers.failures.BarrierFailureWarning` (a ``UserWarning``, as the
reference's, and a ``RuntimeWarning``); arguments are validated (``ValueError`` naming the
argument, ``TypeError`` for an ``obstacles`` argument where none is taken); a nominal input
returned unchanged is a float copy; ``_solve_qp`` raises ``ValueError`` on misshaped arguments
(the reference returns ``None``).
"""

from __future__ import annotations

import math

import numpy as np

from robotarium_sim.barriers.certificate import (
    ProjectedUnicycleBarrierCertificate,
    SingleIntegratorBarrierCertificate,
    checked_gain,
)
from robotarium_sim.barriers.min_change import solve_min_change_qp
from robotarium_sim.barriers.qp import v2_octagon
from robotarium_sim.barriers.reference_solve import checked_qp_solver
from robotarium_sim.constants import ARENA

__all__ = [
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
    "np",
]

#: Default walls of V2's single-integrator certificate with boundary (wider than the arena).
V2_SI_BOUNDARY = (-1.7, 1.7, -1.1, 1.1)

#: Default walls of V2's unicycle certificate with boundary: the arena.
V2_UNI_BOUNDARY = ARENA

#: V2 rps's QP helper, with its call form and return value (its examples import it).
_solve_qp = solve_min_change_qp


def _v2_si(
    name: str,
    safety_radius: float,
    barrier_gain: float,
    magnitude_limit: float,
    boundary_points: object | None,
    state_rows: tuple[int, ...],
    solver: str,
) -> SingleIntegratorBarrierCertificate:
    magnitude_limit = checked_gain("magnitude_limit", magnitude_limit)
    certificate = SingleIntegratorBarrierCertificate(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        magnitude_limit=magnitude_limit,
        boundary_points=boundary_points,
        name=name,
        scale_nominal=False,
        box=False,
        octagon=v2_octagon(magnitude_limit, full_plus_x=boundary_points is None),
        state_rows=state_rows,
        unchanged_below=2,
    )
    certificate.solver = checked_qp_solver(solver)  # V2 takes only an 'optimal' answer
    return certificate


def create_si_barrier_certificate(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = 0.2,
    *,
    solver: str = "cvxopt",
) -> SingleIntegratorBarrierCertificate:
    """Certificate ``f(dxi (2, N), x (2 or 3, N)) -> dxi_safe (2, N)`` keeping points
    ``safety_radius`` apart, each velocity inside V2's speed octagon (module docstring).

    ``solver`` (keyword-only): ``"cvxopt"`` (default), the reference's solve; opt-in
    ``"osqp"``, the verified optimum (module docstring).
    """
    return _v2_si(
        "create_si_barrier_certificate",
        safety_radius,
        barrier_gain,
        magnitude_limit,
        None,
        (2, 3),
        solver,
    )


def create_si_barrier_certificate_with_boundary(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = 0.2,
    boundary_points: object | None = None,
    *,
    solver: str = "cvxopt",
) -> SingleIntegratorBarrierCertificate:
    """As :func:`create_si_barrier_certificate`, plus walls ``boundary_points = [xmin, xmax,
    ymin, ymax]`` (``None``: ``[-1.7, 1.7, -1.1, 1.1]``) the points stay ``r / 2`` inside."""
    return _v2_si(
        "create_si_barrier_certificate_with_boundary",
        safety_radius,
        barrier_gain,
        magnitude_limit,
        V2_SI_BOUNDARY if boundary_points is None else boundary_points,
        (2, 3),
        solver,
    )


def create_uni_barrier_certificate(
    barrier_gain: float = 100.0,
    safety_radius: float = 0.15,
    projection_distance: float = 0.05,
    velocity_magnitude_limit: float = 0.2,
    *,
    solver: str = "cvxopt",
) -> ProjectedUnicycleBarrierCertificate:
    """Certificate ``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)``.

    Certifies the points ``projection_distance`` ahead with radius
    ``safety_radius + 2 projection_distance`` and speed limit ``velocity_magnitude_limit``
    (module docstring).
    """
    projection_distance = checked_gain("projection_distance", projection_distance)
    inner = _v2_si(
        "create_uni_barrier_certificate",
        checked_gain("safety_radius", safety_radius) + 2.0 * projection_distance,
        barrier_gain,
        velocity_magnitude_limit,
        None,
        (2,),
        solver,
    )
    return ProjectedUnicycleBarrierCertificate(
        inner,
        projection_distance=projection_distance,
        angular_velocity_limit=math.inf,
        unchanged_below=2,
    )


def create_uni_barrier_certificate_with_boundary(
    safety_radius: float = 0.12,
    barrier_gain: float = 150.0,
    projection_distance: float = 0.03,
    velocity_magnitude_limit: float = 0.2,
    boundary_points: object | None = None,
    *,
    static_obstacles: bool = False,
    solver: str = "cvxopt",
) -> ProjectedUnicycleBarrierCertificate:
    """Certificate ``f(dxu (2, N), poses (3, N), obstacles=None) -> dxu_safe (2, N)``.

    As :func:`create_uni_barrier_certificate` with walls (``None``: the arena) and optional
    obstacle points ``(2, M)`` at call time (module docstring).

    Parameters
    ----------
    static_obstacles : bool, keyword-only
        Opt-in: treat obstacles as fixed points each robot's projected point keeps
        ``safety_radius + 2 projection_distance`` from. Default ``False``: the reference's
        handling (obstacles are extra single integrators the QP may move, so a robot can
        come much closer to them than the radius).
    """
    projection_distance = checked_gain("projection_distance", projection_distance)
    inner = _v2_si(
        "create_uni_barrier_certificate_with_boundary",
        checked_gain("safety_radius", safety_radius) + 2.0 * projection_distance,
        barrier_gain,
        velocity_magnitude_limit,
        V2_UNI_BOUNDARY if boundary_points is None else boundary_points,
        (2,),
        solver,
    )
    return ProjectedUnicycleBarrierCertificate(
        inner,
        projection_distance=projection_distance,
        angular_velocity_limit=math.inf,
        unchanged_below=2,
        accepts_obstacles=True,
        static_obstacles=static_obstacles,
    )
