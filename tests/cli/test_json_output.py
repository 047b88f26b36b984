"""--json on the commands that print results: one JSON object on stdout, the same numbers as the text."""

from __future__ import annotations

import json

from omniq.cli import main


def test_train_json_says_what_the_text_says(tmp_path, capsys) -> None:
    argv = ["train", "--method", "conventional", "--episodes", "2", "--continuation", "0", "--no-log", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    text = capsys.readouterr().out
    assert main([*argv, "--out", str(tmp_path / "b"), "--json", "--checkpoint-every", "20"]) == 0
    done = json.loads(capsys.readouterr().out)
    assert f"{done['episodes']} episodes, {done['sweeps']} curriculum sweeps ({done['ended']})" in text
    assert done["policy"] == str(tmp_path / "b") and done["logs"] is None and done["seed"] == 0
    assert [p["control_steps"] for p in done["curve"]] == list(range(20, done["control_steps"] + 1, 20))
