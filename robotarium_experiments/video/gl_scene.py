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

The shaders, vertex layout and framebuffers are `gl_programs`; the shapes read from PyBullet
and their frames, `gl_pieces`.
"""

from __future__ import annotations

import ctypes
from collections.abc import Collection, Sequence

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray
from robotarium_experiments.video.gl_pieces import (
    Piece,
    inertial_inverse,
    quaternion_matrices,
    read_pieces,
)
from robotarium_experiments.video.gl_programs import (
    ATTRIBUTE_SIZES,
    FRAGMENT_SHADER,
    LINE_FRAGMENT_SHADER,
    LINE_VERTEX_SHADER,
    VERTEX_ATTRIBUTES,
    VERTEX_FLOATS,
    VERTEX_SHADER,
    compile_program,
    make_framebuffer,
)
from robotarium_experiments.video.osmesa import OSMesaContext
from robotarium_sim.backends.pybullet_import import pybullet

#: Samples per pixel of the multisampled frame (llvmpipe offers 4).
SAMPLES = 4
#: Clear colour (RGB, 0..1): a pale grey-blue, away from the robots' and the floor's colours.
BACKGROUND = (0.84, 0.86, 0.89)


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
        self._pieces: list[Piece] | None = None
        self._texture_shape: tuple[int, ...] | None = None
        try:
            self._setup(max(1, int(samples)))
        except BaseException:
            self._context.close()
            raise

    # -- GL objects ---------------------------------------------------------------------------

    def _setup(self, samples: int) -> None:
        gl = self._context.gl
        self._program = compile_program(gl, VERTEX_SHADER, FRAGMENT_SHADER, VERTEX_ATTRIBUTES)
        self._line_program = compile_program(
            gl, LINE_VERTEX_SHADER, LINE_FRAGMENT_SHADER, ("position",)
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
        self._multi = make_framebuffer(gl, self.size, samples) if samples > 1 else None
        self._single = make_framebuffer(gl, self.size, 1)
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

    def _link_frames(self, pieces: list[Piece]) -> FloatArray:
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

    def _vertices(self) -> NDArray[np.float32]:
        if self._pieces is None:
            self._pieces = read_pieces(self.client, self.textured)
            self._inertial = np.array([inertial_inverse(self.client, p) for p in self._pieces])
            self._links = {
                body: sorted(p.link for p in self._pieces if p.body == body and p.link >= 0)
                for body in {p.body for p in self._pieces}
            }
            self._static = (
                np.concatenate([p.static for p in self._pieces])
                if self._pieces
                else np.zeros((0, VERTEX_FLOATS), dtype=np.float32)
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
            stride = VERTEX_FLOATS * 4
            offset = 0
            for location, count in enumerate(ATTRIBUTE_SIZES):
                gl.glEnableVertexAttribArray(location)
                gl.glVertexAttribPointer(
                    location, count, gl.GL_FLOAT, gl.GL_FALSE, stride, ctypes.c_void_p(offset)
                )
                offset += 4 * count
            gl.glDrawArrays(gl.GL_TRIANGLES, 0, vertices.shape[0])
            for location in range(len(ATTRIBUTE_SIZES)):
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
