"""Whether PyBullet's EGL renderer plugin works here (`egl_status`), and silencing what it
prints.

The plugin ends the whole process (``exit(1)``, "failed to EGL with glad.") when it finds no
usable EGL, so it is first tried in a child process on the camera video's scene (`egl_status`,
once per process and environment); only if that child renders is the plugin loaded in this
one. Without a GPU it runs on Mesa's software rasteriser (llvmpipe) when Debian's libegl1,
libegl-mesa0 and libgl1-mesa-dri are installed.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import importlib.util
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from coverage_policies.domain import Domain

#: Seconds the EGL probe may take before it counts as failed.
EGL_PROBE_TIMEOUT = 120.0

EGL_PLUGIN_MODULE = "eglRenderer"
EGL_PLUGIN_NAME = "_eglRendererPlugin"
# Environment variables that decide whether EGL works; the probe is repeated if they change.
_EGL_ENV = (
    "__EGL_VENDOR_LIBRARY_FILENAMES",
    "__EGL_VENDOR_LIBRARY_DIRS",
    "EGL_PLATFORM",
    "LD_LIBRARY_PATH",
    "LIBGL_ALWAYS_SOFTWARE",
    "GALLIUM_DRIVER",
)
_PROBE_OK = "EGL_PROBE_OK"
# Set in the probe's child: the scene it renders asks for the GL strings, and a probe from
# inside the probe would start a child of its own, and so on without end.
_IN_PROBE_ENV = "ROBOTARIUM_SIM_EGL_PROBE"
_PROBE_SCRIPT = (
    "from robotarium_experiments.video.egl import _egl_self_test\n"
    "_egl_self_test()\n"
    f"print({_PROBE_OK!r})\n"
)


def egl_plugin_path() -> str | None:
    spec = importlib.util.find_spec(EGL_PLUGIN_MODULE)
    return None if spec is None or spec.origin is None else spec.origin


def _gl_strings(output: str) -> tuple[tuple[str, str], ...]:
    """The ``GL_VENDOR=...``, ``GL_RENDERER=...`` and ``GL_VERSION=...`` lines the plugin
    prints as it loads, as ``(("vendor", ...), ...)``."""
    found = {}
    for line in output.splitlines():
        key, sep, value = line.strip().partition("=")
        if sep and key in ("GL_VENDOR", "GL_RENDERER", "GL_VERSION"):
            found.setdefault(key[3:].lower(), value.strip())
    return tuple(found.items())


@functools.lru_cache(maxsize=8)
def _probe_egl(
    env_key: tuple[tuple[str, str | None], ...],
) -> tuple[bool, str, tuple[tuple[str, str], ...]]:
    # The child must import this package even from a checkout that is not installed.
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    env[_IN_PROBE_ENV] = "1"
    try:
        result = subprocess.run(
            [sys.executable, "-c", _PROBE_SCRIPT],
            capture_output=True,
            text=True,
            timeout=EGL_PROBE_TIMEOUT,
            check=False,
            env=env,
        )
    except subprocess.TimeoutExpired:
        return False, f"the EGL test did not finish in {EGL_PROBE_TIMEOUT:.0f} s", ()
    except OSError as exc:
        return False, f"the EGL test could not start: {exc}", ()
    if result.returncode == 0 and _PROBE_OK in result.stdout:
        return True, "the EGL plugin renders", _gl_strings(result.stdout)
    lines = [line.strip() for line in (result.stdout + "\n" + result.stderr).splitlines()]
    said = [line for line in lines if line and not line.startswith("pybullet build time")]
    detail = said[-1] if said else "no message"
    return (
        False,
        f"the EGL plugin failed in a test process (exit code {result.returncode}: {detail})",
        (),
    )


def egl_status() -> tuple[bool, str]:
    """Whether PyBullet's EGL renderer plugin works on this machine, and the reason.

    Tried once per process (and per setting of the EGL-related environment variables) by
    rendering a small scene in a child process, because the plugin ends the whole process when
    EGL is missing, and crashes on some scenes.
    """
    if egl_plugin_path() is None:
        return False, f"this pybullet has no {EGL_PLUGIN_MODULE} plugin"
    if os.environ.get(_IN_PROBE_ENV):
        return True, "this is the EGL test process"
    ok, reason, _ = _probe_egl(_env_key())
    return ok, reason


def egl_info() -> dict[str, str] | None:
    """GL vendor, renderer and version strings the EGL plugin reported in `egl_status`'s test,
    or None when EGL does not work here."""
    if egl_plugin_path() is None or os.environ.get(_IN_PROBE_ENV):
        return None
    ok, _, info = _probe_egl(_env_key())
    return dict(info) if ok else None


def _env_key() -> tuple[tuple[str, str | None], ...]:
    return tuple((name, os.environ.get(name)) for name in _EGL_ENV)


def _egl_self_test() -> None:
    """The child process of `egl_status`: a small frame of the real scene through EGL."""
    # Here, not at the top: the camera module uses this one.
    from robotarium_experiments.video.camera import CameraScene

    scene = CameraScene(Domain(), 2, (64, 40), renderer="egl", quiet=False)  # let it say why
    try:
        rgb = scene.render(np.array([[-0.5, 0.0], [0.5, 0.0]]), np.zeros(2))
    finally:
        scene.close()
    if rgb.shape != (40, 64, 4):
        raise SystemExit(f"EGL frame has shape {rgb.shape}, expected (40, 64, 4)")
    if np.all(rgb == rgb[0, 0]):
        raise SystemExit("EGL frame is blank (one colour)")


@contextlib.contextmanager
def quiet_fds(*fds: int) -> Iterator[None]:
    """Silence C-level writes to the file descriptors ``fds`` (the EGL plugin prints its GL
    details to stdout and stderr)."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError, AttributeError):
            stream.flush()
    saved: list[tuple[int, int]] = []
    try:
        with open(os.devnull, "w") as null:
            for fd in fds:
                try:
                    saved.append((fd, os.dup(fd)))
                except OSError:  # not open: nothing to silence
                    continue
                os.dup2(null.fileno(), fd)
        yield
    finally:
        _flush_c_stdio()  # C's buffered printf output goes to /dev/null, not out later
        for fd, copy in reversed(saved):
            os.dup2(copy, fd)
            os.close(copy)


def _flush_c_stdio() -> None:
    with contextlib.suppress(OSError, AttributeError, TypeError):
        ctypes.CDLL(None).fflush(None)
