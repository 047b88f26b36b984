"""A still picture of the robot model, rendered offscreen (EGL by default)."""

from __future__ import annotations

import os
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np

from omniq.errors import OmniqError
from omniq.robot import OmniPhysics


def snapshot(out: str | Path, camera: str = "track", width: int = 640, height: int = 480,
             model: str | None = None) -> Path:
    """Render the robot at rest at the origin, target 1 m ahead-left, into a PNG file."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise OmniqError(f"snapshot output must be a .png file, got {out}")
    if width < 1 or height < 1:
        raise OmniqError(f"image size must be positive, got {width}x{height}")
    physics = OmniPhysics.load(model)
    mj_model, data = physics.model.ptr, physics.data.ptr
    if mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
        names = ", ".join(mj_model.camera(i).name for i in range(mj_model.ncam))
        raise OmniqError(f"unknown camera {camera!r}; the model has: {names}")
    physics.place_robot(yaw=np.radians(20.0))
    physics.set_target_xy(np.array([0.8, 0.5]))
    physics.step(200)  # rollers settled on the floor
    mujoco.mj_forward(mj_model, data)
    glob = mj_model.vis.global_  # the offscreen framebuffer must hold the image
    glob.offwidth, glob.offheight = max(width, glob.offwidth), max(height, glob.offheight)
    try:
        renderer = mujoco.Renderer(mj_model, height=height, width=width)
    except Exception as exc:  # the GL backends raise assorted types
        backend = os.environ.get("MUJOCO_GL", "default")
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise OmniqError(f"offscreen rendering with MUJOCO_GL={backend} is not available: {first}") from None
    with renderer:
        renderer.update_scene(data, camera=camera)
        pixels = renderer.render()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp.png")
    iio.imwrite(tmp, pixels)
    tmp.replace(out)
    return out
