"""The command line agrees with itself: --json on the commands that print results (one JSON object on
stdout, the same numbers as the text), and old flag spellings kept with a deprecation line."""

from __future__ import annotations

import json

from omniq.cli import main


def test_train_json_says_what_the_text_says(tmp_path, capsys) -> None:
    argv = [
        "train",
        "--method",
        "conventional",
        "--episodes",
        "2",
        "--continuation",
        "0",
        "--no-log",
        "--quiet",
    ]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    text = capsys.readouterr().out
    assert main([*argv, "--out", str(tmp_path / "b"), "--json", "--checkpoint-every", "20"]) == 0
    done = json.loads(capsys.readouterr().out)
    assert f"{done['episodes']} episodes, {done['sweeps']} curriculum sweeps ({done['ended']})" in text
    assert done["policy"] == str(tmp_path / "b") and done["logs"] is None and done["seed"] == 0
    assert [p["control_steps"] for p in done["curve"]] == list(range(20, done["control_steps"] + 1, 20))


def test_targets_json_names_what_it_wrote(tmp_path, capsys) -> None:
    out = tmp_path / "sets.json"
    assert main(["targets", "--sets", "2", "--draw-seed", "3", "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"sets": 2, "seed": 3, "out": str(out)}
    assert len(json.loads(out.read_text())["sets"]) == 2


def test_reproduce_json_summary_is_the_engine_numbers_and_the_paths(tmp_path) -> None:
    from omniq.cli.reproduce import _summary

    engine = {"format_version": 2, "physics_steps": 1234, "wall_time_s": 5.0, "workers": 2, "figures": []}
    (tmp_path / "results.json").write_text(json.dumps({**engine, "analysis": {}, "study": {}}))
    summary = _summary(tmp_path)
    assert summary == {
        "out": str(tmp_path),
        "report": str(tmp_path / "report.md"),
        "page": str(tmp_path / "report.html"),
        "results": str(tmp_path / "results.json"),
        **engine,
    }


def test_an_old_flag_spelling_still_works_and_says_what_to_write(tmp_path, capsys) -> None:
    from omniq.cli import build_parser

    parser = build_parser()
    assert parser.parse_args(["evaluate", "x", "--noise-seed", "4"]).seed == 4
    assert parser.parse_args(["evaluate", "x"]).seed == 0
    assert "deprecated" not in capsys.readouterr().err
    assert parser.parse_args(["evaluate", "x", "--seed", "5"]).seed == 5
    assert (
        capsys.readouterr().err.strip()
        == "omniq: --seed is deprecated here: write --noise-seed (the same value)"
    )
    assert "--noise-seed" in parser._subparsers._group_actions[0].choices["evaluate"].format_help()


def test_targets_draw_seed_and_silent_keep_their_old_spellings_for_one_release(tmp_path, capsys) -> None:
    new, old = tmp_path / "new.json", tmp_path / "old.json"
    assert main(["targets", "--sets", "2", "--draw-seed", "7", "--out", str(new), "--silent"]) == 0
    assert capsys.readouterr() == ("", "")  # silent: nothing on either stream
    assert main(["targets", "--sets", "2", "--seed", "7", "--out", str(old), "--quiet"]) == 0
    printed = capsys.readouterr()
    assert printed.out == "" and printed.err.splitlines() == [
        "omniq: --seed is deprecated here: write --draw-seed (the same value)",
        "omniq: --quiet is deprecated here: write --silent (the same meaning)",
    ]
    assert old.read_bytes() == new.read_bytes()  # the same draw
    assert main(["targets", "--sets", "2", "--draw-seed", "8", "--out", str(new)]) == 0
    assert capsys.readouterr().out == f"2 target sets (seed 8) -> {new}\n"
    assert new.read_bytes() != old.read_bytes()


def test_no_flag_name_means_two_things_across_commands() -> None:
    """--seed is a training seed and --quiet "no progress bar" wherever they are shown in a help."""
    from omniq.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if hasattr(a, "choices") and isinstance(a.choices, dict)]
    meanings: dict[str, set[str]] = {"--seed": set(), "--quiet": set(), "--sets": set()}
    for command, parser in sub.choices.items():
        for action in parser._actions:
            for flag in set(action.option_strings) & set(meanings):
                if action.help != "==SUPPRESS==":
                    meanings[flag].add(f"{command}: {action.help}")
    assert meanings["--quiet"] and all(h.endswith(": no progress bar") for h in meanings["--quiet"])
    assert meanings["--seed"] and all("training seed" in h for h in meanings["--seed"]), meanings["--seed"]
    assert meanings["--sets"] == {"targets: how many sets, in [1, 142]"}  # bench's: --checkpoint-sets


def test_bench_cost_options_are_spelled_as_train_spells_them(capsys) -> None:
    from omniq.cli import build_parser

    parser = build_parser()
    new = [
        "bench",
        "--cost",
        "budget",
        "--budget-steps",
        "10",
        "--checkpoint-every",
        "5",
        "--checkpoint-sets",
        "2",
    ]
    old = ["bench", "--cost", "budget", "--budget", "10", "--every", "5", "--sets", "2"]
    assert vars(parser.parse_args(new)) == vars(parser.parse_args(old))
    assert capsys.readouterr().err.splitlines() == [
        "omniq: --budget is deprecated here: write --budget-steps (the same value)",
        "omniq: --every is deprecated here: write --checkpoint-every (the same value)",
        "omniq: --sets is deprecated here: write --checkpoint-sets (the same value)",
    ]
