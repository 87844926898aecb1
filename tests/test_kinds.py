"""One partition-kind vocabulary and one check of positions and weights: the grid and the exact
geometry refuse the same bad input with the same message."""

from __future__ import annotations

import re
from typing import get_args

import numpy as np
import pytest

from coverage_policies import POLICIES, Domain, cell_moments, paper_density
from coverage_policies.exact import build_cells, exact_cell_moments
from coverage_policies.kinds import (
    CELL_KINDS,
    KINDS,
    CellKind,
    PartitionKind,
    check_positions,
    check_weights,
)
from coverage_policies.partitions import GridPartitioner, score_coefficients

PAPER = paper_density()
P = np.array([[-1.0, 0.0], [0.0, 0.5], [1.0, -0.5]])
V = np.array([0.05, 0.1, 0.15])
DOMAIN = Domain()


def _message(call) -> str:
    with pytest.raises(ValueError) as caught:
        call()
    return str(caught.value)


@pytest.fixture(scope="module")
def grid() -> GridPartitioner:
    return GridPartitioner(DOMAIN, PAPER, (40, 64))


BAD = [
    pytest.param(np.zeros((3, 3)), "voronoi", None, id="positions shape"),
    pytest.param(np.zeros((0, 2)), "voronoi", None, id="no robots"),
    pytest.param(np.r_[P[:2], [[np.nan, 0.0]]], "voronoi", None, id="positions not finite"),
    pytest.param(P, "mw", None, id="speeds missing"),
    pytest.param(P, "power", None, id="power weights missing"),
    pytest.param(P, "mw", V[:2], id="weights shape"),
    pytest.param(P, "mw", 0.1, id="a scalar is not broadcast"),
    pytest.param(P, "power", np.r_[V[:2], np.inf], id="weights not finite"),
    pytest.param(P, "mw", np.r_[V[:2], 0.0], id="speeds not positive"),
]


@pytest.mark.parametrize(("positions", "kind", "weights"), BAD)
def test_grid_and_exact_give_the_same_error(grid, positions, kind, weights) -> None:
    grid_says = _message(lambda: grid.partition(positions, kind, weights))
    assert _message(lambda: build_cells(positions, kind, weights, DOMAIN)) == grid_says
    assert _message(lambda: exact_cell_moments(positions, PAPER, kind, weights)) == grid_says
    for method in ("grid", "exact"):
        said = _message(
            lambda m=method: cell_moments(positions, PAPER, kind=kind, weights=weights, method=m)
        )
        assert said == grid_says, method


def test_robots_outside_the_domain_partition_alike_and_cell_moments_refuses_them(grid) -> None:
    # The partitions take robots anywhere: robot 1 is robot 0's mirror image across the top
    # edge (an empty cell), robot 2 is beyond the right edge (a strip along it).
    p = np.array([[0.0, 0.5], [0.0, 1.5], [1.7, -0.3], [-0.5, -0.2]])
    v = np.array([0.1, 0.05, 0.15, 0.1])
    mass_grid = GridPartitioner(DOMAIN, PAPER, (400, 640)).partition(p, "mw", v).mass
    mass_exact, _ = exact_cell_moments(p, PAPER, "mw", v)
    assert mass_grid[1] == mass_exact[1] == 0.0 and mass_exact[2] > 0.1
    np.testing.assert_allclose(mass_grid, mass_exact, rtol=2e-3)
    # cell_moments promises robots inside the domain, for both methods.
    expected = (
        "positions[1] = [0.0, 1.5] lies outside the domain (-1.6, 1.6, -1.0, 1.0) (2 of 4 outside)"
    )
    for method in ("grid", "exact"):
        said = _message(lambda m=method: cell_moments(p, PAPER, kind="mw", weights=v, method=m))
        assert said == expected


def test_an_unknown_kind_is_refused_with_the_kinds_each_path_takes(grid) -> None:
    every = f"kind must be one of {KINDS}, got 'delaunay'"
    with_cells = f"kind must be one of {CELL_KINDS}, got 'delaunay'"
    assert _message(lambda: grid.partition(P, "delaunay")) == every
    assert _message(lambda: build_cells(P, "delaunay")) == with_cells
    for method in ("grid", "exact"):
        assert _message(lambda m=method: cell_moments(P, PAPER, kind="delaunay", method=m)) == (
            with_cells
        )
    # "general" is the grid's form of (9) only.
    assert _message(lambda: build_cells(P, "general", V)) == (
        f"kind must be one of {CELL_KINDS}, got 'general'"
    )


def test_the_messages_name_the_argument_and_the_fault() -> None:
    assert _message(lambda: check_positions(np.zeros((3, 3)))) == (
        "positions must have shape (N, 2) with N >= 1, got shape (3, 3)"
    )
    assert _message(lambda: check_positions([[1.7, 0.0]], DOMAIN, name="p_slow")) == (
        "p_slow[0] = [1.7, 0.0] lies outside the domain (-1.6, 1.6, -1.0, 1.0) (1 of 1 outside)"
    )
    assert _message(lambda: check_weights("mw", None, 3)) == (
        "weights are required for kind 'mw' (the speeds, shape (3,))"
    )
    assert _message(lambda: check_weights("mw", 0.1, 3)) == (
        "weights must have shape (3,) to match the 3 positions, got shape ()"
    )
    assert _message(lambda: check_weights("general", [1.0, -1.0], 2, name="alpha")) == (
        "alpha must be positive for kind 'general' (the alpha), got [1.0, -1.0]"
    )
    assert _message(lambda: check_weights("general", [1.0, 1.0], 2, kinds=CELL_KINDS)) == (
        f"kind must be one of {CELL_KINDS}, got 'general'"
    )


def test_boundary_points_are_inside_up_to_rounding() -> None:
    tol = 1e-9 * DOMAIN.width
    corners = np.array([[-1.6, -1.0], [1.6 + 0.5 * tol, 1.0]])
    np.testing.assert_array_equal(check_positions(corners, DOMAIN), corners)
    with pytest.raises(ValueError, match=re.escape("positions[1]")):
        check_positions(corners + np.array([0.0, 2 * tol]), DOMAIN)


def test_voronoi_ignores_weights_and_power_weights_may_be_negative() -> None:
    np.testing.assert_array_equal(check_weights("voronoi", "anything", 3), np.zeros(3))
    np.testing.assert_array_equal(check_weights("power", [-0.1, 0.0, 0.2], 3), [-0.1, 0.0, 0.2])
    a, b = score_coefficients("power", 3, [-0.1, 0.0, 0.2])
    np.testing.assert_array_equal(a, np.ones(3))
    np.testing.assert_allclose(b, [0.01, 0.0, 0.04], rtol=1e-15)


def test_one_vocabulary() -> None:
    from robotarium_experiments.figures.style import KIND_NAMES

    assert get_args(PartitionKind) == KINDS and get_args(CellKind) == CELL_KINDS
    assert set(CELL_KINDS) < set(KINDS) and KINDS[-1] == "general"
    assert set(KIND_NAMES) == set(CELL_KINDS)
    assert {policy.kind for policy in POLICIES.values()} == set(CELL_KINDS)


def test_checked_arrays_are_copies() -> None:
    p = P.copy()
    checked = check_positions(p)
    checked[0, 0] = 9.0
    assert p[0, 0] == -1.0
