"""`omniq reproduce`'s choice of variants: `--only` within a set, `--tuned` at each method's best."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from omniq.study.design.study import StudyConfig, Variant


def only(variants: tuple[Variant, ...], names: str, set_name: str) -> tuple[Variant, ...]:
    """The variants of `variants` named in the comma-separated `names`, in the set's order; OmniqError
    for a name the set does not have."""
    from omniq.errors import OmniqError

    wanted = [name.strip() for name in names.split(",") if name.strip()]
    known = [v.name for v in variants]
    unknown = [name for name in wanted if name not in known]
    if not wanted or unknown:
        raise OmniqError(
            f"--only {names!r}: the {set_name} variants are {', '.join(known)}"
            + (f" ({unknown[0]!r} is not one)" if unknown else "")
        )
    return tuple(v for v in variants if v.name in wanted)


def at_best(config: StudyConfig, tune_json: str) -> StudyConfig:
    """`config` with each variant `omniq tune` tuned at its best trial's Q-learning settings; refused
    (OmniqError) where the study would train otherwise than the tuning did."""
    from dataclasses import replace

    from omniq.errors import OmniqError
    from omniq.study.tuning import load_best

    tuned, training = load_best(tune_json)
    names = [v.name for v in config.variants]
    if not set(tuned) & set(names):
        raise OmniqError(
            f"{tune_json} tuned {', '.join(tuned)}, none of this study's variants ({', '.join(names)}): "
            "--tuned would change nothing; choose the variants it tuned"
        )
    ours = {name: getattr(config, name) for name in training}
    differing = [name for name in training if training[name] != ours[name]]
    if differing:
        name = differing[0]
        raise OmniqError(
            f"{tune_json} was tuned with {name}={training[name]}, this study trains with {ours[name]}: "
            "a method's best settings hold for the training they were tuned with"
        )
    return replace(config, tuned={m: q for m, q in tuned.items() if m in names})
