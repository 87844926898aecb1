"""Mesa's off-screen OpenGL (OSMesa) through PyOpenGL: whether it works here (`osmesa_status`)
and a context to render in (`OSMesaContext`).

OSMesa renders into memory with no display, no GPU and no window system: Mesa's llvmpipe
rasteriser on the CPU, on as many threads as there are cores. libOSMesa comes from the system
(Debian and Ubuntu: ``apt-get install libosmesa6``); PyOpenGL (pure Python) binds it when
``PYOPENGL_PLATFORM=osmesa`` is set as it is first imported, which `load_gl` does for that import
alone (the variable is restored, so child processes are not affected). A process that imported
PyOpenGL for another platform first cannot use OSMesa; `osmesa_status` says so.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import functools
import importlib
import os
import sys
from types import ModuleType
from typing import Any

#: How to install libOSMesa, for the messages.
OSMESA_INSTALL_HINT = "install Mesa's libOSMesa (Debian/Ubuntu: apt-get install libosmesa6)"


class OSMesaUnavailable(RuntimeError):
    """OSMesa cannot render in this process; the message says why."""


def osmesa_library() -> str | None:
    """The libOSMesa the dynamic linker finds (e.g. ``"libOSMesa.so.8"``), or None."""
    return ctypes.util.find_library("OSMesa")


def load_gl() -> tuple[ModuleType, ModuleType]:
    """PyOpenGL's ``OpenGL.GL`` and ``OpenGL.osmesa`` bound to libOSMesa.

    Raises `OSMesaUnavailable` when libOSMesa or PyOpenGL is missing, or PyOpenGL was already
    imported for another platform.
    """
    if osmesa_library() is None:
        raise OSMesaUnavailable(f"libOSMesa was not found; {OSMESA_INSTALL_HINT}")
    if "OpenGL.platform" in sys.modules:
        platform = type(sys.modules["OpenGL.platform"].PLATFORM).__name__
        if platform != "OSMesaPlatform":
            raise OSMesaUnavailable(
                f"PyOpenGL was imported for another platform ({platform}) before the camera "
                "video; set PYOPENGL_PLATFORM=osmesa before anything imports OpenGL"
            )
    saved = os.environ.get("PYOPENGL_PLATFORM")
    os.environ["PYOPENGL_PLATFORM"] = "osmesa"
    try:
        gl = importlib.import_module("OpenGL.GL")
        osmesa = importlib.import_module("OpenGL.osmesa")
    except ImportError as exc:
        if getattr(exc, "name", "") in ("OpenGL", "OpenGL.GL"):
            raise OSMesaUnavailable("PyOpenGL is not installed (pip install PyOpenGL)") from exc
        raise OSMesaUnavailable(f"PyOpenGL could not load libOSMesa: {exc}") from exc
    except Exception as exc:  # PyOpenGL raises assorted errors when a library will not load
        raise OSMesaUnavailable(
            f"PyOpenGL could not load libOSMesa: {type(exc).__name__}: {exc}"
        ) from exc
    finally:
        if saved is None:
            os.environ.pop("PYOPENGL_PLATFORM", None)
        else:
            os.environ["PYOPENGL_PLATFORM"] = saved
    return gl, osmesa


class OSMesaContext:
    """An OSMesa OpenGL context (RGBA, 24-bit depth, compatibility profile), current after
    construction; render into framebuffer objects of any size (the context's own buffer is a
    token 16 x 16).

    Raises `OSMesaUnavailable` when OSMesa does not work here. `close` (or ``with``) frees it.
    """

    _BUFFER = 16

    def __init__(self) -> None:
        self.gl, self._osmesa = load_gl()
        ctx = self._osmesa.OSMesaCreateContextExt(self._osmesa.OSMESA_RGBA, 24, 0, 0, None)
        if not ctx:
            raise OSMesaUnavailable("OSMesaCreateContextExt returned no context")
        self._ctx: Any = ctx
        # PyOpenGL keeps a pointer to this buffer; it must live as long as the context.
        self._buffer = (ctypes.c_ubyte * (4 * self._BUFFER * self._BUFFER))()
        self.make_current()
        gl = self.gl
        self.info: dict[str, str] = {
            "vendor": _gl_string(gl, gl.GL_VENDOR),
            "renderer": _gl_string(gl, gl.GL_RENDERER),
            "version": _gl_string(gl, gl.GL_VERSION),
        }

    def make_current(self) -> None:
        """Make this context current on this thread."""
        if self._ctx is None:
            raise RuntimeError("this OSMesaContext is closed")
        ok = self._osmesa.OSMesaMakeCurrent(
            self._ctx, self._buffer, self.gl.GL_UNSIGNED_BYTE, self._BUFFER, self._BUFFER
        )
        if not ok:
            raise OSMesaUnavailable("OSMesaMakeCurrent failed")

    def close(self) -> None:
        """Destroy the context. Safe to call more than once."""
        ctx, self._ctx = self._ctx, None
        if ctx is not None:
            with contextlib.suppress(Exception):
                self._osmesa.OSMesaDestroyContext(ctx)

    def __enter__(self) -> OSMesaContext:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _gl_string(gl: ModuleType, name: int) -> str:
    value = gl.glGetString(name)
    return value.decode(errors="replace") if isinstance(value, bytes) else str(value)


@functools.lru_cache(maxsize=4)
def _probe(library: str) -> tuple[bool, str, tuple[tuple[str, str], ...]]:
    try:
        with OSMesaContext() as ctx:
            info = ctx.info
    except OSMesaUnavailable as exc:
        return False, str(exc), ()
    return True, f"OSMesa renders ({info['renderer']})", tuple(info.items())


def osmesa_status() -> tuple[bool, str]:
    """Whether OSMesa renders in this process, and the reason (tried once per library found;
    libOSMesa is looked for on every call)."""
    library = osmesa_library()
    if library is None:
        return False, f"libOSMesa was not found; {OSMESA_INSTALL_HINT}"
    ok, reason, _ = _probe(library)
    return ok, reason


def osmesa_info() -> dict[str, str] | None:
    """GL vendor, renderer and version strings of OSMesa here, or None when it does not work."""
    library = osmesa_library()
    if library is None:
        return None
    ok, _, info = _probe(library)
    return dict(info) if ok else None
