"""Every body of a PyBullet client drawn with OpenGL in an OSMesa context (`GLSceneRenderer`).

What is drawn comes from PyBullet alone: each body's visual shapes (``getVisualShapeData``:
geometry, size, local frame, colour) at the poses PyBullet holds (base and links), so whatever a
client holds (robots, arena, walls, obstacles, targets) appears without being named here. The
triangles of all bodies are moved on the CPU with numpy each frame and drawn in one call.

Per-pixel lighting without a specular term (no glare): a key light from above in front, a weak
fill light, sky-to-ground ambient, and darker silhouette edges, so a robot's top face shows its
colour unchanged and its sides read darker. 4x multisampling smooths edges. An optional texture
is laid on chosen bodies (the floor's density) and lines can be drawn over the scene (cell
boundaries). `segmentation` renders body ids without shading or smoothing, for checks.

Not drawn: PyBullet textures of the bodies themselves (their colours are), transparency (every
body is opaque), meshes given as vertex lists (PyBullet does not say their vertices) and mesh
files other than OBJ and STL (each such shape is skipped with a `RuntimeWarning`).
"""

from __future__ import annotations

import ctypes
import warnings
from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray
from robotarium_experiments.video.meshes import TriangleMesh, shape_mesh
from robotarium_experiments.video.osmesa import OSMesaContext
from robotarium_sim.backends.pybullet_import import pybullet

#: Samples per pixel of the multisampled frame (llvmpipe offers 4).
SAMPLES = 4
#: Clear colour (RGB, 0..1): a pale grey-blue, away from the robots' and the floor's colours.
BACKGROUND = (0.84, 0.86, 0.89)
# Vertex layout: position 3, normal 3, colour 4, uv 2, textured 1, body id 1.
_FLOATS = 14

_VERTEX_SHADER = """
#version 130
uniform mat4 view_projection;
in vec3 position;
in vec3 normal;
in vec4 color;
in vec2 uv;
in float textured;
in float body;
out vec3 v_normal;
out vec3 v_world;
out vec4 v_color;
out vec2 v_uv;
out float v_textured;
flat out float v_body;
void main() {
    gl_Position = view_projection * vec4(position, 1.0);
    v_normal = normal;
    v_world = position;
    v_color = color;
    v_uv = uv;
    v_textured = textured;
    v_body = body;
}
"""

# Light factors: a face looking straight up gets 0.30 + 0.15 + 0.50 z_key + 0.18 z_fill = 1.0,
# so a robot's top and the floor's texture keep their colours.
_FRAGMENT_SHADER = """
#version 130
uniform sampler2D floor_texture;
uniform int id_pass;
uniform vec3 eye;
in vec3 v_normal;
in vec3 v_world;
in vec4 v_color;
in vec2 v_uv;
in float v_textured;
flat in float v_body;
out vec4 frag;
const vec3 key = vec3(0.2209, -0.3976, 0.8835);
const vec3 fill = vec3(-0.5077, 0.6092, 0.6092);
void main() {
    if (id_pass == 1) {
        float id = v_body;
        frag = vec4(mod(id, 256.0), mod(floor(id / 256.0), 256.0), floor(id / 65536.0), 255.0)
            / 255.0;
        return;
    }
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    vec3 view = normalize(eye - v_world);
    float light = 0.30 + 0.15 * (0.5 + 0.5 * n.z) + 0.50 * max(dot(n, key), 0.0)
        + 0.18 * max(dot(n, fill), 0.0);
    vec3 base = v_color.rgb;
    if (v_textured > 0.5) {
        base *= texture(floor_texture, v_uv).rgb;
    } else {
        float grazing = 1.0 - abs(dot(n, view));
        light *= 1.0 - 0.35 * grazing * grazing * grazing;
    }
    frag = vec4(clamp(base * light, 0.0, 1.0), 1.0);
}
"""

_LINE_VERTEX_SHADER = """
#version 130
uniform mat4 view_projection;
in vec3 position;
void main() { gl_Position = view_projection * vec4(position, 1.0); }
"""

_LINE_FRAGMENT_SHADER = """
#version 130
uniform vec4 line_color;
out vec4 frag;
void main() { frag = line_color; }
"""


@dataclass(frozen=True, eq=False)
class _Piece:
    """The visual shapes of one link of one body, in the link's frame."""

    body: int
    link: int  # -1: the base
    positions: FloatArray  # (V, 3)
    normals: FloatArray  # (V, 3)
    static: NDArray[np.float32]  # (V, _FLOATS) with colour, uv, flags, id filled in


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


def _pose_matrix(position: Sequence[float], orientation: Sequence[float]) -> FloatArray:
    m = np.eye(4)
    m[:3, :3] = quaternion_matrices(np.asarray([orientation], dtype=float))[0]
    m[:3, 3] = position
    return m


def _inverse(m: FloatArray) -> FloatArray:
    out = np.eye(4)
    out[:3, :3] = m[:3, :3].T
    out[:3, 3] = -m[:3, :3].T @ m[:3, 3]
    return out


def _column_major(matrix: Sequence[float]) -> FloatArray:
    """A 4 x 4 matrix from PyBullet's column-major 16 numbers."""
    return np.asarray(matrix, dtype=float).reshape(4, 4).T


class GLSceneRenderer:
    """Renders every body of the PyBullet client ``client`` through OSMesa.

    Parameters
    ----------
    client : the PyBullet physics client whose bodies are drawn.
    size : (width, height) of the frames, pixels.
    textured : unique ids of the bodies that carry the texture given to `render` (their
        visuals' texture coordinates; e.g. the floor's quad).
    samples : multisampling (1: none).
    pixel_offset : move the image this many pixels right and down (PyBullet's TinyRenderer
        samples pixel corners, not centres: ``(0.5, -0.5)`` draws where it does).

    Raises `OSMesaUnavailable` when OSMesa does not work here. The set of bodies and their
    colours are read at the first render and again after `refresh`; poses at every render.
    """

    def __init__(
        self,
        client: int,
        size: tuple[int, int],
        *,
        textured: Collection[int] = (),
        samples: int = SAMPLES,
        pixel_offset: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.client = client
        # Clip-space translation: x_ndc + 2 dx / width, y_ndc - 2 dy / height (pixel y down).
        self._shift = np.eye(4)
        self._shift[0, 3] = 2.0 * float(pixel_offset[0]) / size[0]
        self._shift[1, 3] = -2.0 * float(pixel_offset[1]) / size[1]
        self.size = (int(size[0]), int(size[1]))
        self.textured = frozenset(int(b) for b in textured)
        self._context = OSMesaContext()
        self.info = dict(self._context.info)
        self._pieces: list[_Piece] | None = None
        self._texture_shape: tuple[int, ...] | None = None
        try:
            self._setup(max(1, int(samples)))
        except BaseException:
            self._context.close()
            raise

    # -- GL objects ---------------------------------------------------------------------------

    def _compile(self, vertex: str, fragment: str, attributes: Sequence[str]) -> int:
        gl = self._context.gl
        program = gl.glCreateProgram()
        for source, kind in ((vertex, gl.GL_VERTEX_SHADER), (fragment, gl.GL_FRAGMENT_SHADER)):
            shader = gl.glCreateShader(kind)
            gl.glShaderSource(shader, source)
            gl.glCompileShader(shader)
            if not gl.glGetShaderiv(shader, gl.GL_COMPILE_STATUS):
                log = gl.glGetShaderInfoLog(shader)
                raise RuntimeError(f"shader did not compile: {log!r}")
            gl.glAttachShader(program, shader)
        for i, name in enumerate(attributes):
            gl.glBindAttribLocation(program, i, name)
        gl.glBindFragDataLocation(program, 0, "frag")
        gl.glLinkProgram(program)
        if not gl.glGetProgramiv(program, gl.GL_LINK_STATUS):
            raise RuntimeError(f"shader program did not link: {gl.glGetProgramInfoLog(program)!r}")
        return int(program)

    def _framebuffer(self, samples: int) -> tuple[int, list[int]]:
        gl = self._context.gl
        width, height = self.size
        fbo = int(gl.glGenFramebuffers(1))
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, fbo)
        buffers = [int(b) for b in gl.glGenRenderbuffers(2)]
        for buffer, fmt, attachment in (
            (buffers[0], gl.GL_RGBA8, gl.GL_COLOR_ATTACHMENT0),
            (buffers[1], gl.GL_DEPTH_COMPONENT24, gl.GL_DEPTH_ATTACHMENT),
        ):
            gl.glBindRenderbuffer(gl.GL_RENDERBUFFER, buffer)
            if samples > 1:
                gl.glRenderbufferStorageMultisample(gl.GL_RENDERBUFFER, samples, fmt, width, height)
            else:
                gl.glRenderbufferStorage(gl.GL_RENDERBUFFER, fmt, width, height)
            gl.glFramebufferRenderbuffer(gl.GL_FRAMEBUFFER, attachment, gl.GL_RENDERBUFFER, buffer)
        status = gl.glCheckFramebufferStatus(gl.GL_FRAMEBUFFER)
        if status != gl.GL_FRAMEBUFFER_COMPLETE:
            raise RuntimeError(f"framebuffer incomplete (status {status:#x})")
        return fbo, buffers

    def _setup(self, samples: int) -> None:
        gl = self._context.gl
        self._program = self._compile(
            _VERTEX_SHADER,
            _FRAGMENT_SHADER,
            ("position", "normal", "color", "uv", "textured", "body"),
        )
        self._line_program = self._compile(
            _LINE_VERTEX_SHADER, _LINE_FRAGMENT_SHADER, ("position",)
        )
        self._uniforms = {
            name: gl.glGetUniformLocation(self._program, name)
            for name in ("view_projection", "floor_texture", "id_pass", "eye")
        }
        self._line_uniforms = {
            name: gl.glGetUniformLocation(self._line_program, name)
            for name in ("view_projection", "line_color")
        }
        self._vao = int(gl.glGenVertexArrays(1))
        self._vbo, self._line_vbo = (int(b) for b in gl.glGenBuffers(2))
        self._samples = samples
        self._multi = self._framebuffer(samples) if samples > 1 else None
        self._single = self._framebuffer(1)
        self._texture = int(gl.glGenTextures(1))
        gl.glBindTexture(gl.GL_TEXTURE_2D, self._texture)
        for name, value in (
            (gl.GL_TEXTURE_MIN_FILTER, gl.GL_LINEAR),
            (gl.GL_TEXTURE_MAG_FILTER, gl.GL_LINEAR),
            (gl.GL_TEXTURE_WRAP_S, gl.GL_CLAMP_TO_EDGE),
            (gl.GL_TEXTURE_WRAP_T, gl.GL_CLAMP_TO_EDGE),
        ):
            gl.glTexParameteri(gl.GL_TEXTURE_2D, name, value)
        # A white texel until a texture is given: textured bodies show their own colour.
        self.set_texture(np.full((1, 1, 3), 255, dtype=np.uint8))
        gl.glPixelStorei(gl.GL_PACK_ALIGNMENT, 1)
        self._pixels = np.empty((self.size[1], self.size[0], 4), dtype=np.uint8)

    # -- the scene ----------------------------------------------------------------------------

    def refresh(self) -> None:
        """Read the bodies and their visual shapes again at the next render (after bodies were
        added or removed, or colours changed)."""
        self._pieces = None

    def _read_pieces(self) -> list[_Piece]:
        cid = self.client
        pieces: list[_Piece] = []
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
                local = _pose_matrix(row[5], row[6])
                groups.setdefault(int(link), []).append((mesh, local, row[7]))
            for link, shapes in groups.items():
                pieces.append(self._piece(body, link, shapes))
        return pieces

    def _piece(
        self, body: int, link: int, shapes: list[tuple[TriangleMesh, FloatArray, Sequence[float]]]
    ) -> _Piece:
        positions, normals, rows = [], [], []
        for mesh, local, rgba in shapes:
            r, t = local[:3, :3], local[:3, 3]
            positions.append(mesh.positions @ r.T + t)
            normals.append(mesh.normals @ r.T)
            row = np.zeros((mesh.vertices, _FLOATS), dtype=np.float32)
            row[:, 6:10] = rgba
            row[:, 10:12] = mesh.uv
            row[:, 12] = 1.0 if body in self.textured else 0.0
            row[:, 13] = body + 1  # 0 is the background in the id pass
            rows.append(row)
        return _Piece(
            body, link, np.concatenate(positions), np.concatenate(normals), np.concatenate(rows)
        )

    def _link_frames(self, pieces: list[_Piece]) -> FloatArray:
        """World transforms ``(P, 4, 4)`` of the pieces' link frames, as PyBullet holds them."""
        cid = self.client
        positions = np.empty((len(pieces), 3))
        orientations = np.empty((len(pieces), 4))
        states: dict[int, dict[int, tuple[Sequence[float], Sequence[float]]]] = {}
        for k, piece in enumerate(pieces):
            if piece.link < 0:
                # PyBullet reports the base's centre of mass; `_inertial` moves it to the URDF
                # link frame the visuals hang off.
                positions[k], orientations[k] = pybullet.getBasePositionAndOrientation(
                    piece.body, physicsClientId=cid
                )
                continue
            if piece.body not in states:
                wanted = self._links[piece.body]
                got = pybullet.getLinkStates(
                    piece.body, wanted, computeForwardKinematics=1, physicsClientId=cid
                )
                states[piece.body] = {j: (s[4], s[5]) for j, s in zip(wanted, got, strict=True)}
            positions[k], orientations[k] = states[piece.body][piece.link]
        frames = np.zeros((len(pieces), 4, 4))
        frames[:, :3, :3] = quaternion_matrices(orientations)
        frames[:, :3, 3] = positions
        frames[:, 3, 3] = 1.0
        return frames @ self._inertial

    def _inertial_inverse(self, piece: _Piece) -> FloatArray:
        """From the frame PyBullet reports for the piece's link to its URDF link frame: the
        inverse of the base's local inertial frame; the identity for other links (PyBullet
        reports their URDF link frames)."""
        if piece.link >= 0:
            return np.eye(4)
        info = pybullet.getDynamicsInfo(piece.body, -1, physicsClientId=self.client)
        return _inverse(_pose_matrix(info[3], info[4]))

    def _vertices(self) -> NDArray[np.float32]:
        if self._pieces is None:
            self._pieces = self._read_pieces()
            self._inertial = np.array([self._inertial_inverse(p) for p in self._pieces])
            self._links = {
                body: sorted(p.link for p in self._pieces if p.body == body and p.link >= 0)
                for body in {p.body for p in self._pieces}
            }
            self._static = (
                np.concatenate([p.static for p in self._pieces])
                if self._pieces
                else np.zeros((0, _FLOATS), dtype=np.float32)
            )
            self._owner = np.repeat(
                np.arange(len(self._pieces)), [p.positions.shape[0] for p in self._pieces]
            )
            self._local_p = (
                np.concatenate([p.positions for p in self._pieces])
                if self._pieces
                else np.zeros((0, 3))
            )
            self._local_n = (
                np.concatenate([p.normals for p in self._pieces])
                if self._pieces
                else np.zeros((0, 3))
            )
        if not self._pieces:
            return self._static
        frames = self._link_frames(self._pieces)
        r = frames[self._owner, :3, :3]
        t = frames[self._owner, :3, 3]
        out = self._static
        out[:, 0:3] = np.einsum("vij,vj->vi", r, self._local_p) + t
        out[:, 3:6] = np.einsum("vij,vj->vi", r, self._local_n)
        return out

    def set_texture(self, image: NDArray[np.uint8]) -> None:
        """The texture of the textured bodies: RGB ``(rows, cols, 3)`` uint8, row 0 at texture
        coordinate v = 0 (the floor's ymin)."""
        gl = self._context.gl
        self._context.make_current()
        data = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
        rows, cols = data.shape[:2]
        gl.glBindTexture(gl.GL_TEXTURE_2D, self._texture)
        gl.glPixelStorei(gl.GL_UNPACK_ALIGNMENT, 1)
        if self._texture_shape == data.shape:
            gl.glTexSubImage2D(
                gl.GL_TEXTURE_2D, 0, 0, 0, cols, rows, gl.GL_RGB, gl.GL_UNSIGNED_BYTE, data
            )
        else:
            gl.glTexImage2D(
                gl.GL_TEXTURE_2D, 0, gl.GL_RGB8, cols, rows, 0, gl.GL_RGB, gl.GL_UNSIGNED_BYTE, data
            )
            self._texture_shape = data.shape

    # -- drawing ------------------------------------------------------------------------------

    def _draw(self, view: Sequence[float], projection: Sequence[float], *, id_pass: bool) -> None:
        gl = self._context.gl
        vertices = self._vertices()
        v = _column_major(view)
        vp = (self._shift @ _column_major(projection) @ v).astype(np.float32)
        eye = (-v[:3, :3].T @ v[:3, 3]).astype(np.float32)
        width, height = self.size
        gl.glViewport(0, 0, width, height)
        if id_pass:
            gl.glClearColor(0.0, 0.0, 0.0, 1.0)
        else:
            gl.glClearColor(*BACKGROUND, 1.0)
        gl.glClear(gl.GL_COLOR_BUFFER_BIT | gl.GL_DEPTH_BUFFER_BIT)
        gl.glEnable(gl.GL_DEPTH_TEST)
        gl.glDisable(gl.GL_CULL_FACE)  # PyBullet's meshes do not promise a winding
        gl.glUseProgram(self._program)
        # GL takes column-major matrices: pass the transpose of the row-major array.
        gl.glUniformMatrix4fv(self._uniforms["view_projection"], 1, gl.GL_TRUE, vp)
        gl.glUniform1i(self._uniforms["id_pass"], int(id_pass))
        gl.glUniform3f(self._uniforms["eye"], *eye.tolist())
        gl.glUniform1i(self._uniforms["floor_texture"], 0)
        gl.glActiveTexture(gl.GL_TEXTURE0)
        gl.glBindTexture(gl.GL_TEXTURE_2D, self._texture)
        gl.glBindVertexArray(self._vao)
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._vbo)
        if vertices.shape[0]:
            gl.glBufferData(gl.GL_ARRAY_BUFFER, vertices.nbytes, vertices, gl.GL_STREAM_DRAW)
            stride = _FLOATS * 4
            offset = 0
            for location, count in enumerate((3, 3, 4, 2, 1, 1)):
                gl.glEnableVertexAttribArray(location)
                gl.glVertexAttribPointer(
                    location, count, gl.GL_FLOAT, gl.GL_FALSE, stride, ctypes.c_void_p(offset)
                )
                offset += 4 * count
            gl.glDrawArrays(gl.GL_TRIANGLES, 0, vertices.shape[0])
            for location in range(6):
                gl.glDisableVertexAttribArray(location)
        self._vp = vp

    def _draw_lines(self, lines: FloatArray, color: Sequence[float], width: float) -> None:
        gl = self._context.gl
        data = np.ascontiguousarray(lines.reshape(-1, 3), dtype=np.float32)
        if not data.shape[0]:
            return
        gl.glUseProgram(self._line_program)
        gl.glUniformMatrix4fv(self._line_uniforms["view_projection"], 1, gl.GL_TRUE, self._vp)
        gl.glUniform4f(self._line_uniforms["line_color"], *[float(c) for c in color])
        gl.glBindBuffer(gl.GL_ARRAY_BUFFER, self._line_vbo)
        gl.glBufferData(gl.GL_ARRAY_BUFFER, data.nbytes, data, gl.GL_STREAM_DRAW)
        gl.glEnableVertexAttribArray(0)
        gl.glVertexAttribPointer(0, 3, gl.GL_FLOAT, gl.GL_FALSE, 12, ctypes.c_void_p(0))
        gl.glLineWidth(float(width))
        gl.glEnable(gl.GL_BLEND)
        gl.glBlendFunc(gl.GL_SRC_ALPHA, gl.GL_ONE_MINUS_SRC_ALPHA)
        gl.glDrawArrays(gl.GL_LINES, 0, data.shape[0])
        gl.glDisable(gl.GL_BLEND)
        gl.glDisableVertexAttribArray(0)

    def _read(self) -> NDArray[np.uint8]:
        gl = self._context.gl
        width, height = self.size
        gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._single[0])
        gl.glReadPixels(0, 0, width, height, gl.GL_RGBA, gl.GL_UNSIGNED_BYTE, self._pixels)
        return self._pixels[::-1].copy()  # GL's rows run bottom to top

    def render(
        self,
        view: Sequence[float],
        projection: Sequence[float],
        *,
        lines: FloatArray | None = None,
        line_color: Sequence[float] = (0.05, 0.05, 0.08, 0.9),
        line_width: float = 1.5,
    ) -> NDArray[np.uint8]:
        """RGBA image ``(height, width, 4)`` (opaque) of the client's bodies seen through
        PyBullet's ``view`` and ``projection`` matrices (column-major, as
        ``computeViewMatrix`` gives them), with world ``lines`` ``(K, 2, 3)`` drawn over the
        scene (hidden behind bodies in front of them)."""
        gl = self._context.gl
        self._context.make_current()
        target = self._multi if self._multi is not None else self._single
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, target[0])
        self._draw(view, projection, id_pass=False)
        if lines is not None and len(lines):
            self._draw_lines(np.asarray(lines, dtype=float), line_color, line_width)
        if self._multi is not None:
            width, height = self.size
            gl.glBindFramebuffer(gl.GL_READ_FRAMEBUFFER, self._multi[0])
            gl.glBindFramebuffer(gl.GL_DRAW_FRAMEBUFFER, self._single[0])
            gl.glBlitFramebuffer(
                0, 0, width, height, 0, 0, width, height, gl.GL_COLOR_BUFFER_BIT, gl.GL_NEAREST
            )
        return self._read()

    def segmentation(self, view: Sequence[float], projection: Sequence[float]) -> NDArray[np.int64]:
        """Body unique id of each pixel ``(height, width)``, -1 where no body is (one sample per
        pixel centre, as PyBullet's own segmentation mask)."""
        gl = self._context.gl
        self._context.make_current()
        gl.glBindFramebuffer(gl.GL_FRAMEBUFFER, self._single[0])
        self._draw(view, projection, id_pass=True)
        rgba = self._read().astype(np.int64)
        return rgba[..., 0] + 256 * rgba[..., 1] + 65536 * rgba[..., 2] - 1

    def close(self) -> None:
        """Free the GL context. Safe to call more than once."""
        self._context.close()
