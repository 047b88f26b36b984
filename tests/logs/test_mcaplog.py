"""Episode logs: write/read round trip, Foxglove-decodable schemas, crash recovery, bad files."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import warnings
from dataclasses import dataclass, fields
from pathlib import Path

import mujoco
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_protobuf.decoder import DecoderFactory

import omniq  # noqa: F401  (first: sets MUJOCO_GL=egl before mujoco picks a GL backend)
from omniq.errors import OmniqError
from omniq.logs import EpisodeLogWriter, StepRecord, TruncatedLogWarning, describe, read_episode, recover
from omniq.logs import schema as log_schema

# A small stand-in robot: free-joint base, two hinge wheels (one with an off-origin hinge
# and a reference angle, to exercise the general /tf path), a mocap target, a camera.
# No gravity and no contacts, so a few hundred mj_steps cost nothing.
TEST_XML = """
<mujoco model="mini_omni">
  <option timestep="0.002" gravity="0 0 0"/>
  <visual><global offwidth="320" offheight="240"/></visual>
  <default><geom contype="0" conaffinity="0"/></default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="3 3 0.05" rgba="0.75 0.78 0.8 1"/>
    <body name="target" mocap="true" pos="1 0 0">
      <geom type="cylinder" size="0.05 0.1" pos="0 0 0.1" rgba="0.9 0.1 0.1 1"/>
    </body>
    <body name="base" pos="0 0 0.05">
      <freejoint/>
      <camera name="track" mode="trackcom" pos="0 -1.2 1.0" xyaxes="1 0 0 0 0.64 0.77"/>
      <geom type="box" size="0.15 0.1 0.03" rgba="0.2 0.3 0.7 1"/>
      <geom type="box" size="0.04 0.01 0.01" pos="0.12 0 0.035" rgba="1 0.6 0 1"/>
      <body name="wheel_1" pos="0 0.12 0" zaxis="0 -1 0">
        <joint name="wheel_1" type="hinge" axis="0 0 1"/>
        <geom type="cylinder" size="0.04 0.01" rgba="0.1 0.1 0.1 1"/>
        <geom type="box" size="0.035 0.006 0.012" rgba="1 1 0 1"/>
      </body>
      <body name="wheel_2_mount" pos="0 -0.12 0">
        <body name="wheel_2" euler="90 0 0">
          <joint name="wheel_2" type="hinge" axis="0 0 1" pos="0.01 0 0" ref="0.3"/>
          <geom type="cylinder" size="0.04 0.01" rgba="0.1 0.1 0.1 1"/>
          <geom type="box" size="0.035 0.006 0.012" rgba="1 1 0 1"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <velocity name="wheel_1" joint="wheel_1"/>
    <velocity name="wheel_2" joint="wheel_2"/>
  </actuator>
</mujoco>
"""

FRAME_STEPS = 20  # physics steps per logged frame: 0.04 s, i.e. 25 frames/s
STEP_FRAMES = 6  # logged frames per control step (0.24 s)


@dataclass
class SimRun:
    """What a simulated run logged, kept independently of the log for comparisons."""

    path: Path
    model: mujoco.MjModel
    times: list[float]
    qpos: list[np.ndarray]
    mocap: list[np.ndarray]
    steps: list[StepRecord]
    events: list[tuple[float, str]]
    metadata: dict[str, object]


def simulate_log(
    path: Path, seconds: float = 2.0, *, flush_every_s: float = 0.5, chunk_size: int = 64 * 1024
) -> SimRun:
    """Simulate the test robot for ``seconds`` and log it: frames, steps, events, metadata."""
    model = mujoco.MjModel.from_xml_string(TEST_XML)
    data = mujoco.MjData(model)
    data.qvel[:6] = [0.3, 0.1, 0.0, 0.0, 0.0, 0.8]  # drifts and turns
    data.qvel[6:] = [4.0, -3.0]  # wheels spin
    metadata: dict[str, object] = {"method": "fuzzy", "seed": 7, "commit": "0042", "gains": {"alpha": 1.0}}
    run = SimRun(path, model, [], [], [], [], [], metadata)
    rng = np.random.default_rng(0)
    with EpisodeLogWriter(
        path, model, TEST_XML, metadata, flush_every_s=flush_every_s, chunk_size=chunk_size
    ) as log:
        log.event(0.0, "episode start")
        run.events.append((0.0, "episode start"))
        for k in range(round(seconds / (FRAME_STEPS * model.opt.timestep))):
            if k == 20:
                data.mocap_pos[0, :2] = (-0.5, 1.0)
                log.event(data.time, "target moved")
                run.events.append((data.time, "target moved"))
            mujoco.mj_step(model, data, FRAME_STEPS)
            log.frame(data)
            run.times.append(data.time)
            run.qpos.append(data.qpos.copy())
            run.mocap.append(data.mocap_pos[0].copy())
            if k % STEP_FRAMES == STEP_FRAMES - 1:
                w = rng.random(16)
                record = StepRecord(
                    time=data.time,
                    episode=3,
                    step=len(run.steps),
                    qpos=data.qpos.copy(),
                    qvel=data.qvel.copy(),
                    wheel_command=rng.normal(size=3),
                    twist_command=rng.normal(size=3),
                    distance=float(rng.random()),
                    angle=float(rng.normal()),
                    base_pose=np.array([data.qpos[0], data.qpos[1], 0.1 * k]),
                    target=data.mocap_pos[0, :2].copy(),
                    memberships=w,
                    weights=w / w.sum(),
                    dominant_state=int(np.argmax(w)),
                    dominant_action=k % 6,
                    reward=-float(rng.random()),
                )
                log.step(record)
                run.steps.append(record)
        log.event(data.time, "episode end")
        run.events.append((data.time, "episode end"))
    return run


def assert_steps_equal(got: list[StepRecord], want: list[StepRecord]) -> None:
    assert len(got) == len(want)
    for a, b in zip(got, want):
        for f in fields(StepRecord):
            np.testing.assert_array_equal(getattr(a, f.name), getattr(b, f.name), err_msg=f.name)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> SimRun:
    return simulate_log(tmp_path_factory.mktemp("log") / "episode.mcap")


def test_round_trip(run: SimRun) -> None:
    log = read_episode(run.path)
    assert not log.truncated
    assert log.model_xml == TEST_XML
    assert log.metadata == run.metadata  # "0042" stays a string, 7 an int, the dict a dict
    np.testing.assert_array_equal(log.frame_times, run.times)
    np.testing.assert_array_equal(log.qpos, np.array(run.qpos))
    np.testing.assert_array_equal(log.targets, np.array(run.mocap)[:, :2])
    assert_steps_equal(log.steps, run.steps)
    assert [m for _, m in log.events] == [m for _, m in run.events]
    np.testing.assert_allclose([t for t, _ in log.events], [t for t, _ in run.events], atol=1e-9)  # ns stamps
    assert log.duration == pytest.approx(run.times[-1] - run.times[0])
    np.testing.assert_array_equal(log.step_field("reward"), [s.reward for s in run.steps])
    np.testing.assert_array_equal(log.base_poses[:, :2], np.array(run.qpos)[:, :2])


def test_schemas_are_self_contained(run: SimRun) -> None:
    """mcap's own protobuf decoder reads every channel from the schemas in the file."""
    with open(run.path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        decoded: dict[str, list] = {}
        for _, channel, _, msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append(msg)
    assert {ch.topic for ch in summary.channels.values()} == {"/physics", "/tf", "/state", "/events"}
    assert [s.name for s in summary.schemas.values()] == [
        "omniq.PhysicsFrame",
        "omniq.StepState",
        "foxglove.FrameTransforms",
        "foxglove.Log",
    ]

    state = decoded["/state"]
    assert [m.step for m in state] == [s.step for s in run.steps]
    np.testing.assert_array_equal(state[-1].weights, run.steps[-1].weights)
    assert state[-1].dominant_action == run.steps[-1].dominant_action

    physics = decoded["/physics"]  # hand-encoded: must parse exactly like protobuf's own output
    np.testing.assert_array_equal(physics[5].qpos, run.qpos[5])
    assert physics[5].time == run.times[5]
    np.testing.assert_array_equal(physics[30].target, run.mocap[30][:2])

    assert [e.message for e in decoded["/events"]] == [e for _, e in run.events]

    # /tf equals MuJoCo's own forward kinematics of the same qpos
    model, data = run.model, mujoco.MjData(run.model)
    for k in (0, 17, len(run.qpos) - 1):
        data.qpos[:] = run.qpos[k]
        data.mocap_pos[:] = run.mocap[k]
        mujoco.mj_kinematics(model, data)
        tf = {t.child_frame_id: t for t in decoded["/tf"][k].transforms}
        assert tf["base"].timestamp.seconds + tf["base"].timestamp.nanos * 1e-9 == pytest.approx(
            run.times[k], abs=1e-9
        )
        base_pos, base_quat = _pose(tf["base"])
        assert tf["base"].parent_frame_id == "world" and tf["wheel_1"].parent_frame_id == "base"
        for name in ("base", "wheel_1", "wheel_2", "target"):
            pos, quat = _pose(tf[name])
            if tf[name].parent_frame_id == "base":
                pos, quat = base_pos + _rotate(base_quat, pos), _mul(base_quat, quat)
            body = model.body(name).id
            np.testing.assert_allclose(pos, data.xpos[body], atol=1e-12)
            np.testing.assert_allclose(abs(np.dot(quat, data.xquat[body])), 1.0, atol=1e-12)


def _pose(transform: object) -> tuple[np.ndarray, np.ndarray]:
    t, r = transform.translation, transform.rotation  # type: ignore[attr-defined]
    return np.array([t.x, t.y, t.z]), np.array([r.w, r.x, r.y, r.z])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, v, q)
    return out


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


def test_describe_complete(run: SimRun) -> None:
    text = describe(run.path)
    assert "complete" in text and "TRUNCATED" not in text
    assert f"/physics  {len(run.times):>7} msgs  omniq.PhysicsFrame" in text
    assert "foxglove.FrameTransforms" in text and "foxglove.Log" in text
    assert "commit: 0042" in text and "model.xml  application/xml" in text
    assert f"duration: {run.times[-1]:.3f} s of sim time" in text


def _chunks(path: Path) -> list:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    with open(path, "rb") as f:
        return [
            (ch.topic, m.log_time, m.data) for _, ch, m in make_reader(f).iter_messages(log_time_order=False)
        ]


def test_truncated_mid_chunk_reads_and_recovers(run: SimRun, tmp_path: Path) -> None:
    chunks = _chunks(run.path)
    assert len(chunks) >= 4  # 2 s of frames flushed every 0.5 s of sim time
    cut_chunk = chunks[-2]
    cut = cut_chunk.chunk_start_offset + cut_chunk.chunk_length // 2
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(run.path.read_bytes()[:cut])
    last_complete = max(c.message_end_time for c in chunks if c.chunk_start_offset + c.chunk_length <= cut)
    survivors = [m for m in _messages(run.path) if m[1] <= last_complete]

    with pytest.warns(TruncatedLogWarning, match="truncated"):
        log = read_episode(broken)
    assert log.truncated
    n = sum(1 for t in run.times if round(t * 1e9) <= last_complete)
    assert 0 < n < len(run.times)
    np.testing.assert_array_equal(log.frame_times, run.times[:n])
    np.testing.assert_array_equal(log.qpos, np.array(run.qpos[:n]))
    assert log.model_xml == TEST_XML and log.metadata == run.metadata
    assert "TRUNCATED" in describe(broken)

    fixed = tmp_path / "fixed.mcap"
    assert recover(broken, fixed) == len(survivors)
    with open(fixed, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == len(survivors)
    assert _messages(fixed) == survivors
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temp left
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = read_episode(fixed)
    assert not again.truncated
    np.testing.assert_array_equal(again.qpos, log.qpos)


def test_damaged_chunk_reads_up_to_it(run: SimRun, tmp_path: Path) -> None:
    """A flipped byte inside a chunk fails its CRC: the chunks before it are still read."""
    chunks = _chunks(run.path)
    raw = bytearray(run.path.read_bytes())
    bad = chunks[2]
    raw[bad.chunk_start_offset + bad.chunk_length - 20] ^= 0xFF
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(raw))
    with pytest.warns(TruncatedLogWarning):
        log = read_episode(damaged)
    assert log.truncated
    assert 0 < len(log.frame_times) < len(run.times)
    np.testing.assert_array_equal(log.qpos, np.array(run.qpos[: len(log.frame_times)]))


@pytest.mark.slow
def test_sigkill_loses_at_most_about_a_second(tmp_path: Path) -> None:
    """A logging process killed with SIGKILL leaves a file recoverable to within ~1 s of sim time."""
    path = tmp_path / "killed.mcap"
    child = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_mcaplog import TEST_XML, FRAME_STEPS
        import mujoco
        from omniq.logs import EpisodeLogWriter
        model = mujoco.MjModel.from_xml_string(TEST_XML)
        data = mujoco.MjData(model)
        data.qvel[0] = 0.2
        log = EpisodeLogWriter({str(path)!r}, model, TEST_XML, {{"run": "killed"}})
        while True:
            for _ in range(6):
                mujoco.mj_step(model, data, FRAME_STEPS)
                log.frame(data)
            print(repr(data.time), flush=True)
            time.sleep(0.02)
    """)
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True)
    try:
        reported = 0.0
        assert proc.stdout is not None
        for line in proc.stdout:
            reported = float(line)
            if reported > 3.0:
                break
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert reported > 3.0, "the child did not get to 3 s of sim time"
    fixed = tmp_path / "fixed.mcap"
    assert recover(path, fixed) > 0
    log = read_episode(fixed)
    assert not log.truncated and log.metadata == {"run": "killed"}
    lost = reported - log.frame_times[-1]
    assert -1e-9 <= lost <= 1.0, f"lost {lost:.3f} s of sim time"


def test_missing_file() -> None:
    with pytest.raises(OmniqError, match="no such log file"):
        read_episode("/nonexistent/episode.mcap")
    with pytest.raises(OmniqError):
        describe("/nonexistent/episode.mcap")


def test_not_mcap(tmp_path: Path) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("this is not an MCAP file\n")
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    for path in (text, empty):
        for fn in (read_episode, describe):
            with pytest.raises(OmniqError, match="not an MCAP file"):
                fn(path)
        with pytest.raises(OmniqError):
            recover(path, tmp_path / "out.mcap")
    assert not (tmp_path / "out.mcap").exists()


def test_corrupt_header(run: SimRun, tmp_path: Path) -> None:
    raw = bytearray(run.path.read_bytes())
    raw[8:40] = b"\xff" * 32  # right after the magic: the header record is garbage
    path = tmp_path / "corrupt.mcap"
    path.write_bytes(bytes(raw))
    with pytest.raises(OmniqError, match="damaged"):
        read_episode(path)
    raw[8] = 0x02  # a footer where the header belongs
    path.write_bytes(bytes(raw))
    with pytest.raises(OmniqError, match="damaged"):
        read_episode(path)


def test_mcap_without_model(tmp_path: Path) -> None:
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        channel = w.register_channel("/chatter", "json", 0)
        w.add_message(channel, 1, b'{"a": 1}', 1)
        w.finish()
    with pytest.raises(OmniqError, match="no model.xml"):
        read_episode(path)
    assert "/chatter" in describe(path)


def test_writer_rejects_unusable_model(tmp_path: Path) -> None:
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body name='base'/></worldbody></mujoco>")
    with pytest.raises(OmniqError, match="free joint"):
        EpisodeLogWriter(tmp_path / "x.mcap", model, "", {})
    model = mujoco.MjModel.from_xml_string(TEST_XML)
    (tmp_path / "a_file").touch()
    with pytest.raises(OmniqError, match="cannot write"):
        EpisodeLogWriter(tmp_path / "a_file" / "x.mcap", model, TEST_XML, {})


def test_closed_writer_and_bad_level(tmp_path: Path) -> None:
    model = mujoco.MjModel.from_xml_string(TEST_XML)
    log = EpisodeLogWriter(tmp_path / "x.mcap", model, TEST_XML, {})
    with pytest.raises(ValueError, match="level"):
        log.event(0.0, "x", level="LOUD")
    log.close()
    log.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        log.frame(mujoco.MjData(model))


def test_real_robot_model_tf(tmp_path: Path) -> None:
    """On the project's robot (if present), /tf wheel frames match MuJoCo's kinematics."""
    xml_path = Path(__file__).resolve().parents[2] / "models" / "omni_robot.xml"
    if not xml_path.is_file():
        pytest.skip("models/omni_robot.xml not written yet")
    xml = xml_path.read_text()
    model = mujoco.MjModel.from_xml_path(str(xml_path))
    data = mujoco.MjData(model)
    data.ctrl[:] = 5.0
    path = tmp_path / "robot.mcap"
    with EpisodeLogWriter(path, model, xml, {}) as log:
        mujoco.mj_step(model, data, 200)
        log.frame(data)
    mujoco.mj_kinematics(model, data)
    with open(path, "rb") as f:
        ((_, _, _, msg),) = make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=["/tf"]
        )
    tf = {t.child_frame_id: t for t in msg.transforms}
    base_pos, base_quat = _pose(tf["base"])
    for name in ("wheel_1", "wheel_2", "wheel_3"):
        pos, quat = _pose(tf[name])
        body = model.body(name).id
        np.testing.assert_allclose(base_pos + _rotate(base_quat, pos), data.xpos[body], atol=1e-12)
        np.testing.assert_allclose(abs(np.dot(_mul(base_quat, quat), data.xquat[body])), 1.0, atol=1e-12)
    assert read_episode(path).qpos.shape == (1, model.nq)


def test_metadata_encoding() -> None:
    data = log_schema.metadata_strings(
        {"a": "text", "n": np.int64(3), "x": np.arange(2.0), "p": Path("/tmp")}
    )
    assert data["a"] == "text" and data["n"] == "3" and data["x"] == "[0.0, 1.0]"
    assert log_schema.metadata_values(data) == {"a": "text", "n": 3, "x": [0.0, 1.0], "p": "/tmp"}


def test_kept_episode_is_what_the_file_reads_back(tmp_path: Path) -> None:
    """A recorder with keep=True hands over the episode it wrote: every field equal to reading the
    finished file back (the study measures that copy instead of rereading its logs)."""
    from omniq.learning.agents import decision_names
    from omniq.learning.oracle import Oracle
    from omniq.logs.recording import evaluation_log
    from omniq.task.evaluation import TestSet, evaluate

    recorder = evaluation_log(tmp_path, {"method": "oracle", **decision_names()}, "pair", keep=True)
    evaluate(Oracle(), TestSet("pair", ((0.6, 0.2), (0.1, -0.4))), log=recorder)
    kept, read = recorder.episode_log, read_episode(recorder.path)
    assert kept is not None and len(kept.frame_times) > 50 and len(kept.steps) > 3
    for name in ("model_xml", "metadata", "events", "truncated", "path"):
        assert getattr(kept, name) == getattr(read, name), name
    for name in ("frame_times", "qpos", "targets", "base_poses"):
        np.testing.assert_array_equal(getattr(kept, name), getattr(read, name), err_msg=name)
    assert_steps_equal(kept.steps, read.steps)
    with EpisodeLogWriter(
        tmp_path / "plain.mcap", mujoco.MjModel.from_xml_string(TEST_XML), TEST_XML, {}
    ) as w:
        with pytest.raises(RuntimeError, match="keep=True"):
            w.episode()
