"""Offscreen rendering (EGL by default): the renderer every picture and video goes through, and
`omniq snapshot`'s still picture of the robot.

Replay settings (chosen for >= 60 frames/s at 640x480 on a CPU, Mesa llvmpipe): shadows off,
floor reflections off and no multisample anti-aliasing (``offsamples = 0``). What that costs in
looks: no soft shadow under the robot, no faint mirror image in the floor, and slightly jagged
edges on thin lines; colours, lighting and geometry are unchanged.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np

from omniq import gl
from omniq.errors import OmniqError
from omniq.files import atomic_path
from omniq.sim.physics import OmniPhysics

_FLAGS_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION)
_OFFSAMPLES = 0  # multisample anti-aliasing off: 2x faster on llvmpipe


def camera_id(model: mujoco.MjModel, camera: str | None) -> int:
    """Camera index for ``camera`` (-1: MuJoCo's default free camera for None)."""
    if camera is None:
        return -1
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
        names = [model.camera(i).name or f"#{i}" for i in range(model.ncam)]
        listed = ", ".join(names) if names else "none"
        raise OmniqError(
            f"unknown camera {camera!r}; the model's cameras: {listed} (or none for a free camera)"
        )
    return cam


def first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _gl_backend() -> str:
    """The GL backend mujoco picked (it reads MUJOCO_GL once, when first imported)."""
    wanted = os.environ.get("MUJOCO_GL", "")
    if gl.deferred():  # imported without GL, EGL loaded at the first context (omniq.gl)
        return f"MUJOCO_GL={gl.DEFERRED_BACKEND}"
    try:
        from mujoco.rendering.classic import gl_context

        used = getattr(gl_context, "_MUJOCO_GL", wanted)
    except ImportError:
        used = wanted
    if used != wanted.lower().strip():
        return (
            f"mujoco uses MUJOCO_GL={used or 'glfw'} because it was imported before MUJOCO_GL={wanted} "
            "was set; import omniq before mujoco"
        )
    return f"MUJOCO_GL={wanted or 'glfw'}"


class FrameRenderer:
    """The one offscreen MuJoCo renderer of omniq; a context manager.

    With `fast` (replays) shadows, reflections and anti-aliasing are off; without it (stills)
    the model's own visual settings are used.
    """

    def __init__(self, model: mujoco.MjModel, width: int, height: int, *, fast: bool = True) -> None:
        if width <= 0 or height <= 0:
            raise OmniqError(f"image size must be positive, got {width}x{height}")
        self.model = model
        renderer_cls = getattr(mujoco, "Renderer", None)
        if renderer_cls is None:
            raise OmniqError("mujoco's renderer is unavailable (its OpenGL bindings failed to import)")
        # The GL context takes its framebuffer size and MSAA from model.vis when it is made.
        glob, quality = model.vis.global_, model.vis.quality
        saved = (glob.offwidth, glob.offheight, quality.offsamples)
        glob.offwidth, glob.offheight = max(width, saved[0]), max(height, saved[1])
        if fast:
            quality.offsamples = _OFFSAMPLES
        try:
            self._renderer = renderer_cls(model, height=height, width=width)
        except Exception as e:  # noqa: BLE001 - ImportError, EGL/GL errors, mujoco.FatalError
            raise OmniqError(
                f"cannot create an offscreen OpenGL context (tried {_gl_backend()}): {first_line(e)}; "
                "install EGL (Debian/Ubuntu: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri) "
                "and use MUJOCO_GL=egl"
            ) from None
        finally:
            glob.offwidth, glob.offheight, quality.offsamples = saved
        for flag in _FLAGS_OFF if fast else ():
            self._renderer.scene.flags[flag] = False

    def render(
        self,
        data: mujoco.MjData,
        camera: str | None = "track",
        decorate: Callable[[mujoco.MjvScene], None] | None = None,
    ) -> np.ndarray:
        """An RGB uint8 (height, width, 3) image of ``data``'s positions.

        Recomputes ``data``'s position-dependent quantities first (``mj_fwdPosition``), so
        the image shows ``qpos``/``mocap_pos`` even right after ``mj_step``. ``decorate`` may
        add user geoms to the scene after it is updated (``omniq.logs.overlay``'s trail and targets).
        """
        cam = camera_id(self.model, camera)
        mujoco.mj_fwdPosition(self.model, data)
        self._renderer.update_scene(data, camera=cam)
        if decorate is not None:
            decorate(self._renderer.scene)
        return self._renderer.render()

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render_frame(
    model: mujoco.MjModel, data: mujoco.MjData, camera: str | None, width: int, height: int
) -> np.ndarray:
    """Render one frame of ``data`` with the replay's settings (see :class:`FrameRenderer`)."""
    camera_id(model, camera)
    with FrameRenderer(model, width, height) as renderer:
        return renderer.render(data, camera)


def snapshot(
    out: str | Path, camera: str = "track", width: int = 640, height: int = 480, model: str | None = None
) -> Path:
    """Render the robot at rest at the origin, target 1 m ahead-left, into a PNG file."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise OmniqError(f"snapshot output must be a .png file, got {out}")
    if width < 1 or height < 1:
        raise OmniqError(f"image size must be positive, got {width}x{height}")
    physics = OmniPhysics.load(model)
    mj_model, data = physics.model.ptr, physics.data.ptr
    camera_id(mj_model, camera)
    physics.place_robot(yaw=np.radians(20.0))
    physics.set_target_xy(np.array([0.8, 0.5]))
    physics.step(200)  # rollers settled on the floor
    with FrameRenderer(mj_model, width, height, fast=False) as renderer:
        pixels = renderer.render(data, camera)
    with atomic_path(out) as tmp:
        iio.imwrite(tmp, pixels)
    return out
