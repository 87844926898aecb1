"""Where the robot models (GRITSbot, GTernal) live.

The URDFs ship inside the package as ``robotarium_sim.assets.urdf`` (the repository's
``assets/urdf`` directory), so they are found through :mod:`importlib.resources` from a checkout,
an editable install and a wheel alike.
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path

#: Package that holds the URDF files.
URDF_PACKAGE = "robotarium_sim.assets.urdf"
#: File name of the GRITSbot model inside :data:`URDF_PACKAGE`.
GRITSBOT_URDF = "gritsbot.urdf"
#: File name of V2.0.0's GTernal model inside :data:`URDF_PACKAGE`.
GTERNAL_URDF = "gternal.urdf"

_files = contextlib.ExitStack()
atexit.register(_files.close)
_cache: dict[str, Path] = {}


def urdf_path(name: str) -> Path:
    """Return a real file-system path of the URDF ``name`` in :data:`URDF_PACKAGE`.

    Resources inside a zip are extracted to a temporary file that lives until the interpreter
    exits; plain directories are used in place.

    Raises
    ------
    FileNotFoundError
        If ``name`` is not one of the shipped model files.
    """
    cached = _cache.get(name)
    if cached is not None:
        return cached
    resource = resources.files(URDF_PACKAGE).joinpath(name)
    if not resource.is_file():
        raise FileNotFoundError(f"urdf name {name!r}: no such file in package {URDF_PACKAGE}")
    path = Path(_files.enter_context(resources.as_file(resource)))
    _cache[name] = path
    return path


def gritsbot_urdf() -> str:
    """Path of the GRITSbot URDF as a string, ready for ``pybullet.loadURDF``."""
    return str(urdf_path(GRITSBOT_URDF))


def gternal_urdf() -> str:
    """Path of the GTernal URDF as a string, ready for ``pybullet.loadURDF``."""
    return str(urdf_path(GTERNAL_URDF))
