"""omniq: Q-learning with fuzzified states and weighted actions on a three-omniwheel robot."""

import os

# Offscreen rendering by default (headless machines); a user may still choose another backend.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
