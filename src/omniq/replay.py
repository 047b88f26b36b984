"""Replay of episode logs: MuJoCo-rendered videos and trajectory plots (paper Figs. 3, 4).

Everything is rebuilt from the log alone: the model from its ``model.xml`` attachment, the
robot from the logged ``qpos``, the target marker from the logged target position.

Render settings (chosen for >= 60 frames/s at 640x480 on a CPU, Mesa llvmpipe): shadows
off, floor reflections off and no multisample anti-aliasing (``offsamples = 0``). What that
costs in looks: no soft shadow under the robot, no faint mirror image in the floor, and
slightly jagged edges on thin lines (arena outline, checker edges); colours, lighting and
geometry are unchanged.
"""

from __future__ import annotations

import itertools
import math
import os
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path

import mujoco
import numpy as np

from omniq.errors import OmniqError
from omniq.mcaplog import EpisodeLog

__all__ = ["FrameRenderer", "frame_count", "iter_frames", "plot_trajectories", "render_frame", "render_video"]

_FLAGS_OFF = (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION)
_OFFSAMPLES = 0  # multisample anti-aliasing off: 2x faster on llvmpipe
_TIME_TOLERANCE = 1e-6  # s; a logged frame this close after a video frame's time counts as <= it


def _camera_id(model: mujoco.MjModel, camera: str | None) -> int:
    """Camera index for ``camera`` (-1: MuJoCo's default free camera for None)."""
    if camera is None:
        return -1
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cam < 0:
        names = [model.camera(i).name or f"#{i}" for i in range(model.ncam)]
        listed = ", ".join(names) if names else "none"
        raise OmniqError(f"unknown camera {camera!r}; the model's cameras: {listed} (or none for a free camera)")
    return cam


def _first_line(e: BaseException) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


def _gl_backend() -> str:
    """The GL backend mujoco picked (it reads MUJOCO_GL once, when first imported)."""
    wanted = os.environ.get("MUJOCO_GL", "")
    try:
        from mujoco.rendering.classic import gl_context

        used = getattr(gl_context, "_MUJOCO_GL", wanted)
    except ImportError:
        used = wanted
    if used != wanted.lower().strip():
        return (f"mujoco uses MUJOCO_GL={used or 'glfw'} because it was imported before MUJOCO_GL={wanted} "
                "was set; import omniq before mujoco")
    return f"MUJOCO_GL={wanted or 'glfw'}"


class FrameRenderer:
    """An offscreen MuJoCo renderer with omniq's fast replay settings; a context manager."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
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
        quality.offsamples = _OFFSAMPLES
        try:
            self._renderer = renderer_cls(model, height=height, width=width)
        except Exception as e:  # noqa: BLE001 - ImportError, EGL/GL errors, mujoco.FatalError
            raise OmniqError(f"cannot create an offscreen OpenGL context ({_gl_backend()}): {_first_line(e)}; "
                             "a headless machine needs EGL (Mesa or NVIDIA), or try MUJOCO_GL=osmesa") from None
        finally:
            glob.offwidth, glob.offheight, quality.offsamples = saved
        for flag in _FLAGS_OFF:
            self._renderer.scene.flags[flag] = False

    def render(self, data: mujoco.MjData, camera: str | None = "track") -> np.ndarray:
        """An RGB uint8 (height, width, 3) image of ``data``'s positions.

        Recomputes ``data``'s position-dependent quantities first (``mj_fwdPosition``), so
        the image shows ``qpos``/``mocap_pos`` even right after ``mj_step``.
        """
        cam = _camera_id(self.model, camera)
        mujoco.mj_fwdPosition(self.model, data)
        self._renderer.update_scene(data, camera=cam)
        return self._renderer.render()

    def close(self) -> None:
        """Free the GL context."""
        self._renderer.close()

    def __enter__(self) -> FrameRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render_frame(model: mujoco.MjModel, data: mujoco.MjData, camera: str | None, width: int, height: int) -> np.ndarray:
    """Render one frame of ``data`` with the replay's settings (see :class:`FrameRenderer`)."""
    _camera_id(model, camera)
    with FrameRenderer(model, width, height) as renderer:
        return renderer.render(data, camera)


def _model(log: EpisodeLog) -> mujoco.MjModel:
    try:
        model = mujoco.MjModel.from_xml_string(log.model_xml)
    except ValueError as e:
        raise OmniqError(f"cannot rebuild the model from the log's model.xml: {_first_line(e)}") from None
    if len(log.frame_times) and log.qpos.shape[1] != model.nq:
        raise OmniqError(f"the log's qpos has {log.qpos.shape[1]} entries but its model has nq={model.nq}")
    return model


def _check_timing(fps: float, speed: float) -> None:
    if not fps > 0 or not speed > 0:
        raise OmniqError(f"fps and speed must be positive (got fps={fps}, speed={speed})")


def frame_count(log: EpisodeLog, fps: float = 30, speed: float = 1.0) -> int:
    """Video frames for ``log``: one every ``speed / fps`` s of sim time, both ends included."""
    _check_timing(fps, speed)
    if not len(log.frame_times):
        return 0
    return int(math.floor(log.duration * fps / speed + 1e-9)) + 1


def _frame_indices(log: EpisodeLog, fps: float, speed: float) -> np.ndarray:
    """For each video frame, the last logged physics frame at or before its time."""
    times = log.frame_times[0] + np.arange(frame_count(log, fps, speed)) * (speed / fps)
    idx = np.searchsorted(log.frame_times, times + _TIME_TOLERANCE, side="right") - 1
    return np.clip(idx, 0, len(log.frame_times) - 1)


def iter_frames(
    log: EpisodeLog,
    *,
    camera: str | None = "track",
    fps: float = 30,
    width: int = 640,
    height: int = 480,
    speed: float = 1.0,
) -> Iterator[np.ndarray]:
    """Yield the replay's frames (uint8 RGB) at sim times ``t0 + k * speed / fps``.

    Frame k shows the last logged physics frame with time <= its time (sample and hold).
    """
    _check_timing(fps, speed)
    if not len(log.frame_times):
        raise OmniqError(f"{log.path or 'the log'} has no physics frames to replay")
    model = _model(log)
    _camera_id(model, camera)
    data = mujoco.MjData(model)
    target = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "target")
    mocap = int(model.body_mocapid[target]) if target >= 0 else -1
    with FrameRenderer(model, width, height) as renderer:
        for i in _frame_indices(log, fps, speed):
            data.qpos[:] = log.qpos[i]
            data.time = log.frame_times[i]
            if mocap >= 0 and np.all(np.isfinite(log.targets[i])):
                data.mocap_pos[mocap, :2] = log.targets[i]
            yield renderer.render(data, camera)


def _temp_beside(out: Path, suffix: str) -> Path:
    """A fresh temporary file name in ``out``'s folder (for write-then-rename)."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=f".tmp{suffix}", dir=out.parent)
    except OSError as e:
        raise OmniqError(f"cannot write {out}: {e.strerror or e}") from None
    os.close(fd)
    return Path(name)


def render_video(
    log: EpisodeLog,
    out: str | Path,
    *,
    camera: str | None = "track",
    fps: int = 30,
    width: int = 640,
    height: int = 480,
    speed: float = 1.0,
    progress: bool = True,
) -> int:
    """Render ``log`` to an H.264 mp4 at ``out``; returns the number of frames written.

    At ``speed`` 1 the video lasts as long as the episode's sim time; 2 plays it twice as
    fast. The file appears only when complete (temp file, then rename).
    """
    if width % 2 or height % 2:
        raise OmniqError(f"H.264 needs an even width and height, got {width}x{height}")
    frames = iter_frames(log, camera=camera, fps=fps, width=width, height=height, speed=speed)
    total = frame_count(log, fps, speed)
    try:
        import imageio.v2 as imageio
        from tqdm import tqdm
    except ImportError as e:
        raise OmniqError(f"video output needs imageio, imageio-ffmpeg and tqdm: {e}") from None
    out = Path(out)
    first = next(frames)  # fails early (camera, GL context) before ffmpeg starts
    tmp = _temp_beside(out, ".mp4")
    written = 0
    try:
        writer = imageio.get_writer(
            tmp, format="FFMPEG", fps=fps, codec="libx264", quality=7, macro_block_size=2,
            ffmpeg_log_level="error", output_params=["-preset", "superfast"],
        )
        with writer, tqdm(total=total, unit="frame", desc=out.name, disable=not progress) as bar:
            for image in itertools.chain([first], frames):
                writer.append_data(image)
                written += 1
                bar.update()
        os.replace(tmp, out)
    except (OSError, RuntimeError) as e:  # no ffmpeg binary, ffmpeg died, disk full
        tmp.unlink(missing_ok=True)
        raise OmniqError(f"cannot write the video {out}: {_first_line(e)}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        frames.close()  # frees the GL context even when writing failed
    return written


# --------------------------------------------------------------------------- plots

_HEADING_EVERY_S = 0.5


def _path_of(log: EpisodeLog) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, poses x/y/yaw, targets) from the physics frames, else from the steps."""
    if len(log.frame_times):
        return log.frame_times, log.base_poses, log.targets
    if log.steps:
        return log.step_field("time"), log.step_field("base_pose"), log.step_field("target")
    return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 2))


def _targets_in_order(targets: np.ndarray) -> np.ndarray:
    """The distinct target positions in order of appearance (consecutive repeats dropped)."""
    finite = targets[np.all(np.isfinite(targets), axis=1)]
    if not len(finite):
        return np.zeros((0, 2))
    keep = np.r_[True, np.any(np.abs(np.diff(finite, axis=0)) > 1e-9, axis=1)]
    return finite[keep]


def _describe_run(metadata: dict) -> str:
    """'fuzzy seed 0 Test1' from a log's metadata; '' when it names no method."""
    method = metadata.get("variant") or metadata.get("method")
    if not method:
        return ""
    seed = f" seed {metadata['seed']}" if "seed" in metadata else ""
    where = f" {metadata['test_set']}" if "test_set" in metadata else ""
    return f"{method}{seed}{where}"


def plot_trajectories(
    logs: Sequence[EpisodeLog],
    out: str | Path,
    *,
    labels: Sequence[str] | None = None,
    title: str | None = None,
) -> None:
    """Plot the robot's x-y path(s) with heading arrows, start and numbered targets.

    Several logs are overlaid in different colours. Targets are drawn once if every log
    saw the same sequence, else per log in its colour. The format follows ``out``'s suffix.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not logs:
        raise OmniqError("no logs to plot")
    if labels is not None and len(labels) != len(logs):
        raise OmniqError(f"{len(labels)} labels for {len(logs)} logs")
    names = list(labels) if labels is not None else [
        str(log.metadata.get("label") or _describe_run(log.metadata)
            or (log.path.stem if log.path else f"episode {i + 1}"))
        for i, log in enumerate(logs)
    ]
    fig = Figure(figsize=(7, 7), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    colours = [f"C{i % 10}" for i in range(len(logs))]
    paths = [_path_of(log) for log in logs]
    sequences = [_targets_in_order(targets) for _, _, targets in paths]
    shared = all(s.shape == sequences[0].shape and np.allclose(s, sequences[0]) for s in sequences)

    def draw_targets(seq: np.ndarray, colour: str, label: str | None) -> None:
        ax.scatter(seq[:, 0], seq[:, 1], s=160, marker="o", facecolors="white", edgecolors=colour,
                   linewidths=1.5, zorder=4, label=label)
        for k, (x, y) in enumerate(seq, start=1):
            ax.annotate(str(k), (x, y), ha="center", va="center", fontsize=8, color=colour, zorder=5)

    for (times, poses, _), seq, name, colour in zip(paths, sequences, names, colours):
        if not len(times):
            continue
        ax.plot(poses[:, 0], poses[:, 1], color=colour, lw=1.6, label=name, zorder=2)
        marks = np.searchsorted(times, np.arange(times[0], times[-1] + 1e-9, _HEADING_EVERY_S))
        marks = np.unique(np.clip(marks, 0, len(times) - 1))
        x, y, yaw = poses[marks].T
        ax.quiver(x, y, np.cos(yaw), np.sin(yaw), color=colour, angles="xy", scale_units="inches",
                  scale=4.0, width=0.004, headwidth=4, zorder=3)
        ax.plot(poses[0, 0], poses[0, 1], marker="s", ms=8, color=colour, mec="black", zorder=5)
        if not shared and len(seq):
            draw_targets(seq, colour, f"targets ({name})")
    if shared and len(sequences[0]):
        draw_targets(sequences[0], "black", "targets (in order)")
    ax.plot([], [], marker="s", ls="none", color="grey", mec="black", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.5, alpha=0.5)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "robot path (arrows: heading every 0.5 s)")

    out = Path(out)
    fmt = out.suffix.lstrip(".").lower() or "png"
    tmp = _temp_beside(out, f".{fmt}")
    try:
        fig.savefig(tmp, format=fmt, dpi=120)
        os.replace(tmp, out)
    except ValueError as e:  # unknown format
        tmp.unlink(missing_ok=True)
        raise OmniqError(f"cannot write {out}: {e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
