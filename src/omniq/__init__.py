"""omniq: Q-learning with fuzzified states and weighted actions on a three-omniwheel robot."""

import os

# Offscreen rendering by default (headless machines); a user may still choose another backend.
os.environ.setdefault("MUJOCO_GL", "egl")

from omniq import gl as _gl  # noqa: E402

_gl.install()  # with egl: no GL library until the first render (omniq.gl)

from omniq.version import __version__ as __version__  # noqa: E402


def __getattr__(name: str):
    """`omniq.make_env` without importing dm_control at `import omniq` time."""
    if name == "make_env":
        from omniq.task.env import make_env

        return make_env
    raise AttributeError(f"module 'omniq' has no attribute {name!r}")
