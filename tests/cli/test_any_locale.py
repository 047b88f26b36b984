"""Issue 33, locale: a set name that is valid UTF-8 is evaluated, printed and logged in an ASCII locale
with Python's UTF-8 mode off (exit 0, the log written); its file name, which that locale cannot
encode, is the name's UTF-8 bytes every time, and the output says so."""

from __future__ import annotations

import json
import os

import pytest
from test_bad_input import omniq

EVAL = ["evaluate", "oracle", "--quiet", "--targets"]

ASCII = {"LC_ALL": "C", "LANG": "C", "PYTHONCOERCECLOCALE": "0", "PYTHONUTF8": "0"}
NAMES = ["Prüfung", *(pytest.param(n, marks=pytest.mark.slow) for n in ("Café ☕", "試験"))]  # a process each


def _targets(tmp, name: str) -> str:
    sets = {"sets": [{"name": name, "targets": [[0.3, 0.0]]}]}
    (tmp / "t.json").write_bytes(json.dumps(sets, ensure_ascii=False).encode("utf-8"))
    return str(tmp / "t.json")


def _log_names(logs) -> list[bytes]:
    (folder,) = os.listdir(os.fsencode(logs))
    return os.listdir(os.path.join(os.fsencode(logs), folder))


@pytest.mark.parametrize("name", NAMES)
def test_a_utf8_set_name_is_evaluated_printed_and_logged_in_an_ascii_locale(name, tmp_path) -> None:
    logs = tmp_path / "logs"
    out = omniq(*EVAL, _targets(tmp_path, name), "--logdir", str(logs), env=ASCII)
    assert out.returncode == 0, out.stderr
    assert ascii(name)[1:-1] in out.stdout  # printed, escaped as Python escapes it
    assert _log_names(logs) == [name.encode("utf-8") + b".mcap"]  # what a UTF-8 system shows as the name
    (warning,) = out.stderr.strip().splitlines()
    assert warning.startswith(
        f"omniq: warning: set name {ascii(name)} cannot be encoded in this locale's file"
    )
    assert repr(name.encode("utf-8")) in warning


def test_the_json_output_holds_the_name_itself(tmp_path) -> None:
    out = omniq(*EVAL, _targets(tmp_path, "Prüfung"), "--logdir", str(tmp_path / "logs"), "--json", env=ASCII)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["sets"][0]["name"] == "Prüfung"


def test_a_utf8_locale_names_the_file_by_the_name_without_a_word(tmp_path) -> None:
    logs = tmp_path / "logs"
    out = omniq(*EVAL, _targets(tmp_path, "Prüfung"), "--logdir", str(logs), env={"PYTHONUTF8": "1"})
    assert out.returncode == 0 and out.stderr == "", out.stderr
    assert _log_names(logs) == ["Prüfung".encode() + b".mcap"]  # the same bytes as in the ASCII locale
