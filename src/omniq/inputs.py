"""The one reader of omniq's input files (JSON, and TOML where Python has `tomllib`), and the checks
on the values read from them.

`read_input` refuses, with one `OmniqError` line naming the file: a missing file, anything but a
regular file (a named pipe would block forever, a device never end), a file over 64 MiB, bytes that
are not UTF-8 (decoded as bytes, whatever the locale says), text that is not JSON (or TOML), a key
given twice in one object, NaN and infinities (also as numbers too large for a float), integers
longer than `MAX_INTEGER_DIGITS` digits, and nesting too deep for Python's decoder.

What a decoded file says is read by `Spec` (a sweep or tuning spec, a policy.json's config, a tune.json's
best trials): unknown keys, wrong types and values out of their `Bound` are refused in one line
naming the key by its path in the file.
"""

from __future__ import annotations

import json
import math
import numbers
import os
import stat
from collections.abc import Iterable, Sequence
from dataclasses import fields
from pathlib import Path
from typing import BinaryIO

from omniq.errors import ConfigError, OmniqError

MAX_INPUT_BYTES = 64 * 1024 * 1024  # no input of omniq's comes near this (a targets file: some kB)
MAX_INTEGER_DIGITS = 30  # far above any count, seed or size omniq takes (a seed: 10 digits)
MAX_NAME_LENGTH = 100  # characters of a name that becomes a file name (test sets)
MAX_TARGETS = 1000  # targets in one targets file, all sets together (20 s each at most: hours of sim time)


def open_regular(path: str | os.PathLike[str], what: str, missing: str | None = None) -> BinaryIO:
    """`path` opened for reading in binary if it is a regular file (a `what`, e.g. "plan file"); OmniqError
    (`missing`, default "WHAT not found: PATH", for a file that does not exist) otherwise. A named pipe
    opens at once here, and is refused, instead of blocking until a writer comes."""
    file = Path(path)
    try:
        fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        raise OmniqError(missing or f"{what} not found: {file}") from None
    except OSError as exc:
        raise OmniqError(f"cannot read {what} {file}: {exc.strerror or exc}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a pipe or a device)"
        raise OmniqError(f"cannot read {what} {file}: it is {kind}")
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def read_bytes(path: str | os.PathLike[str], what: str) -> bytes:
    """The content of the regular file `path` (a `what`), at most `MAX_INPUT_BYTES`; OmniqError otherwise."""
    with open_regular(path, what) as stream:
        try:
            raw = stream.read(MAX_INPUT_BYTES + 1)
        except OSError as exc:
            raise OmniqError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if len(raw) > MAX_INPUT_BYTES:
        raise OmniqError(f"{what} {path} is larger than {MAX_INPUT_BYTES:,} bytes")
    return raw


def read_text(path: str | os.PathLike[str], what: str) -> str:
    """The file `path` as UTF-8 text (a leading byte-order mark dropped), whatever the locale."""
    raw = read_bytes(path, what)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise OmniqError(
            f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); save it as UTF-8"
        ) from None


def _integer(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INTEGER_DIGITS:
        raise ValueError(f"an integer of {len(text.lstrip('-'))} digits (at most {MAX_INTEGER_DIGITS})")
    return int(text)


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"the number {text[:40]} is too large")
    return value


def _constant(text: str) -> float:
    raise ValueError(f"{text} is not a number JSON has")


def _object(pairs: list[tuple[str, object]]) -> dict[str, object]:
    result: dict[str, object] = {}
    for key, value in pairs:
        if key in result:
            raise ValueError(f"key {key[:60]!r} given twice in one object")
        result[key] = value
    return result


def _check_values(value: object) -> None:
    """ValueError for a value the JSON hooks would have refused (TOML has no such hooks)."""
    if isinstance(value, dict):
        for item in value.values():
            _check_values(item)
    elif isinstance(value, list):
        for item in value:
            _check_values(item)
    elif isinstance(value, bool):
        return
    elif isinstance(value, int) and abs(value) >= 10**MAX_INTEGER_DIGITS:
        raise ValueError(f"an integer of more than {MAX_INTEGER_DIGITS} digits")
    elif isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{value} is not a finite number")


def parse_json(text: str, source: str) -> object:
    """Decoded JSON `text` (from `source`, named in the message) under the rules of the module docstring."""
    try:
        return json.loads(
            text, object_pairs_hook=_object, parse_int=_integer, parse_float=_float, parse_constant=_constant
        )
    except json.JSONDecodeError as exc:
        raise OmniqError(f"{source}: not valid JSON ({exc})") from None
    except RecursionError:
        raise OmniqError(f"{source}: too deeply nested (JSON arrays or objects inside each other)") from None
    except ValueError as exc:
        raise OmniqError(f"{source}: {exc}") from None


def parse_toml(text: str, source: str) -> object:
    """Decoded TOML `text` under the same rules (TOML itself refuses a key given twice)."""
    try:
        import tomllib
    except ImportError:
        raise OmniqError(f"{source}: TOML needs Python 3.11 or later; write it as JSON") from None
    try:
        data = tomllib.loads(text)
        _check_values(data)
    except tomllib.TOMLDecodeError as exc:
        raise OmniqError(f"{source}: not valid TOML ({exc})") from None
    except RecursionError:
        raise OmniqError(f"{source}: too deeply nested") from None
    except ValueError as exc:  # Python's own limit on integer digits, or _check_values
        reason = "an integer too long" if "digits" in str(exc) else str(exc)
        raise OmniqError(f"{source}: {reason}") from None
    return data


def read_input(path: str | os.PathLike[str], what: str) -> object:
    """The decoded file `path` (a `what`): TOML if its name ends in .toml, JSON otherwise."""
    text = read_text(path, what)
    if Path(path).suffix == ".toml":
        return parse_toml(text, str(path))
    return parse_json(text, str(path))


def read_json(path: str | os.PathLike[str], what: str) -> object:
    """The decoded JSON file `path` (a `what`, e.g. "plan file"), whatever its name ends in."""
    return parse_json(read_text(path, what), str(path))


def json_number(value: object, where: str, *, integer: bool = False) -> float:
    """`value` read from a JSON file as a number (a whole one with `integer`); OmniqError naming
    `where` otherwise: `true` and `"2"` are no numbers, though Python's bool is an int."""
    kinds = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds):
        raise OmniqError(f"{where} must be {'an integer' if integer else 'a number'}, got {value!r}"[:200])
    if not integer and isinstance(value, int) and abs(value) > 1e300:
        raise OmniqError(f"{where} is too large, got an integer of {len(str(abs(value)))} digits")
    return value


def check_name(name: object, where: str) -> str:
    """`name` (read from a file) if it can become a file name as it is: text, not empty, at most
    `MAX_NAME_LENGTH` characters, no path separator, no `..`, no NUL or other control character, no
    leading dot; ConfigError (an OmniqError and a ValueError) naming `where` and the reason otherwise."""
    if not isinstance(name, str):
        raise ConfigError(f"{where}: a name must be text, got {name!r}"[:200])
    shown = repr(name[:MAX_NAME_LENGTH])
    reason = None
    if not name.strip():
        reason = "is empty"
    elif len(name) > MAX_NAME_LENGTH:
        reason = f"is longer than {MAX_NAME_LENGTH} characters"
    elif "/" in name or "\\" in name or os.sep in name:
        reason = "holds a path separator"
    elif ".." in name:
        reason = "holds '..'"
    elif any(ord(c) < 32 or ord(c) == 127 for c in name):
        reason = "holds a NUL or another control character"
    elif name.startswith("."):
        reason = "starts with a dot"
    if reason:
        raise ConfigError(f"{where}: name {shown} {reason} (names become file names)")
    return name


def check_unique_names(names: list[str], where: str) -> None:
    """OmniqError for a name given twice in `names` (each would overwrite the other's file)."""
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise ConfigError(f"{where}: name {name!r} given twice (each would overwrite the other's file)")
        seen.add(name)


class Bound:
    """A range of finite numbers of `kind` (int or float): [low, high], or (low, high] with `open_low`.
    The one table of bounds: the command line's options (`omniq.cli.common.Bounded`), spec files and
    the Python API check values against the same `Bound`. `str()` gives the range, e.g. "(0, 3600]"."""

    def __init__(self, kind: type, low: float, high: float, *, open_low: bool = False) -> None:
        self.kind, self.low, self.high, self.open_low = kind, low, high, open_low

    def __str__(self) -> str:
        low, high = (f"{v:g}" if self.kind is float else str(v) for v in (self.low, self.high))
        return f"{'(' if self.open_low else '['}{low}, {high}]"

    def contains(self, value: float) -> bool:
        """Whether the finite number `value` lies in the range."""
        below = value <= self.low if self.open_low else value < self.low
        return not below and value <= self.high

    def check(self, value: object, where: str) -> int | float:
        """`value` (a Python or JSON value, given as `where`) if it is a number of this range (a whole
        number for int; bools are no numbers); ConfigError naming `where` and the range otherwise."""
        integer = self.kind is int
        kind = numbers.Integral if integer else numbers.Real
        if isinstance(value, bool) or not isinstance(value, kind):
            what = "a whole number" if integer else "a number"
            raise ConfigError(f"{where} must be {what} in {self}, got {value!r}"[:200])
        number = int(value) if integer else float(value)
        if not math.isfinite(number) or not self.contains(number):
            raise ConfigError(f"{where} must lie in {self}, got {value!r}"[:200])
        return number


SEED = Bound(int, 0, 2**32 - 1)  # a seed (of numpy's generators: non-negative, 32 bits)
TARGET_TIME_LIMIT = Bound(float, 0.0, 3600.0, open_low=True)  # s a target may stay
BUDGET_STEPS = Bound(int, 1, 10**9)  # control steps of a whole training
UNIT = Bound(float, 0.0, 1.0)  # a rate or a probability: a Q-learning hyperparameter


def _expected(value: object, kind: str) -> str | None:
    """What a value of dataclass field type `kind` (as written: int, float, bool, str, an enum, X | None,
    tuple[X, ...], a nested config) must be, where the JSON `value` is not that; None where it is."""
    if kind.endswith(" | None"):
        inner = _expected(value, kind.removesuffix(" | None"))
        return None if value is None or inner is None else f"{inner} or null"
    if kind.startswith("tuple["):
        size, item = None if "..." in kind else kind.count(",") + 1, kind[6:-1].split(",")[0]
        fits = isinstance(value, (list, tuple)) and size in (None, len(value))
        fits = fits and all(_expected(v, item) is None for v in value)
        items = "whole numbers" if item == "int" else "numbers"
        return None if fits else f"a list of {f'{size} ' if size else ''}{items}"
    if kind in ("int", "float"):
        whole = kind == "int"
        kinds = numbers.Integral if whole else numbers.Real
        fits = isinstance(value, kinds) and not isinstance(value, bool)
        fits = fits and (
            abs(value) < 10**300 if isinstance(value, numbers.Integral) else math.isfinite(value)
        )
        return None if fits else ("a whole number" if whole else "a number")
    if kind == "bool":
        return None if isinstance(value, bool) else "true or false"
    if kind in ("str", "Method", "Blend"):
        return None if isinstance(value, str) else "text"
    nested = kind.endswith("Config") or kind == "Faults"
    return "an object" if nested and not isinstance(value, dict) else None


def _shown(value: object) -> str:
    return repr(value)[:80]


class Spec:
    """One JSON object of settings (a sweep or tuning spec, a policy.json's config, a part of one), read
    key by key: the one way omniq reads settings. Each refusal is one `ConfigError` line, `SOURCE: ...`
    naming the key by its path in the file: `training must be an object with KEYS, got [1]`,
    `unknown key 'training.warp'; known: KEYS`, `seeds is missing`, `seeds must be a whole number in
    [1, 100], got True`, `seeds must lie in [1, 100], got 0`, `sampler must be one of grid, tpe, got 'x'`.
    `source` names the file ("": the caller adds it); `path` is the object's own ("training.")."""

    def __init__(self, data: object, source: str, keys: Iterable[str], path: str = "") -> None:
        self.source, self.path, self.keys = source, path, tuple(keys)
        if not isinstance(data, dict):
            shown = f"{path.rstrip('.') or 'the file'} must be an object with {', '.join(self.keys)}"
            raise self.error(f"{shown}, got {_shown(data)}")
        unknown = sorted(set(data) - set(self.keys), key=str)
        if unknown:
            raise self.error(f"unknown key {path + str(unknown[0])!r}; known: {', '.join(self.keys)}")
        self.data: dict = data

    def error(self, message: str) -> ConfigError:
        """A `ConfigError` of `message`, the source in front."""
        return ConfigError(f"{self.source}: {message}" if self.source else message)

    def require(self, *keys: str) -> None:
        """Refuse the first of `keys` the object lacks."""
        for key in keys:
            if key not in self.data:
                raise self.error(f"{self.path}{key} is missing")

    def number(self, key: str, bound: Bound, default: object = None) -> int | float:
        """The number `key` (a whole one where `bound` is of int) in `bound`."""
        return self.check(self.data.get(key, default), bound, key)

    def check(self, value: object, bound: Bound, key: str) -> int | float:
        """`value` (of `key`, or an item of it) as a number in `bound`."""
        try:
            return bound.check(value, self.path + key)
        except ConfigError as exc:
            raise self.error(str(exc)) from None

    def _refuse(self, key: str, expected: str) -> ConfigError:
        return self.error(f"{self.path}{key} must be {expected}, got {_shown(self.data.get(key))}")

    def choice(self, key: str, choices: Sequence[str], default: str | None = None) -> str:
        """The text `key`, one of `choices`."""
        value = self.data.get(key, default)
        if not isinstance(value, str) or value not in choices:
            raise self._refuse(key, f"one of {', '.join(choices)}")
        return value

    def choices(self, key: str, choices: Sequence[str], default: object = None) -> tuple[str, ...]:
        """The non-empty list `key` of distinct `choices`."""
        value = self.data.get(key, default)
        if (
            not isinstance(value, list)
            or not value
            or not all(isinstance(v, str) and v in choices for v in value)
        ):
            raise self._refuse(key, f"a non-empty list of {', '.join(choices)}")
        twice = [v for k, v in enumerate(value) if v in value[:k]]
        if twice:
            raise self.error(f"{self.path}{key} names {twice[0]!r} twice")
        return tuple(value)

    def flag(self, key: str, default: bool) -> bool:
        """The boolean `key`."""
        if not isinstance(self.data.get(key, default), bool):
            raise self._refuse(key, "true or false")
        return self.data.get(key, default)

    def text(self, key: str, default: str) -> str:
        """The text `key`, not blank."""
        value = self.data.get(key, default)
        if not isinstance(value, str) or not value.strip():
            raise self._refuse(key, "text")
        return value

    def part(self, key: str, keys: Iterable[str]) -> Spec:
        """The object `key` (default empty) as a `Spec` of its own `keys`."""
        return Spec(self.data.get(key, {}), self.source, keys, f"{self.path}{key}.")

    def fields(self, cls: type) -> dict[str, object]:
        """The object as keyword arguments of dataclass `cls` (each key one of its fields), every value of
        its field's type (`_expected`); the values' ranges are the dataclass's own checks."""
        kinds = {field.name: str(field.type) for field in fields(cls)}
        for key, value in self.data.items():
            expected = _expected(value, kinds.get(key, ""))
            if expected:
                raise self._refuse(key, expected)
        return dict(self.data)


def read_fields(cls: type, data: object, source: str, path: str = "") -> dict[str, object]:
    """`data` (decoded JSON) as keyword arguments of dataclass `cls` (`Spec.fields`), refused in one
    `ConfigError` line naming the key."""
    return Spec(data, source, [field.name for field in fields(cls)], path).fields(cls)


def check_instance(value: object, kinds: type | tuple[type, ...], where: str, accepts: str) -> object:
    """`value` (a Python API argument `where`) if it is one of `kinds`; TypeError saying it `accepts`."""
    if not isinstance(value, kinds):
        raise TypeError(f"{where} must be {accepts}, got {type(value).__name__} {value!r}"[:200])
    return value


def check_model(model: object, where: str = "model") -> None:
    """TypeError for a `model` argument that is neither None nor a path (text or os.PathLike)."""
    if model is not None:
        check_instance(
            model, (str, os.PathLike), where, "a path to an MJCF file, or None (the shipped robot)"
        )


def check_callables(**arguments: object) -> None:
    """TypeError naming the first of `arguments` (Python API arguments) that is neither None nor callable."""
    for where, value in arguments.items():
        if value is not None and not callable(value):
            raise TypeError(f"{where} must be callable or None, got {type(value).__name__} {value!r}"[:200])
