"""The OpenGL programs of the OSMesa scene renderer (`gl_scene`): the lit scene's shaders (with
an id pass for segmentation) and the lines' shaders, the vertex layout they read, and how a
program and a framebuffer are made."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

#: Floats per vertex: position 3, normal 3, colour 4, uv 2, textured 1, body id 1.
VERTEX_FLOATS = 14
#: The scene program's vertex attributes, in location order, and their sizes in floats.
VERTEX_ATTRIBUTES: tuple[str, ...] = ("position", "normal", "color", "uv", "textured", "body")
ATTRIBUTE_SIZES: tuple[int, ...] = (3, 3, 4, 2, 1, 1)

VERTEX_SHADER = """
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
FRAGMENT_SHADER = """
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

LINE_VERTEX_SHADER = """
#version 130
uniform mat4 view_projection;
in vec3 position;
void main() { gl_Position = view_projection * vec4(position, 1.0); }
"""

LINE_FRAGMENT_SHADER = """
#version 130
uniform vec4 line_color;
out vec4 frag;
void main() { frag = line_color; }
"""


def compile_program(gl: Any, vertex: str, fragment: str, attributes: Sequence[str]) -> int:
    """A linked shader program of ``vertex`` and ``fragment`` sources, ``attributes`` bound to
    locations 0, 1, ... in order; RuntimeError with GL's log if it does not compile or link."""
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


def make_framebuffer(gl: Any, size: tuple[int, int], samples: int) -> tuple[int, list[int]]:
    """A framebuffer ``size`` (width, height) with RGBA8 colour and 24-bit depth, multisampled
    when ``samples > 1``: ``(framebuffer, [colour, depth] renderbuffers)``."""
    width, height = size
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
