"""Triangle meshes of PyBullet's visual shapes, for the OpenGL renderer (`gl_scene`).

Each mesh is a `TriangleMesh`: three vertices per triangle (no index buffer), with normals and
texture coordinates, in the shape's own frame. `shape_mesh` turns one row of
``pybullet.getVisualShapeData`` into one: boxes (full extents), cylinders and capsules along
their z axis (length, radius), spheres (radius), planes (a large square facing +z) and meshes
read from Wavefront OBJ or STL files, scaled.
"""

from __future__ import annotations

import functools
import math
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coverage_policies.array_types import FloatArray

#: PyBullet's geometry type numbers (``pybullet.GEOM_*``), fixed by its API.
GEOM_SPHERE, GEOM_BOX, GEOM_CYLINDER, GEOM_MESH, GEOM_PLANE, GEOM_CAPSULE = 2, 3, 4, 5, 6, 7
#: Segments around a cylinder, capsule or sphere: enough that no side is longer than
#: `ROUND_CHORD` (m), between `ROUND_MIN` and `ROUND_MAX`. A GRITSbot (radius 0.055 m) gets 29,
#: whose polygon stays within 0.33 mm of the circle (0.07 px at 640 x 400, 200 px/m).
ROUND_CHORD = 0.012
ROUND_MIN, ROUND_MAX = 12, 64
#: Half the side of the square drawn for an (infinite) plane, m.
PLANE_HALF_SIZE = 20.0


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """Triangles as vertex triples: ``positions`` ``(3T, 3)``, unit ``normals`` ``(3T, 3)``,
    ``uv`` ``(3T, 2)`` texture coordinates (0 where the shape has none)."""

    positions: FloatArray
    normals: FloatArray
    uv: FloatArray

    @property
    def vertices(self) -> int:
        """Number of vertices, three per triangle."""
        return int(self.positions.shape[0])

    def scaled(self, scale: FloatArray) -> TriangleMesh:
        """The mesh scaled by ``scale`` ``(3,)`` along its axes (normals re-normalised)."""
        s = np.asarray(scale, dtype=float)
        normals = self.normals / s
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
        return TriangleMesh(self.positions * s, normals, self.uv)


def _flat_normals(positions: FloatArray) -> FloatArray:
    tri = positions.reshape(-1, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return np.repeat(n, 3, axis=0)


def _mesh(
    positions: FloatArray, normals: FloatArray | None = None, uv: FloatArray | None = None
) -> TriangleMesh:
    p = np.ascontiguousarray(positions, dtype=float)
    n = _flat_normals(p) if normals is None else np.ascontiguousarray(normals, dtype=float)
    t = np.zeros((p.shape[0], 2)) if uv is None else np.ascontiguousarray(uv, dtype=float)
    return TriangleMesh(p, n, t)


def _quads(corners: FloatArray) -> FloatArray:
    """Two triangles per quad of ``corners`` ``(Q, 4, 3)`` (counter-clockwise), ``(6Q, 3)``."""
    return corners[:, [0, 1, 2, 0, 2, 3]].reshape(-1, 3)


def box_mesh(extents: FloatArray) -> TriangleMesh:
    """A box of full ``extents`` ``(3,)`` centred on the origin, flat-shaded."""
    h = 0.5 * np.asarray(extents, dtype=float)
    faces = []
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for sign in (1.0, -1.0):
            corners = np.zeros((4, 3))
            corners[:, axis] = sign * h[axis]
            square = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
            if sign < 0:
                square = square[::-1]
            for k, (a, b) in enumerate(square):
                corners[k, u], corners[k, v] = a * h[u], b * h[v]
            faces.append(corners)
    return _mesh(_quads(np.array(faces)))


def round_segments(radius: float) -> int:
    """Segments around a round shape of ``radius`` (m), see `ROUND_CHORD`."""
    wanted = math.ceil(2.0 * math.pi * abs(radius) / ROUND_CHORD)
    return int(min(ROUND_MAX, max(ROUND_MIN, wanted)))


def _ring(radius: float, segments: int) -> tuple[FloatArray, FloatArray]:
    a = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    return radius * np.cos(a), radius * np.sin(a)


def cylinder_mesh(length: float, radius: float, segments: int | None = None) -> TriangleMesh:
    """A cylinder along z centred on the origin: smooth side, flat caps (``segments`` around;
    default `round_segments`)."""
    segments = segments or round_segments(radius)
    x, y = _ring(radius, segments)
    z = 0.5 * length
    i, j = np.arange(segments), np.arange(1, segments + 1)
    bottom = np.column_stack([x, y, np.full_like(x, -z)])
    top = np.column_stack([x, y, np.full_like(x, z)])
    side = _quads(np.stack([bottom[i], bottom[j], top[j], top[i]], axis=1))
    side_n = side.copy()
    side_n[:, 2] = 0.0
    side_n /= np.linalg.norm(side_n, axis=1, keepdims=True)
    centre_top = np.broadcast_to([0.0, 0.0, z], (segments, 3))
    centre_bottom = np.broadcast_to([0.0, 0.0, -z], (segments, 3))
    cap_top = np.stack([centre_top, top[i], top[j]], axis=1).reshape(-1, 3)
    cap_bottom = np.stack([centre_bottom, bottom[j], bottom[i]], axis=1).reshape(-1, 3)
    caps = np.concatenate([cap_top, cap_bottom])
    caps_n = np.zeros_like(caps)
    caps_n[: cap_top.shape[0], 2], caps_n[cap_top.shape[0] :, 2] = 1.0, -1.0
    return _mesh(np.concatenate([side, caps]), np.concatenate([side_n, caps_n]))


def _sphere_band(
    radius: float, lat0: float, lat1: float, z0: float, z1: float, segments: int
) -> tuple[FloatArray, FloatArray]:
    """Quads between latitudes ``lat0 < lat1`` of a sphere, shifted up by ``z0`` below the
    equator and ``z1`` above it (a capsule's two halves)."""
    lon = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    rows = max(2, segments // 4)
    lat = np.linspace(lat0, lat1, rows + 1)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    n = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)
    p = radius * n
    p[..., 2] += np.where(la >= 0, z1, z0)
    a, b = np.arange(rows), np.arange(segments)
    A, B = np.meshgrid(a, b, indexing="ij")
    quads_p = np.stack([p[A, B], p[A, B + 1], p[A + 1, B + 1], p[A + 1, B]], axis=2)
    quads_n = np.stack([n[A, B], n[A, B + 1], n[A + 1, B + 1], n[A + 1, B]], axis=2)
    return _quads(quads_p.reshape(-1, 4, 3)), _quads(quads_n.reshape(-1, 4, 3))


def sphere_mesh(radius: float, segments: int | None = None) -> TriangleMesh:
    """A sphere centred on the origin, smooth-shaded."""
    segments = segments or round_segments(radius)
    p, n = _sphere_band(radius, -0.5 * math.pi, 0.5 * math.pi, 0.0, 0.0, segments)
    return _mesh(p, n)


def capsule_mesh(length: float, radius: float, segments: int | None = None) -> TriangleMesh:
    """A capsule along z: a cylinder of ``length`` with hemispheres of ``radius`` at its ends."""
    segments = segments or round_segments(radius)
    z = 0.5 * length
    lower_p, lower_n = _sphere_band(radius, -0.5 * math.pi, 0.0, -z, -z, segments)
    upper_p, upper_n = _sphere_band(radius, 0.0, 0.5 * math.pi, z, z, segments)
    side = cylinder_mesh(length, radius, segments)
    k = 6 * segments  # the cylinder's side triangles come first
    return _mesh(
        np.concatenate([lower_p, side.positions[:k], upper_p]),
        np.concatenate([lower_n, side.normals[:k], upper_n]),
    )


def plane_mesh(half_size: float = PLANE_HALF_SIZE) -> TriangleMesh:
    """A square in the z = 0 plane facing +z, texture coordinates 0..1 over it."""
    s = half_size
    corners = np.array([[[-s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0], [-s, s, 0.0]]])
    uv = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])
    return _mesh(_quads(corners), np.tile([0.0, 0.0, 1.0], (6, 1)), _quads(uv))


def _obj_index(token: str, count: int) -> int:
    i = int(token)
    return i - 1 if i > 0 else count + i


def read_obj(path: str | Path) -> TriangleMesh:
    """The faces of a Wavefront OBJ file (``v``, ``vt``, ``vn``, ``f``; polygons as fans; flat
    normals where the file gives none). ValueError if it has no face."""
    vs: list[list[float]] = []
    vts: list[list[float]] = []
    vns: list[list[float]] = []
    corners: list[tuple[int, int | None, int | None]] = []
    for line in Path(path).read_text(errors="replace").splitlines():
        parts = line.split()
        if not parts:
            continue
        tag, args = parts[0], parts[1:]
        if tag == "v":
            vs.append([float(a) for a in args[:3]])
        elif tag == "vt":
            vts.append([float(a) for a in ([*args, "0"])[:2]])
        elif tag == "vn":
            vns.append([float(a) for a in args[:3]])
        elif tag == "f" and len(args) >= 3:
            face = []
            for a in args:
                fields = ([*a.split("/"), "", ""])[:3]
                v = _obj_index(fields[0], len(vs))
                t = _obj_index(fields[1], len(vts)) if fields[1] else None
                n = _obj_index(fields[2], len(vns)) if fields[2] else None
                face.append((v, t, n))
            for k in range(1, len(face) - 1):
                corners += [face[0], face[k], face[k + 1]]
    if not corners:
        raise ValueError(f"{path}: the OBJ file has no face")
    v = np.array(vs, dtype=float)
    positions = v[[c[0] for c in corners]]
    normals = _flat_normals(positions)
    if vns and all(c[2] is not None for c in corners):
        normals = np.array(vns, dtype=float)[[c[2] for c in corners]]
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    uv = np.zeros((positions.shape[0], 2))
    if vts and all(c[1] is not None for c in corners):
        uv = np.array(vts, dtype=float)[[c[1] for c in corners]]
    return TriangleMesh(positions, normals, uv)


def read_stl(path: str | Path) -> TriangleMesh:
    """The triangles of a binary or ASCII STL file, flat-shaded."""
    data = Path(path).read_bytes()
    if len(data) >= 84:
        (count,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * count == len(data):
            records = np.frombuffer(data, dtype=np.uint8, offset=84).reshape(count, 50)
            floats = records[:, :48].copy().view("<f4").reshape(count, 12)
            return _mesh(floats[:, 3:].reshape(-1, 3).astype(float))
    text = data.decode(errors="replace").split()
    points = [
        [float(text[i + 1]), float(text[i + 2]), float(text[i + 3])]
        for i, word in enumerate(text)
        if word == "vertex"
    ]
    if not points or len(points) % 3:
        raise ValueError(f"{path}: not an STL file with whole triangles")
    return _mesh(np.array(points, dtype=float))


@functools.lru_cache(maxsize=64)
def _mesh_file(path: str) -> TriangleMesh:
    suffix = Path(path).suffix.lower()
    if suffix == ".obj":
        return read_obj(path)
    if suffix == ".stl":
        return read_stl(path)
    raise ValueError(f"{path}: mesh files of type {suffix!r} are not supported (OBJ, STL)")


def shape_mesh(geometry: int, dimensions: tuple[float, ...], filename: str) -> TriangleMesh | None:
    """The mesh of one visual shape from ``pybullet.getVisualShapeData`` (geometry type,
    dimensions, mesh file name), in the shape's frame; None for a shape that cannot be drawn
    (a mesh given by vertices has no file; an unknown type)."""
    d = [float(x) for x in dimensions]
    if geometry == GEOM_BOX:
        return box_mesh(np.array(d[:3]))
    if geometry == GEOM_CYLINDER:
        return cylinder_mesh(d[0], d[1])
    if geometry == GEOM_CAPSULE:
        return capsule_mesh(d[0], d[1])
    if geometry == GEOM_SPHERE:
        return sphere_mesh(d[0])
    if geometry == GEOM_PLANE:
        return plane_mesh()
    if geometry == GEOM_MESH and filename:
        return _mesh_file(filename).scaled(np.array(d[:3]))
    return None
