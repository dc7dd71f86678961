"""Headless rendering: pick an OpenGL backend for MuJoCo when the user has not.

Gymnasium's MuJoCo renderer reads ``MUJOCO_GL`` when it opens its first viewer and, when the
variable is unset, tries GLFW first. Without a display GLFW gives no usable context and the
first ``render()`` ends in ``mujoco.FatalError: an OpenGL platform library has not been
loaded``. So, at import, c2envs sets ``MUJOCO_GL`` on Linux when it is unset and there is no
display (``DISPLAY`` / ``WAYLAND_DISPLAY``): ``egl`` if ``libEGL`` is installed, else
``osmesa`` if ``libOSMesa`` is (a ``PYOPENGL_PLATFORM`` the user set is honoured: MuJoCo's
EGL backend refuses another one). A value the user set is never changed. ``render_mode=
"human"`` opens a window, which needs a display: without one the MuJoCo envs refuse it at
construction (GLFW would abort the whole process).
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from collections.abc import Callable, Mapping

# MUJOCO_GL value -> the shared library it loads (as ctypes.util.find_library names it).
HEADLESS_BACKENDS = {"egl": "EGL", "osmesa": "OSMesa"}


def has_display(environ: Mapping[str, str], platform: str) -> bool:
    """Whether a window (GLFW) can open: always off Linux, else with an X or Wayland display."""
    if not platform.startswith("linux"):
        return True  # macOS and Windows render through their own window systems
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def choose_gl_backend(
    environ: Mapping[str, str], platform: str, library_exists: Callable[[str], bool]
) -> str | None:
    """The ``MUJOCO_GL`` value to set, or ``None`` to leave the environment as it is.

    Args:
        environ: the process environment (``os.environ``).
        platform: ``sys.platform``.
        library_exists: whether a shared library (``"EGL"``, ``"OSMesa"``) can be loaded.
    """
    if environ.get("MUJOCO_GL") or has_display(environ, platform):
        return None
    candidates = list(HEADLESS_BACKENDS)
    pyopengl = environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if pyopengl:
        candidates = [name for name in candidates if name == pyopengl]
    for name in candidates:
        if library_exists(HEADLESS_BACKENDS[name]):
            return name
    return None


def set_default_gl_backend() -> str | None:
    """Set ``MUJOCO_GL`` as :func:`choose_gl_backend` says; return the value set, if any."""
    backend = choose_gl_backend(
        os.environ, sys.platform, lambda name: ctypes.util.find_library(name) is not None
    )
    if backend is not None:
        os.environ["MUJOCO_GL"] = backend
    return backend


def check_render_mode(render_mode: str | None) -> None:
    """Refuse ``render_mode="human"`` where no window can open, with the way out."""
    if render_mode == "human" and not has_display(os.environ, sys.platform):
        raise ValueError(
            "render_mode='human' opens a window and needs a display (DISPLAY and "
            "WAYLAND_DISPLAY are unset); use render_mode='rgb_array' headless"
        )
