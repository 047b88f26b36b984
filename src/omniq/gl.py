"""No GL library until something renders: mujoco's and dm_control's EGL backends, loaded on first use.

With ``MUJOCO_GL=egl`` (omniq's default) both mujoco (``mujoco.rendering.classic.gl_context``)
and dm_control (``dm_control._render``) load libEGL when they are imported, and with it Mesa's
libGLX, libGLdispatch and libLLVM, although a process that only simulates never renders. Mesa's
LLVM clashes with the LLVM that PyTorch's triton bundles (a segmentation fault), so a simulation
beside a deep-learning library must not load it.

`install` (called by ``import omniq``) puts an import hook in front of those two imports: while
they run, ``MUJOCO_GL`` reads ``disable``, so neither loads a GL library; afterwards the
variable is back as it was, and their EGL entry points (``mujoco.GLContext``, which
``mujoco.Renderer`` makes its context with, and dm_control's ``_render.Renderer``) are lazy
stand-ins that import the real EGL backend the first time a context is made. So the first render
of the process still gets EGL, and nothing else changes. Any other ``MUJOCO_GL`` (``osmesa``,
``glfw``, ``disable``) is left to mujoco and dm_control as it is. A process that imported mujoco
before omniq has already loaded its backend: import omniq first.

This module imports neither mujoco nor dm_control at import time (``omniq --help`` stays fast).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import os
import sys
from types import ModuleType
from typing import Any

DEFERRED_BACKEND = "egl"  # the backend whose libraries wait for the first render
_MODULES = ("mujoco", "dm_control._render")  # the imports that pick and load the GL backend
_deferred: set[str] = set()  # those of _MODULES imported with their GL library deferred


def wanted_backend() -> str:
    """``MUJOCO_GL`` as mujoco reads it (lower case, stripped; "" when unset)."""
    return os.environ.get("MUJOCO_GL", "").strip().lower()


def deferred() -> bool:
    """Whether mujoco was imported with its EGL library deferred to the first render."""
    return "mujoco" in _deferred


class _LazyEGLContext:
    """``mujoco.GLContext`` until the first context is made: then mujoco's EGL `GLContext`."""

    def __new__(cls, max_width: int, max_height: int) -> Any:
        from mujoco.egl import GLContext  # loads libEGL (and Mesa's LLVM) now

        _install_mujoco_context(GLContext)
        return GLContext(max_width, max_height)


def _install_mujoco_context(context: type) -> None:
    """Make `context` the class mujoco's renderer makes its GL context with."""
    for name in ("mujoco.rendering.classic.gl_context", "mujoco.rendering.classic.renderer", "mujoco"):
        module = sys.modules.get(name)
        if module is not None:
            module.GLContext = context


def _lazy_dm_control_renderer(*args: Any, **kwargs: Any) -> Any:
    """dm_control's ``_render.Renderer`` until the first context is made: then its EGL context."""
    from dm_control import _render
    from dm_control._render.pyopengl.egl_renderer import EGLContext  # loads libEGL now

    _render.Renderer = EGLContext
    return EGLContext(*args, **kwargs)


def _after_import(name: str, module: ModuleType) -> None:
    """Give the module imported without GL its lazy EGL entry point."""
    if name == "mujoco":
        _install_mujoco_context(_LazyEGLContext)
    else:
        module.BACKEND = DEFERRED_BACKEND
        module.USING_GPU = True  # what dm_control says of EGL
        module.Renderer = _lazy_dm_control_renderer
    _deferred.add(name)


class _HeadlessLoader(importlib.abc.Loader):
    """Runs the real loader with ``MUJOCO_GL=disable``, then restores it and installs the lazy backend."""

    def __init__(self, loader: importlib.abc.Loader) -> None:
        self._loader = loader

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self._loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        saved = os.environ.get("MUJOCO_GL")
        os.environ["MUJOCO_GL"] = "disable"
        try:
            self._loader.exec_module(module)
        finally:
            if saved is None:
                os.environ.pop("MUJOCO_GL", None)
            else:
                os.environ["MUJOCO_GL"] = saved
            module.__loader__ = self._loader  # nothing keeps this wrapper
            if module.__spec__ is not None:
                module.__spec__.loader = self._loader
        _after_import(module.__name__, module)


class _DeferGL(importlib.abc.MetaPathFinder):
    """Finds mujoco and dm_control._render as the other finders do, to load them without GL."""

    def find_spec(self, fullname: str, path: Any, target: ModuleType | None = None) -> Any:
        if fullname not in _MODULES or wanted_backend() != DEFERRED_BACKEND:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(fullname, path, target)
            if spec is not None:
                break
        else:
            return None
        if spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = _HeadlessLoader(spec.loader)
        return spec


def install() -> None:
    """Defer the EGL libraries of mujoco and dm_control to the first render (see the module docstring).
    Does nothing for a module already imported, or twice."""
    if not any(isinstance(finder, _DeferGL) for finder in sys.meta_path):
        sys.meta_path.insert(0, _DeferGL())


def load_now() -> None:
    """Load the deferred EGL backend now, if mujoco's was deferred (a command that renders checks it
    before any work); ImportError or another exception if it cannot load."""
    import mujoco  # noqa: F401 - through the hook: deferred or not

    if deferred():
        from mujoco.egl import GLContext

        _install_mujoco_context(GLContext)
