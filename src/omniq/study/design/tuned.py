"""What a study takes from a tune.json (`omniq reproduce --tuned`): per tuned method the Q-learning
settings of its best trial, and the training settings the tuning trained with.

`parse_best` reads the decoded file strictly, so that a file that cannot apply is refused in one
line naming the key, instead of a study running at the defaults without a word: a format version
this omniq does not read, `methods` that is not an object of omniq's variants, no method at all, a
best trial whose settings are not a `QLearningConfig`'s, `spec.training` that is not an object."""

from __future__ import annotations

from omniq.errors import ConfigError
from omniq.files import check_format_version
from omniq.inputs import read_fields
from omniq.learning.config import QLearningConfig
from omniq.study.design.tuning import VARIANTS

NOT_TUNE_JSON = "not an omniq tune.json"


def _object(value: object, where: str, source: str) -> dict:
    if value is None:
        raise ConfigError(f"{source}: {NOT_TUNE_JSON} (no {where!r})")
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: {NOT_TUNE_JSON}: {where} is a {type(value).__name__}, not an object")
    return value


def _best_q(entry: object, method: str, source: str) -> QLearningConfig | None:
    """The method's best trial's settings; None where it has no scored trial."""
    entry = _object(entry, f"methods.{method}", source)
    if "best" not in entry:
        raise ConfigError(f"{source}: {NOT_TUNE_JSON} (no 'methods.{method}.best')")
    if entry["best"] is None:
        return None
    best = _object(entry["best"], f"methods.{method}.best", source)
    q = _object(best.get("q"), f"methods.{method}.best.q", source)
    settings = read_fields(QLearningConfig, q, source, f"methods.{method}.best.q.")
    try:
        return QLearningConfig(**settings)
    except ConfigError as exc:  # a value out of its range
        raise ConfigError(f"{source}: {exc}") from None


def parse_best(
    data: object, source: str, supported: int
) -> tuple[dict[str, QLearningConfig], dict[str, object]]:
    """From a decoded tune.json (format version at most `supported`): per tuned method its best
    trial's settings, and `spec.training` as the tuning gave it; ConfigError (one line) otherwise,
    also for a method without a scored trial."""
    data = _object(data, "the file", source)
    check_format_version(data, supported, source)
    methods = _object(data.get("methods"), "methods", source)
    if not methods:
        raise ConfigError(f"{source}: methods is empty: the tuning tuned no method")
    for method in methods:
        if method not in VARIANTS:
            raise ConfigError(
                f"{source}: methods names {method!r}, not one of omniq's variants ({', '.join(VARIANTS)})"[
                    :300
                ]
            )
    spec = _object(data.get("spec"), "spec", source)
    training = _object(spec.get("training"), "spec.training", source)
    tuned = {method: _best_q(entry, method, source) for method, entry in methods.items()}
    missing = [method for method, q in tuned.items() if q is None]
    if missing:
        raise ConfigError(f"{source}: method {missing[0]} has no scored trial to take its best from")
    return {method: q for method, q in tuned.items() if q is not None}, dict(training)
