"""Replay: frames equal a direct render of the simulated states; video; trajectory plots."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import matplotlib.image
import mujoco
import numpy as np
import pytest
from test_mcaplog import FRAME_STEPS, SimRun, simulate_log

import omniq  # noqa: F401  (first: sets MUJOCO_GL=egl before mujoco picks a GL backend)
from omniq.errors import OmniqError
from omniq.logs import EpisodeLog, overlay, plots, read_episode, replay
from omniq.sim import rendering

W, H = 160, 120
FPS = 25  # = the logged frame rate (FRAME_STEPS * 2 ms = 0.04 s), so video frame k is logged frame k


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> SimRun:
    return simulate_log(tmp_path_factory.mktemp("replay") / "episode.mcap", seconds=2.0)


@pytest.fixture(scope="module")
def log(run: SimRun) -> EpisodeLog:
    return read_episode(run.path)


def test_frames_equal_direct_render_of_simulated_state(run: SimRun, log: EpisodeLog) -> None:
    assert FRAME_STEPS * run.model.opt.timestep == pytest.approx(1 / FPS)
    frames = list(replay.iter_frames(log, camera="track", fps=FPS, width=W, height=H))
    assert len(frames) == replay.frame_count(log, FPS) == len(run.times)
    assert frames[0].shape == (H, W, 3) and frames[0].dtype == np.uint8
    for k in (0, 25, len(frames) - 1):  # before and after the target moved, and the end
        data = mujoco.MjData(run.model)  # the simulation's own model and state, not the log's
        data.qpos[:] = run.qpos[k]
        data.mocap_pos[:] = run.mocap[k]
        direct = rendering.render_frame(run.model, data, "track", W, H)
        np.testing.assert_array_equal(frames[k], direct, err_msg=f"frame {k}")
    assert not np.array_equal(frames[0], frames[-1])  # the robot moved: the comparison means something


def test_sample_and_hold(log: EpisodeLog) -> None:
    """Frame k shows the last logged frame at or before t0 + k * speed / fps."""
    fps, speed = 10, 1.5
    idx = replay._frame_indices(log, fps, speed)
    times = log.frame_times[0] + np.arange(len(idx)) * speed / fps
    assert len(idx) == replay.frame_count(log, fps, speed) == int(log.duration * fps / speed) + 1
    assert np.all(log.frame_times[idx] <= times + 1e-6)
    following = np.minimum(idx + 1, len(log.frame_times) - 1)
    assert np.all((log.frame_times[following] > times + 1e-6) | (idx == len(log.frame_times) - 1))


def test_render_video_writes_mp4(log: EpisodeLog, tmp_path: Path) -> None:
    out = tmp_path / "episode.mp4"
    fps, speed = 20, 2.0
    written = overlay.render_video(
        [log], out, camera="track", fps=fps, width=W, height=H, speed=speed, text=False, progress=False
    )
    expected = log.duration * fps / speed
    assert abs(written - expected) <= 1
    reader = imageio.get_reader(out)
    decoded = [frame for frame in reader]
    assert reader.get_meta_data()["size"] == (W, H)
    reader.close()
    assert len(decoded) == written and decoded[0].shape == (H, W, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episode.mp4"]  # temp file renamed


def test_unknown_camera(run: SimRun, log: EpisodeLog, tmp_path: Path) -> None:
    with pytest.raises(OmniqError, match="unknown camera 'nope'.*track"):
        overlay.render_video([log], tmp_path / "x.mp4", camera="nope", width=W, height=H, progress=False)
    with pytest.raises(OmniqError, match="unknown camera"):
        rendering.render_frame(run.model, mujoco.MjData(run.model), "nope", W, H)
    assert not list(tmp_path.iterdir())


def test_free_camera_and_bad_sizes(log: EpisodeLog, tmp_path: Path) -> None:
    frame = next(replay.iter_frames(log, camera=None, width=W, height=H))
    assert frame.shape == (H, W, 3)
    with pytest.raises(OmniqError, match="even"):
        overlay.render_video([log], tmp_path / "x.mp4", width=161, height=H, progress=False)
    with pytest.raises(OmniqError, match="positive"):
        next(replay.iter_frames(log, fps=0))


def test_larger_than_model_framebuffer(log: EpisodeLog) -> None:
    """The test model's offscreen buffer is 320x240; replay enlarges it as needed."""
    frame = next(replay.iter_frames(log, width=400, height=300))
    assert frame.shape == (300, 400, 3)


def test_empty_log_cannot_be_replayed(log: EpisodeLog, tmp_path: Path) -> None:
    empty = EpisodeLog(
        log.model_xml, {}, np.zeros(0), np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((0, 3)), [], [], True
    )
    with pytest.raises(OmniqError, match="no physics frames"):
        overlay.render_video([empty], tmp_path / "x.mp4", progress=False)


def test_plot_trajectories(run: SimRun, log: EpisodeLog, tmp_path: Path) -> None:
    other = simulate_log(tmp_path / "other.mcap", seconds=1.0)
    out = tmp_path / "paths.png"
    plots.plot_trajectories(
        [log, read_episode(other.path)], out, labels=["fuzzy", "conventional"], title="test"
    )
    image = matplotlib.image.imread(out)
    assert image.shape[0] > 400 and image.shape[1] > 400
    assert image[..., :3].std() > 0.05  # not a blank canvas
    with pytest.raises(OmniqError, match="labels"):
        plots.plot_trajectories([log], out, labels=["a", "b"])
    with pytest.raises(OmniqError, match="no logs"):
        plots.plot_trajectories([], out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.mcap", "paths.png"]
