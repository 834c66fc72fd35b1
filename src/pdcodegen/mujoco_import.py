"""The one place pdcodegen imports MuJoCo: its OpenGL backend is fixed when it is imported.

MuJoCo's Python package picks its rendering backend from `MUJOCO_GL` at import time and
defaults to GLFW, which needs a display. A command-line tool renders offscreen, so unless the
user chose a backend, pdcodegen picks EGL (headless Mesa or a GPU driver), else OSMesa, where
their libraries are installed (Debian: libegl1 / libosmesa6, installed by .ci/run).
"""

from __future__ import annotations

import ctypes.util
import os


def offscreen_backend() -> str | None:
    """The backend MuJoCo will render with: the user's `MUJOCO_GL`, else egl or osmesa where
    installed, else None (no offscreen rendering here)."""
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            return backend
    return None


def import_mujoco():
    """`mujoco`, imported with an offscreen backend chosen (see the module docstring)."""
    backend = offscreen_backend()
    if backend and "MUJOCO_GL" not in os.environ:
        os.environ["MUJOCO_GL"] = backend
        if backend == "osmesa":
            os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
    import mujoco

    return mujoco
