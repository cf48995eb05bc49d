"""An OpenGL context for ``render_mode="rgb_array"``, headless included.

MuJoCo picks its GL backend once, from ``MUJOCO_GL``, when ``mujoco`` is first imported: unset
on Linux it is GLFW, which needs a display. :func:`make_renderer` therefore leaves MuJoCo's own
choice alone except in one case: on Linux with ``MUJOCO_GL`` unset and no display (neither
``DISPLAY`` nor ``WAYLAND_DISPLAY``, read when the first renderer is made) it tries EGL, then
OSMesa, by itself, and raises :class:`RenderError` naming both and why each failed only when
neither works.

Why this works whatever was imported first: it sets no environment variable for MuJoCo to read
at import (``mujoco`` is imported by the plant long before anything renders); it hands the
backend's context class (``mujoco.egl.GLContext`` / ``mujoco.osmesa.GLContext``) to
``mujoco.Renderer`` for the construction of this one renderer (the class ``Renderer`` reads
from its ``gl_context`` module, put back at once; MuJoCo's default stays what it was for
everybody else, save a ``mujoco.Renderer`` another thread makes in that instant). PyOpenGL
fixes its own platform when it is first imported (from ``PYOPENGL_PLATFORM``, which
``mujoco.egl`` / ``mujoco.osmesa`` set if unset), and a failed attempt leaves its libraries in
the process, so each backend is first *probed* in a fresh interpreter (a tiny model rendered
with ``MUJOCO_GL`` set to it, about a second, once per process) and only a backend that works
there is set up here. A backend this process can no longer use (``PYOPENGL_PLATFORM`` set to
another, or PyOpenGL already loaded with another platform) is skipped with that reason. The
choice, or the failure, is kept for the process.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import threading
from typing import Any

from mjflex.errors import MjflexError

__all__ = ["RenderError", "HEADLESS_BACKENDS", "make_renderer", "headless"]

HEADLESS_BACKENDS = ("egl", "osmesa")  # tried in this order
_NAMES = {"egl": "EGL", "osmesa": "OSMesa"}
_PROBE_TIMEOUT = 60.0  # s
_PROBE = """
import sys
sys.path.append(sys.argv[1])  # this process's mujoco, if the child's own path lacks it
import mujoco
m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
r = mujoco.Renderer(m, 8, 8)
r.update_scene(mujoco.MjData(m))
frame = r.render()
r.close()
print("rendered", frame.shape)
"""

_LOCK = threading.Lock()
_chosen: str | None = None  # the backend that worked in this process
_failed: str | None = None  # why none did (the RenderError's text)


class RenderError(MjflexError, RuntimeError):
    """No OpenGL context can be made for ``render_mode="rgb_array"`` (the message says what
    was tried and how to fix it)."""


def headless() -> bool:
    """Whether the fallback applies: Linux, ``MUJOCO_GL`` unset (or empty), and no display
    (neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``).

    Returns
    -------
    bool
        True when :func:`make_renderer` tries EGL, then OSMesa, instead of MuJoCo's default.
    """
    env = os.environ
    return (sys.platform.startswith("linux") and not env.get("MUJOCO_GL")
            and not env.get("DISPLAY") and not env.get("WAYLAND_DISPLAY"))


def make_renderer(model: Any, height: int, width: int) -> Any:
    """A ``mujoco.Renderer`` of ``model`` at ``height`` x ``width`` px.

    Parameters
    ----------
    model : mujoco.MjModel
        The model to render.
    height, width : int
        The frame's size [px].

    Returns
    -------
    mujoco.Renderer
        With MuJoCo's own GL context, or, headless (:func:`headless`), with the first of
        :data:`HEADLESS_BACKENDS` that works.

    Raises
    ------
    RenderError
        No context could be made; the message names the backends tried and why each failed.
    """
    import mujoco

    if not headless():
        try:
            return mujoco.Renderer(model, height, width)
        except Exception as exc:  # noqa: BLE001 - MuJoCo/PyOpenGL raise several kinds
            gl = os.environ.get("MUJOCO_GL") or "unset"
            raise RenderError(
                f"render_mode='rgb_array' needs an OpenGL context and none could be made "
                f"(MUJOCO_GL={gl}: {type(exc).__name__}: {exc}). Headless, set "
                f"MUJOCO_GL=egl (GPU or Mesa EGL) or MUJOCO_GL=osmesa (software, needs "
                f"libOSMesa) before mujoco is imported; with a display, MUJOCO_GL=glfw"
            ) from exc
    global _chosen, _failed
    with _LOCK:
        if _chosen is not None:
            return _renderer_with(mujoco, _chosen, model, height, width)
        if _failed is not None:
            raise RenderError(_failed)
        reasons = []
        for backend in HEADLESS_BACKENDS:
            reason = _unusable_here(backend) or _probe(backend)
            if reason is None:
                try:
                    renderer = _renderer_with(mujoco, backend, model, height, width)
                except Exception as exc:  # noqa: BLE001 - as above
                    reason = f"worked in a fresh process but not here: {_text(exc)}"
                else:
                    _chosen = backend
                    return renderer
            reasons.append(f"{_NAMES[backend]}: {reason}")
        _failed = (
            "render_mode='rgb_array' needs an OpenGL context and none could be made "
            "(MUJOCO_GL=unset and no display, so mjflex tried "
            + "; ".join(reasons)
            + "). Install EGL (a GPU driver, or Mesa's: libegl1 libgl1-mesa-dri) or OSMesa "
            "(libosmesa6), or set MUJOCO_GL=egl or MUJOCO_GL=osmesa to a backend that works "
            "before mujoco is imported; with a display, MUJOCO_GL=glfw")
        raise RenderError(_failed)


def _text(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _unusable_here(backend: str) -> str | None:
    """Why this process can no longer use ``backend`` (PyOpenGL's platform is fixed at its
    first import), or None."""
    platform = os.environ.get("PYOPENGL_PLATFORM")
    if platform and platform.lower() != backend:
        return (f"PYOPENGL_PLATFORM={platform} in this process (mujoco.{backend} needs it "
                f"unset or {backend!r})")
    loaded = sys.modules.get("OpenGL.platform")
    kind = type(getattr(loaded, "PLATFORM", None)).__name__ if loaded is not None else None
    if kind is None:
        return None
    # PyOpenGL >= 3.1.9 serves EGL from its LinuxPlatform, older ones from EGLPlatform
    wrong = (kind != "OSMesaPlatform" if backend == "osmesa"
             else kind in ("OSMesaPlatform", "GLXPlatform"))
    if wrong:
        return (f"PyOpenGL is already loaded in this process with its {kind} (set "
                f"MUJOCO_GL={backend} before mujoco or OpenGL is imported)")
    return None


def _probe(backend: str) -> str | None:
    """Render a tiny model in a fresh interpreter with ``MUJOCO_GL=backend``: None if it
    worked, else why not (the child's last line of error)."""
    import mujoco

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MUJOCO_GL"] = backend
    site = os.path.dirname(os.path.dirname(mujoco.__file__))
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE, site], capture_output=True, text=True,
                             env=env, timeout=_PROBE_TIMEOUT, check=False)
    except subprocess.TimeoutExpired:
        return f"a test render in a fresh process took over {_PROBE_TIMEOUT:g} s"
    except OSError as exc:
        return f"a test render in a fresh process could not start ({_text(exc)})"
    if res.returncode == 0 and "rendered" in res.stdout:
        return None
    lines = [line.strip() for line in res.stderr.splitlines() if line.strip()]
    why = lines[-1] if lines else f"exit status {res.returncode}"
    if res.returncode < 0:
        why = f"the test process died of signal {-res.returncode} ({why})"
    return why[:400]


def _renderer_with(mujoco: Any, backend: str, model: Any, height: int, width: int) -> Any:
    """``mujoco.Renderer`` made with ``backend``'s GLContext (the class Renderer takes from
    its ``gl_context`` module, swapped for this construction only)."""
    context = importlib.import_module(f"mujoco.{backend}").GLContext
    module = getattr(sys.modules.get(mujoco.Renderer.__module__), "gl_context", None)
    if module is None or not hasattr(module, "GLContext"):
        raise RenderError(f"this mujoco ({mujoco.__version__}) takes its Renderer's GL context "
                          f"from nowhere mjflex can set: set MUJOCO_GL={backend} before mujoco "
                          f"is imported")
    default = module.GLContext
    module.GLContext = context
    try:
        return mujoco.Renderer(model, height, width)
    finally:
        module.GLContext = default
