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

import contextlib
import itertools
import math
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import mujoco
import numpy as np

from omniq.errors import OmniqError
from omniq.files import atomic_path
from omniq.logs.reader import EpisodeLog
from omniq.sim.rendering import FrameRenderer, camera_id, first_line

_TIME_TOLERANCE = 1e-6  # s; a logged frame this close after a video frame's time counts as <= it

__all__ = ["frame_count", "iter_frames", "write_video"]


def _model(log: EpisodeLog) -> mujoco.MjModel:
    try:
        model = mujoco.MjModel.from_xml_string(log.model_xml)
    except ValueError as e:
        raise OmniqError(f"cannot rebuild the model from the log's model.xml: {first_line(e)}") from None
    if len(log.frame_times) and log.qpos.shape[1] != model.nq:
        raise OmniqError(f"the log's qpos has {log.qpos.shape[1]} entries but its model has nq={model.nq}")
    return model


MAX_FRAMES = 100_000  # frames in one video: 55 minutes at 30 fps


def _check_timing(fps: float, speed: float) -> None:
    if not fps > 0 or not speed > 0:
        raise OmniqError(f"fps and speed must be positive (got fps={fps}, speed={speed})")


def frame_count(log: EpisodeLog, fps: float = 30, speed: float = 1.0) -> int:
    """Video frames for ``log``: one every ``speed / fps`` s of sim time, both ends included."""
    _check_timing(fps, speed)
    if not len(log.frame_times):
        return 0
    count = int(math.floor(log.duration * fps / speed + 1e-9)) + 1
    if count > MAX_FRAMES:
        raise OmniqError(
            f"{log.duration:.0f} s of sim time at fps {fps:g} and speed {speed:g} is {count} video frames, "
            f"more than {MAX_FRAMES}: lower the fps or raise the speed"
        )
    return count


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
    camera_id(model, camera)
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


@contextlib.contextmanager
def _stderr_into(file: IO[str]) -> Iterator[None]:
    """Within: file descriptor 2 (what a child process such as ffmpeg inherits) writes to `file`."""
    sys.stderr.flush()
    saved = os.dup(2)
    os.dup2(file.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _last_line(file: IO[str]) -> str:
    """The last line that is not empty of what ffmpeg said (its reason, e.g. "No space left on device")."""
    file.seek(0)
    lines = [line.strip() for line in file.read().splitlines() if line.strip()]
    return lines[-1] if lines else ""


def _check_complete(path: Path, frames: int, out: Path) -> None:
    """OmniqError unless the encoded file at `path` reads back with all its `frames` (a file cut short
    by a full disk or a file-size limit can leave ffmpeg silent and successful)."""
    import imageio_ffmpeg

    try:
        found, _ = imageio_ffmpeg.count_frames_and_secs(str(path))
    except (OSError, RuntimeError):
        found = 0
    if found != frames:
        raise OmniqError(
            f"cannot write the video {out}: it came out incomplete ({found} of {frames} frames readable; "
            "is the disk full?)"
        )


def write_video(
    frames: Iterator[np.ndarray],
    out: str | Path,
    *,
    fps: float,
    total: int | None = None,
    progress: bool = True,
) -> int:
    """Encode RGB ``frames`` (even width and height) into an H.264 mp4 at ``out``; returns the count.

    The file appears only when complete (temp file, then rename); ``frames`` is closed at the end.
    """
    try:
        import imageio.v2 as imageio
        from tqdm import tqdm
    except ImportError as e:
        frames.close()
        raise OmniqError(f"video output needs imageio, imageio-ffmpeg and tqdm: {e}") from None
    out = Path(out)
    try:
        first = next(frames)  # fails early (camera, GL context) before ffmpeg starts
    except BaseException:
        frames.close()
        raise
    written = 0
    with tempfile.TemporaryFile("w+", errors="replace") as ffmpeg_log:
        try:
            with atomic_path(out) as tmp:
                writer = imageio.get_writer(
                    tmp,
                    format="FFMPEG",
                    fps=fps,
                    codec="libx264",
                    quality=7,
                    macro_block_size=2,
                    ffmpeg_log_level="error",
                    output_params=["-preset", "superfast"],
                )
                with writer, tqdm(total=total, unit="frame", desc=out.name, disable=not progress) as bar:
                    for image in itertools.chain([first], frames):
                        with _stderr_into(ffmpeg_log) if written == 0 else contextlib.nullcontext():
                            writer.append_data(
                                image
                            )  # the first frame starts ffmpeg: its messages go to the log
                        written += 1
                        bar.update()
                _check_complete(tmp, written, out)
        except (OSError, RuntimeError) as e:  # no ffmpeg binary, ffmpeg died, disk full
            raise OmniqError(
                f"cannot write the video {out}: {_last_line(ffmpeg_log) or first_line(e)}"
            ) from None
        finally:
            frames.close()  # frees the GL context even when writing failed
    return written
