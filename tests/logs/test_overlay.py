"""Videos that explain themselves: targets and decisions read from real logs, markers where the
targets are, the text overlay, side-by-side videos, the command line and the Foxglove layout."""

from __future__ import annotations

import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from omniq.cli import main
from omniq.learning.agents import decision_names, make_agent
from omniq.logs import EpisodeLog, StepRecord, overlay, read_episode, replay
from omniq.logs.recording import EpisodeRecorder, evaluation_log
from omniq.logs.textdraw import TextPainter
from omniq.sim.rendering import FrameRenderer
from omniq.task.env import TaskConfig
from omniq.task.evaluation import TestSet as TargetSet  # (not a pytest class)
from omniq.task.evaluation import evaluate, load_controller
from omniq.task.training import TrainingConfig, training_metadata

W, H = 160, 120
TARGETS = TargetSet("mini", ((0.8, 0.4), (-0.6, 0.9), (0.5, -1.2)))


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """An oracle run reaching 3 targets, and an untrained conventional learner that misses its 2,
    logged with the metadata `omniq evaluate` and `omniq train` give their logs."""
    folder = tmp_path_factory.mktemp("overlay")
    oracle = load_controller("oracle")
    recorder = evaluation_log(folder, oracle.metadata, TARGETS.name)
    evaluate(oracle.controller, TARGETS, log=recorder)
    config = TrainingConfig(method="conventional", seed=3)
    learner = EpisodeRecorder(folder / "conventional.mcap", {**training_metadata(config), "test_set": "two"})
    evaluate(
        make_agent(config.method),
        TargetSet("two", ((0.0, 1.5), (-1.5, 0.0))),
        task=TaskConfig(target_time_limit=2.0),
        log=learner,
    )
    return {"oracle": recorder.path, "learner": learner.path}


def test_every_log_writer_names_states_and_actions() -> None:
    """The log layer does not import the learners: the metadata of train, evaluate and the study
    brings the names (for the learner's own partition)."""
    paper = decision_names()
    assert len(paper["state_names"]) == 16 and paper["action_names"][0] == "FWD"
    assert load_controller("oracle").metadata["state_names"] == paper["state_names"]
    assert training_metadata(TrainingConfig())["state_names"] == paper["state_names"]
    grid = training_metadata(TrainingConfig(method="conventional", n_distance=4, n_angle=16))
    assert len(grid["state_names"]) == 64 and grid["action_names"] == paper["action_names"]


@pytest.fixture(scope="module")
def oracle_log(logs: dict[str, Path]) -> EpisodeLog:
    return read_episode(logs["oracle"])


def test_targets_and_outcomes_come_from_the_events(oracle_log: EpisodeLog, logs: dict[str, Path]) -> None:
    targets = overlay.episode_targets(oracle_log)
    assert [t.position for t in targets] == list(TARGETS.targets)
    assert all(t.reached for t in targets) and targets[0].appeared == 0.0
    assert targets[0].ended == pytest.approx(targets[1].appeared)
    assert [t.status(targets[1].appeared + 0.1) for t in targets] == ["reached", "current", "future"]
    missed = overlay.episode_targets(read_episode(logs["learner"]))
    assert len(missed) == 2 and not any(t.reached for t in missed)
    assert missed[0].ended == pytest.approx(2.0, abs=0.05) and missed[0].status(3.0) == "missed"


def test_text_names_state_and_action_from_the_log(oracle_log: EpisodeLog, logs: dict[str, Path]) -> None:
    assert (
        oracle_log.metadata["state_names"][:2] == ["S1", "S2"]
        and "FWD" in oracle_log.metadata["action_names"]
    )
    story = overlay.EpisodeStory(oracle_log)
    t = story.targets[1].appeared + 0.3
    first, second, third = story.lines(t)
    assert first == "oracle mini"  # method (no seed in the oracle's metadata) and test set
    assert re.fullmatch(r"t \d+\.\d s  target 2/3", second)
    assert re.fullmatch(r"speed \d\.\d\d m/s  state S\d+  action -", third)  # the oracle has no action
    assert "(end)" in story.lines(story.times[-1] + 1.0)[1]
    learner = overlay.EpisodeStory(read_episode(logs["learner"]))
    assert "action FWD" in learner.lines(1.0)[2]  # an all-zero Q table: ties go to the first action
    step = oracle_log.steps[5]
    assert step.base_twist.shape == (3,) and np.linalg.norm(step.base_twist[:2]) > 0.1  # measured, logged


def test_replay_side_does_not_import_the_learners() -> None:
    code = "import sys, omniq.logs.overlay, omniq.logs.replay; sys.exit('omniq.learning' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_markers_are_drawn_where_the_targets_are(oracle_log: EpisodeLog) -> None:
    """Top camera: the plain replay's red target marker sits where `project` puts the current target,
    and the annotated frame has the yellow highlight there and the blue trail behind the robot."""
    w, h = 320, 240
    t = oracle_log.frame_times[-1] - 1.0
    story = overlay.EpisodeStory(oracle_log)
    plain = next(iter(replay.iter_frames(_cut(oracle_log, t), camera="top", width=w, height=h, fps=1)))
    red = (plain[..., 0] > 200) & (plain[..., 1] < 140) & (plain[..., 2] < 140)
    assert red.sum() > 3
    frame = next(
        overlay.annotated_frames(oracle_log, np.array([t]), camera="top", width=w, height=h, text=False)
    )
    scenes = []
    with FrameRenderer(replay._model(oracle_log), w, h) as renderer:
        import mujoco

        renderer.render(mujoco.MjData(renderer.model), "top", scenes.append)
        u, v = overlay.project(scenes[0], np.array([[*story.targets[2].position, 0.0]]), w, h)[0]
    rows, cols = np.nonzero(red)
    assert abs(cols.mean() - u) < 3 and abs(rows.mean() - v) < 3
    ring = frame[int(v) - 6 : int(v) + 7, int(u) - 6 : int(u) + 7].reshape(-1, 3).astype(int)
    assert np.any((ring[:, 0] > 200) & (ring[:, 1] > 160) & (ring[:, 2] < 90))  # yellow: current target
    blue = (frame[..., 2] > 180) & (frame[..., 0] < 90)
    assert blue.sum() > 30 and not ((plain[..., 2] > 180) & (plain[..., 0] < 90)).any()  # the trail is new


def _cut(log: EpisodeLog, t: float) -> EpisodeLog:
    """The log's single physics frame at or before ``t``."""
    i = int(np.searchsorted(log.frame_times, t, side="right")) - 1
    return dataclasses.replace(
        log,
        frame_times=log.frame_times[i : i + 1],
        qpos=log.qpos[i : i + 1],
        targets=log.targets[i : i + 1],
        base_poses=log.base_poses[i : i + 1],
    )


def test_text_overlay_on_and_off(oracle_log: EpisodeLog) -> None:
    times = np.array([2.0])
    on = next(overlay.annotated_frames(oracle_log, times, camera="top", width=W, height=H))
    off = next(
        overlay.annotated_frames(
            oracle_log, times, camera="top", width=W, height=H, text=False, show_label=False
        )
    )
    corner = (slice(0, H // 4), slice(0, W // 2))
    assert on[corner].mean() < off[corner].mean() - 20  # the dark text box


def test_text_painter_is_legible_and_clipped() -> None:
    painter = TextPainter(14)
    image = np.zeros((30, 60, 3), dtype=np.uint8)
    painter.draw(image, "S10 FWD", 2, 2)
    assert image.max() == 255 and image[:, :2].max() == 0
    painter.draw(image, "far off the edge", 50, 20)  # clipped, no error
    assert painter.width("12345") > painter.width("12") > 0


def test_single_and_side_by_side_videos(logs: dict[str, Path], tmp_path: Path) -> None:
    a, b = read_episode(logs["oracle"]), read_episode(logs["learner"])
    fps, speed = 10, 4.0
    one = overlay.render_video(
        [a], tmp_path / "one.mp4", camera="top", fps=fps, width=W, height=H, speed=speed, progress=False
    )
    assert one == replay.frame_count(a, fps, speed)
    two = overlay.render_video(
        [a, b],
        tmp_path / "two.mp4",
        fps=fps,
        width=W,
        height=H,
        speed=speed,
        labels=["oracle", "untrained"],
        progress=False,
    )
    assert two == max(replay.frame_count(a, fps, speed), replay.frame_count(b, fps, speed))
    reader = imageio.get_reader(tmp_path / "two.mp4")
    frames = [f for f in reader]
    assert reader.get_meta_data()["size"] == (2 * W, H) and len(frames) == two
    reader.close()
    # the shorter run holds its last frame: its panel stops changing
    short = 0 if a.duration < b.duration else 1
    panel = [f[:, short * W : (short + 1) * W].astype(int) for f in frames[-3:]]
    assert np.abs(panel[0] - panel[-1]).mean() < 2.0
    with pytest.raises(Exception, match="labels"):
        overlay.render_video([a, b], tmp_path / "x.mp4", labels=["a"], progress=False)


def test_replay_command(logs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    a, b = str(logs["oracle"]), str(logs["learner"])
    small = ["--width", str(W), "--height", str(H), "--fps", "5", "--speed", "4", "--quiet"]
    assert main(["replay", a, b, "--video", str(tmp_path / "ab.mp4"), *small]) == 0
    assert (
        main(["replay", a, "--video", str(tmp_path / "a.mp4"), "--no-overlay", "--camera", "top", *small])
        == 0
    )
    assert (tmp_path / "ab.mp4").stat().st_size > 0 and (tmp_path / "a.mp4").stat().st_size > 0
    assert main(["replay", a, b, a, "--video", str(tmp_path / "x.mp4")]) == 2
    assert "one log, or two" in capsys.readouterr().err


def test_foxglove_layout_names_real_fields(capsys: pytest.CaptureFixture) -> None:
    assert main(["logs", "layout"]) == 0
    layout = json.loads(capsys.readouterr().out)
    panels = layout["configById"]
    kinds = {key.split("!")[0] for key in panels}
    assert {"3D", "Plot", "RosOut"} <= kinds
    assert any(p.get("topicToRender") == "/events" for p in panels.values())
    assert next(p for k, p in panels.items() if k.startswith("3D"))["followTf"] == "base"
    fields = {f.name for f in dataclasses.fields(StepRecord)}
    paths = [path["value"] for p in panels.values() for path in p.get("paths", [])]
    assert {"/state.twist_command[0]", "/state.base_twist[2]", "/state.memberships[15]"} <= set(paths)
    for value in paths:
        topic, field = re.fullmatch(r"(/\w+)\.(\w+)(?:\[\d+\])?", value).groups()
        assert topic == "/state" and field in fields, value
    referenced = re.findall(r'"([\w ]+![\w]+)"', json.dumps(layout["layout"]))
    assert sorted(referenced) == sorted(panels)


def test_the_trail_at_every_moment_passes_within_its_tolerance_of_the_path_so_far(logs) -> None:
    """The drawn trail (its vertices, the last 2 cm point, the robot) against every 2 cm point of the
    path up to that moment, at many moments of a real oracle run over 3 targets."""
    from omniq.logs.story import _TRAIL_TOLERANCE

    story = overlay.EpisodeStory(read_episode(logs["oracle"]))
    xy = story.log.base_poses[:, :2]
    for i in np.linspace(0, len(story.times) - 1, 40).astype(int):
        trail = story.trail(i)
        a, b = trail[:-1], trail[1:]
        d = b - a
        for point in xy[story._spaced[story._spaced <= i]]:
            along = np.clip(
                np.einsum("kc,kc->k", point - a, d) / np.maximum(np.einsum("kc,kc->k", d, d), 1e-30), 0, 1
            )
            assert np.min(np.linalg.norm(point - a - along[:, None] * d, axis=1)) <= _TRAIL_TOLERANCE + 1e-9
        assert len(trail) <= len(story._spaced[story._spaced <= i]) + 1  # never more capsules than before
    assert len(story.trail(len(story.times) - 1)) < len(story._spaced) / 2  # and far fewer by the end
