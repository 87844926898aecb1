"""What the OSMesa scene renderer (`gl_scene`) draws, read from PyBullet: each body's visual
shapes grouped by link as triangle vertices in the link's frame (`Piece`), and the transforms
that move them to where PyBullet holds the links."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray
from robotarium_experiments.video.gl_programs import VERTEX_FLOATS
from robotarium_experiments.video.meshes import TriangleMesh, shape_mesh
from robotarium_sim.backends.pybullet_import import pybullet


@dataclass(frozen=True, eq=False)
class Piece:
    """The visual shapes of one link of one body, in the link's frame."""

    body: int
    link: int  # -1: the base
    positions: FloatArray  # (V, 3)
    normals: FloatArray  # (V, 3)
    static: NDArray[np.float32]  # (V, VERTEX_FLOATS) with colour, uv, flags, id filled in


def quaternion_matrices(q: FloatArray) -> FloatArray:
    """Rotation matrices ``(K, 3, 3)`` of unit quaternions ``(K, 4)`` ``[x, y, z, w]``."""
    x, y, z, w = q.T
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


def pose_matrix(position: Sequence[float], orientation: Sequence[float]) -> FloatArray:
    """The 4 x 4 transform of a position and a quaternion ``[x, y, z, w]``."""
    m = np.eye(4)
    m[:3, :3] = quaternion_matrices(np.asarray([orientation], dtype=float))[0]
    m[:3, 3] = position
    return m


def inverse(m: FloatArray) -> FloatArray:
    """The inverse of a rigid 4 x 4 transform."""
    out = np.eye(4)
    out[:3, :3] = m[:3, :3].T
    out[:3, 3] = -m[:3, :3].T @ m[:3, 3]
    return out


def read_pieces(cid: int, textured: frozenset[int]) -> list[Piece]:
    """The visual shapes of every body of client ``cid``, one `Piece` per link that has any;
    the bodies ``textured`` take the texture. A shape that cannot be drawn is skipped with a
    `RuntimeWarning`."""
    pieces: list[Piece] = []
    for index in range(pybullet.getNumBodies(physicsClientId=cid)):
        body = pybullet.getBodyUniqueId(index, physicsClientId=cid)
        groups: dict[int, list[tuple[TriangleMesh, FloatArray, Sequence[float]]]] = {}
        for row in pybullet.getVisualShapeData(body, physicsClientId=cid):
            link, geometry, dims, filename = row[1], row[2], row[3], row[4]
            name = filename.decode(errors="replace") if isinstance(filename, bytes) else ""
            try:
                mesh = shape_mesh(int(geometry), tuple(dims), name)
            except (OSError, ValueError) as exc:  # a mesh file gone or of an unread type
                warnings.warn(
                    f"body {body}: a visual shape is not drawn ({exc})",
                    RuntimeWarning,
                    stacklevel=2,
                )
                continue
            if mesh is None:
                continue
            local = pose_matrix(row[5], row[6])
            groups.setdefault(int(link), []).append((mesh, local, row[7]))
        for link, shapes in groups.items():
            pieces.append(_piece(body, link, shapes, textured))
    return pieces


def _piece(
    body: int,
    link: int,
    shapes: list[tuple[TriangleMesh, FloatArray, Sequence[float]]],
    textured: frozenset[int],
) -> Piece:
    positions, normals, rows = [], [], []
    for mesh, local, rgba in shapes:
        r, t = local[:3, :3], local[:3, 3]
        positions.append(mesh.positions @ r.T + t)
        normals.append(mesh.normals @ r.T)
        row = np.zeros((mesh.vertices, VERTEX_FLOATS), dtype=np.float32)
        row[:, 6:10] = rgba
        row[:, 10:12] = mesh.uv
        row[:, 12] = 1.0 if body in textured else 0.0
        row[:, 13] = body + 1  # 0 is the background in the id pass
        rows.append(row)
    return Piece(
        body, link, np.concatenate(positions), np.concatenate(normals), np.concatenate(rows)
    )


def inertial_inverse(cid: int, piece: Piece) -> FloatArray:
    """From the frame PyBullet reports for the piece's link to its URDF link frame: the
    inverse of the base's local inertial frame; the identity for other links (PyBullet
    reports their URDF link frames)."""
    if piece.link >= 0:
        return np.eye(4)
    info = pybullet.getDynamicsInfo(piece.body, -1, physicsClientId=cid)
    return inverse(pose_matrix(info[3], info[4]))
