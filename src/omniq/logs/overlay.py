"""Videos that explain themselves: trail, numbered targets and a text overlay on replayed logs.

Drawn into the 3D scene (MuJoCo user geoms added after ``mjv_updateScene``):

- the trail: the path travelled so far, a blue line on the floor;
- every target of the episode, a disc on the floor: the current one large and yellow (under
  the task's red marker), reached ones dimmed green, missed ones dimmed red, those still to come
  violet; each with its number beside it.

Drawn onto the image (text rasterised by matplotlib's FreeType, blended with numpy): the run
(method, seed, test set), the simulated time, target k of n, the speed, and the dominant state
and action of the current control step, named by the log's metadata (``state_names``,
``action_names``), where the log has ``/state`` records.

`render_video` writes one log, or two side by side (time-aligned: the shorter one holds its
last frame), each panel labelled. Everything comes from the logs; nothing here imports the
learners (`omniq.logs` imports `omniq.sim` only).
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from pathlib import Path

import mujoco
import numpy as np

from omniq.errors import OmniqError
from omniq.logs.reader import EpisodeLog
from omniq.logs.replay import _check_timing, _model, frame_count, write_video
from omniq.logs.story import EpisodeStory, episode_targets
from omniq.logs.textdraw import TextPainter
from omniq.sim.rendering import FrameRenderer, camera_id

__all__ = [
    "EpisodeStory",
    "annotated_frames",
    "decorate_scene",
    "draw_overlay",
    "episode_targets",
    "project",
    "render_video",
    "side_by_side_frames",
]

_Z = 0.0015  # height of floor markers (above the floor, below the task's target disc)

_TRAIL_RADIUS = 0.01  # m, at least
_TRAIL_PIXELS = 4  # the trail is at least this wide in the image
_TRAIL = (0.10, 0.35, 0.95, 1.0)
_STYLE = {  # target status -> (disc radius m, geom rgba, text rgb)
    "current": (0.13, (1.00, 0.80, 0.00, 0.75), (1.00, 0.85, 0.10)),
    "reached": (0.08, (0.20, 0.65, 0.30, 0.50), (0.55, 0.95, 0.55)),
    "missed": (0.08, (0.75, 0.20, 0.20, 0.50), (1.00, 0.55, 0.55)),
    "future": (0.08, (0.55, 0.35, 0.90, 0.60), (0.85, 0.75, 1.00)),
}


# --------------------------------------------------------------------------- 3D markers


def _add_geom(scene: mujoco.MjvScene) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    geom = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return geom


def _metres_per_pixel(scene: mujoco.MjvScene, point: np.ndarray, height: int) -> float:
    """Size of one image pixel at ``point`` (perspective camera; the frustum height otherwise)."""
    cam = scene.camera[0]
    extent = cam.frustum_top - cam.frustum_bottom
    if cam.orthographic:
        return extent / height
    return extent / cam.frustum_near * float(np.linalg.norm(point - np.array(cam.pos))) / height


def decorate_scene(scene: mujoco.MjvScene, story: EpisodeStory, t: float, height: int = 480) -> None:
    """Add the trail and the target discs at sim time ``t`` to an updated scene (for an image
    ``height`` pixels high: the trail is at least _TRAIL_PIXELS wide there)."""
    i = story.frame_index(t)
    robot = np.array([*story.log.base_poses[i, :2], 0.0])
    trail_radius = max(_TRAIL_RADIUS, 0.5 * _TRAIL_PIXELS * _metres_per_pixel(scene, robot, height))
    shown = story.times[i]
    eye = np.eye(3).ravel()
    for target in story.targets:
        radius, rgba, _ = _STYLE[target.status(shown)]
        geom = _add_geom(scene)
        if geom is None:
            return
        mujoco.mjv_initGeom(
            geom,
            mujoco.mjtGeom.mjGEOM_CYLINDER,
            np.array([radius, radius, _Z]),
            np.array([*target.position, _Z]),
            eye,
            np.array(rgba, dtype=np.float32),
        )
        geom.size[2] = _Z  # mjv_initGeom makes a cylinder as long as it is wide
    points = story.trail(i)
    moved = np.any(points[1:] != points[:-1], axis=1)  # the robot can stand on its last trail point
    for a, b in zip(points[:-1][moved], points[1:][moved]):
        geom = _add_geom(scene)
        if geom is None:
            return
        mujoco.mjv_initGeom(
            geom,
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            np.zeros(3),
            np.zeros(3),
            eye,
            np.array(_TRAIL, dtype=np.float32),
        )
        mujoco.mjv_connector(
            geom, mujoco.mjtGeom.mjGEOM_CAPSULE, trail_radius, np.array([*a, 2 * _Z]), np.array([*b, 2 * _Z])
        )
        geom.emission, geom.specular = 0.7, 0.0  # evenly coloured, no glints


def project(scene: mujoco.MjvScene, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Pixel (u, v) of world points (k, 3) in the image of ``scene``'s camera; NaN behind it."""
    cam = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])
    pos, forward, up = np.array(cam.pos), np.array(cam.forward), np.array(cam.up)
    right = np.cross(forward, up)
    v = np.atleast_2d(points) - pos
    x, y, z = v @ right, v @ up, v @ forward
    bottom, top = cam.frustum_bottom, cam.frustum_top
    half_w = cam.frustum_width or 0.5 * (top - bottom) * width / height
    if not cam.orthographic:
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = (
                np.where(z > 0, x * cam.frustum_near / z, np.nan),
                np.where(z > 0, y * cam.frustum_near / z, np.nan),
            )
    u = (x - (cam.frustum_center - half_w)) / (2 * half_w) * width
    return np.stack([u, (top - y) / (top - bottom) * height], axis=1)


def draw_overlay(
    image: np.ndarray,
    scene: mujoco.MjvScene,
    story: EpisodeStory,
    t: float,
    painter: TextPainter,
    *,
    text: bool = True,
    label: bool = True,
) -> np.ndarray:
    """The text block (``text``; only the label line with ``label`` alone), then the target numbers beside
    their discs (on top, so the block never hides one), onto ``image`` in place."""
    height, width = image.shape[:2]
    shown = story.times[story.frame_index(t)]
    if text or label:
        lines = story.lines(t, label=label)
        if not text:
            lines = lines[:1]
        margin = max(2, painter.size // 3)
        block = painter.block(image, lines, margin, margin)
    else:
        block = (0, 0, 0, 0)
    if story.targets:
        points = np.array([[*target.position, 0.0] for target in story.targets])
        pixels = project(scene, points, width, height)
        small = max(1, painter.size // 3)
        for k, (target, (u, v)) in enumerate(zip(story.targets, pixels), start=1):
            if np.isfinite(u) and np.isfinite(v):
                _, _, colour = _STYLE[target.status(shown)]
                number = str(k)
                x, y = int(u) + small + 2, int(v) - painter.line_height
                if x < block[2] and y < block[3]:  # under the text block: below the disc instead
                    y = max(int(v) + small, block[3])
                painter.box(image, x - 1, y, painter.width(number) + 2, painter.line_height, 0.45)
                painter.draw(image, number, x, y, colour)
    return image


# --------------------------------------------------------------------------- frames and videos


def _font_size(height: int) -> int:
    return max(9, round(height / 24))


def annotated_frames(
    log: EpisodeLog,
    times: np.ndarray,
    *,
    camera: str | None = "track",
    width: int = 640,
    height: int = 480,
    text: bool = True,
    label: str | None = None,
    show_label: bool = True,
) -> Iterator[np.ndarray]:
    """Frames of ``log`` at video times ``times`` (s after its first frame; after its end the last
    frame holds), with trail, targets and (``text``) the text overlay."""
    story = EpisodeStory(log, label)
    model = _model(log)
    camera_id(model, camera)
    data = mujoco.MjData(model)
    target = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "target")
    mocap = int(model.body_mocapid[target]) if target >= 0 else -1
    painter = TextPainter(_font_size(height))
    scenes: list[mujoco.MjvScene] = []  # the scene of the frame being drawn, for `project`

    def decorate(scene: mujoco.MjvScene, t: float) -> None:
        decorate_scene(scene, story, t, height)
        scenes.append(scene)

    with FrameRenderer(model, width, height) as renderer:
        for tau in times:
            t = float(story.times[0] + tau)
            i = story.frame_index(t)
            data.qpos[:] = log.qpos[i]
            data.time = story.times[i]
            if mocap >= 0 and np.all(np.isfinite(log.targets[i])):
                data.mocap_pos[mocap, :2] = log.targets[i]
            scenes.clear()
            image = renderer.render(data, camera, functools.partial(decorate, t=t)).copy()
            yield draw_overlay(image, scenes[0], story, t, painter, text=text, label=show_label)


def _video_times(logs: Sequence[EpisodeLog], fps: float, speed: float) -> np.ndarray:
    n = max(frame_count(log, fps, speed) for log in logs)
    return np.arange(n) * (speed / fps)


def side_by_side_frames(
    logs: Sequence[EpisodeLog],
    times: np.ndarray,
    *,
    labels: Sequence[str | None],
    camera: str | None,
    width: int,
    height: int,
    text: bool,
) -> Iterator[np.ndarray]:
    """Two (or more) logs' annotated frames next to each other, each panel labelled, time-aligned."""
    streams = [
        annotated_frames(log, times, camera=camera, width=width, height=height, text=text, label=label)
        for log, label in zip(logs, labels)
    ]
    try:
        for panels in zip(*streams):
            for panel in panels[:-1]:
                panel[:, -1] = 255  # a thin white divider
            yield np.concatenate(panels, axis=1)
    finally:
        for stream in streams:
            stream.close()


def render_video(
    logs: Sequence[EpisodeLog],
    out: str | Path,
    *,
    camera: str | None = "track",
    fps: float = 30,
    width: int = 640,
    height: int = 480,
    speed: float = 1.0,
    text: bool = True,
    labels: Sequence[str] | None = None,
    progress: bool = True,
) -> int:
    """Annotated video of one log, or of two side by side (each panel ``width`` x ``height``);
    returns the number of frames written."""
    _check_timing(fps, speed)
    if not 1 <= len(logs) <= 2:
        raise OmniqError(f"--video takes one log, or two side by side; got {len(logs)}")
    if labels is not None and len(labels) != len(logs):
        raise OmniqError(f"{len(labels)} labels for {len(logs)} logs")
    if width % 2 or height % 2:
        raise OmniqError(f"H.264 needs an even width and height, got {width}x{height}")
    for log in logs:
        if not len(log.frame_times):
            raise OmniqError(f"{log.path or 'a log'} has no physics frames to replay")
    times = _video_times(logs, fps, speed)
    names = list(labels) if labels is not None else [None] * len(logs)
    if len(logs) == 1:
        frames = annotated_frames(
            logs[0],
            times,
            camera=camera,
            width=width,
            height=height,
            text=text,
            label=names[0],
            show_label=text,
        )
    else:
        frames = side_by_side_frames(
            logs, times, labels=names, camera=camera, width=width, height=height, text=text
        )
    return write_video(frames, out, fps=fps, total=len(times), progress=progress)
