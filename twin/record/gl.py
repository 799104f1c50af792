"""Pick MuJoCo's OpenGL backend before mujoco is imported, for machines without a display.

MuJoCo reads ``MUJOCO_GL`` when it is imported. With a display (``DISPLAY`` or
``WAYLAND_DISPLAY`` set) its default (GLFW) works; without one, off-screen rendering needs EGL
(``libEGL``, Debian's ``libegl1 libegl-mesa0 libgl1-mesa-dri``) or OSMesa (``libosmesa6``). A
user's own ``MUJOCO_GL`` is always respected.
"""

from __future__ import annotations

import ctypes.util
import os


def choose_backend() -> str | None:
    """Set ``MUJOCO_GL`` to egl or osmesa when there is no display; return what is in force."""
    if "MUJOCO_GL" in os.environ:
        return os.environ["MUJOCO_GL"]
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = backend
            os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
    return None
