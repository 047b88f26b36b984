"""The omniq command: help, JSON output, and one-line errors with exit code 2 on bad input."""

import json
import subprocess
import sys

import pytest

from omniq.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "omniq.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_help_lists_the_commands() -> None:
    out = run_cli("--help")
    assert out.returncode == 0
    for command in ("drive", "train", "evaluate", "policy-table", "replay", "logs", "snapshot", "bench"):
        assert command in out.stdout


def test_drive_json_has_the_documented_keys(tmp_path) -> None:
    out = run_cli("drive", "--vx", "0.3", "--seconds", "1", "--json", "--logdir", str(tmp_path))
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert {"commanded", "measured", "displacement", "max_tilt_deg"} <= set(report)
    assert report["commanded"]["vx"] == pytest.approx(0.3)
    assert report["displacement"]["x"] > 0.2
    assert list(tmp_path.glob("drive-*/drive.mcap"))  # the drive was logged


@pytest.mark.parametrize(
    "args, message",
    [
        (["drive", "--vx", "fast"], "not a number"),
        (["drive", "--model", "/no/such/robot.xml"], "model file not found"),
        (["train", "--method", "sarsa", "--out", "x"], "invalid choice"),
        (["evaluate", "/no/such/policy"], "policy file not found"),
        (["evaluate", "oracle", "--test-set", "9"], "--test-set"),
        (["replay", "/no/such/log.mcap", "--plot", "x.png"], "no such log file"),
        (["logs", "info", "/no/such/log.mcap"], "no such log file"),
        (["train", "--method", "fuzzy", "--seed", "-1", "--out", "x"], "--seed: must lie in [0, 4294967295]"),
        (["reproduce", "--seeds", "0"], "--seeds: must lie in [1, 100]"),
        (["drive", "--seconds", "long"], "not a number"),
        (["snapshot", "--out", "x.png", "--width", "0"], "--width: must lie in [16, 4096]"),
        (["evaluate", "oracle", "--targets", "t.json", "--test-set", "1"], "not both"),
        (["reproduce", "--blend-seeds", "0"], "--blend-seeds: must lie in [1, 100]"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message, capsys, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        code = main(args)
        raise SystemExit(code)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err


def test_model_without_wheel_actuators_is_refused(tmp_path, capsys) -> None:
    bad = tmp_path / "robot.xml"
    bad.write_text(
        '<mujoco><worldbody><body name="base"><freejoint/><geom size=".1"/></body>'
        '<body name="target" mocap="true"/></worldbody></mujoco>'
    )
    assert main(["drive", "--model", str(bad), "--no-log"]) == 2
    assert "wheel actuator" in capsys.readouterr().err


def test_malformed_targets_file_and_target_outside_the_arena(tmp_path, capsys) -> None:
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    assert main(["evaluate", "oracle", "--targets", str(broken), "--no-log"]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"points": [[1, 2]]}))
    assert main(["evaluate", "oracle", "--targets", str(wrong), "--no-log"]) == 2
    assert "expected" in capsys.readouterr().err
    far = tmp_path / "far.json"
    far.write_text(json.dumps({"targets": [[1.0, 0.0], [5.0, 0.0]]}))
    assert main(["evaluate", "oracle", "--targets", str(far), "--no-log"]) == 2
    assert "outside" in capsys.readouterr().err


def test_evaluate_oracle_json(tmp_path, capsys) -> None:
    targets = tmp_path / "mine.json"
    targets.write_text(json.dumps({"targets": [[1.0, 0.5], [-0.5, 1.0]]}))
    assert main(["evaluate", "oracle", "--targets", str(targets), "--json", "--logdir", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    (only,) = report["sets"]
    assert {"name", "elapsed_s", "reached", "targets", "per_target_s"} <= set(only)
    assert only["reached"] == 2 and only["targets"] == 2
    assert only["elapsed_s"] == pytest.approx(sum(only["per_target_s"]), abs=0.05)
    assert len(list(tmp_path.glob("evaluate-oracle-*/mine.mcap"))) == 1


def test_train_policy_table_and_evaluate_a_policy(tmp_path, capsys) -> None:
    for seed in (0, 1):
        assert (
            main(
                [
                    "train",
                    "--method",
                    "fuzzy",
                    "--seed",
                    str(seed),
                    "--out",
                    str(tmp_path / f"p{seed}"),
                    "--episodes",
                    "3",
                    "--continuation",
                    "1",
                    "--quiet",
                    "--logdir",
                    str(tmp_path / "logs"),
                ]
            )
            == 0
        )
    meta = json.loads((tmp_path / "p0" / "policy.json").read_text())
    assert meta["method"] == "fuzzy" and meta["episodes"] == 4 and "versions" in meta
    assert meta["config"]["q"]["discount"] == 0.9
    assert len(list((tmp_path / "logs").glob("train-fuzzy-seed0-*/episode_*.mcap"))) == 4
    capsys.readouterr()
    assert main(["policy-table", str(tmp_path / "p0"), str(tmp_path / "p1")]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].startswith("| state |") and "fuzzy/fixed-speed s1" in table[0]
    assert table[2].startswith("| S1 | FIN | FIN |") and len(table) == 2 + 16
    assert main(["evaluate", str(tmp_path / "p0"), "--test-set", "1", "--json", "--no-log"]) == 0
    (test1,) = json.loads(capsys.readouterr().out)["sets"]
    assert test1["name"] == "Test1" and test1["targets"] == 7 and len(test1["per_target_s"]) == 7
    # A policy file gone bad: an unknown method in policy.json, a truncated Q table.
    meta["config"]["method"] = "sarsa"
    (tmp_path / "p1" / "policy.json").write_text(json.dumps(meta))
    assert main(["evaluate", str(tmp_path / "p1"), "--no-log"]) == 2
    assert "unknown method 'sarsa'" in capsys.readouterr().err
    q_file = tmp_path / "p0" / "q_table.npz"
    q_file.write_bytes(q_file.read_bytes()[:40])
    assert main(["policy-table", str(tmp_path / "p0")]) == 2
    assert "cannot read policy" in capsys.readouterr().err


def test_snapshot_renders_the_robot(tmp_path) -> None:
    import imageio.v3 as iio

    out = tmp_path / "robot.png"
    assert main(["snapshot", "--out", str(out), "--width", "320", "--height", "240"]) == 0
    image = iio.imread(out)
    assert image.shape == (240, 320, 3)
    blue = (image[..., 2] > 120) & (image[..., 0] < 80)  # the chassis' blue ring is in view
    assert blue.mean() > 0.005


def test_reproduce_limits_enter_the_jobs(tmp_path, capsys) -> None:
    """--target-time-limit changes every job's task (so its key); a --long-target-time-limit not above
    it turns the second run off, which changes the policy jobs' keys too."""

    def keys(*extra: str) -> set[str]:
        assert main(["reproduce", "--quick", "--dry-run", "--out", str(tmp_path / "out"), *extra]) == 0
        return {
            line.split()[0]
            for line in capsys.readouterr().out.splitlines()
            if "-seed" in line or "oracle-" in line
        }

    plain = keys()  # the default set at 3 seeds: 3 methods and 2 cross-execution variants, the oracle
    assert len(plain) == 16 and all(k.startswith(("oracle-", "conventional", "fuzzy", "fql")) for k in plain)
    assert keys("--target-time-limit", "30").isdisjoint(plain)
    assert keys("--long-target-time-limit", "20").isdisjoint(plain)  # 20 is the task's: no second run
    assert keys("--long-target-time-limit", "30") == plain  # --quick's default, said explicitly
